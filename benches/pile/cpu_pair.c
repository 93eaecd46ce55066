// How far apart a VM's two CPUs are, for reading two-thread speed figures:
//   cc -O2 -mavx2 -mfma -pthread benches/pile/cpu_pair.c -o /tmp/cpu_pair
//   /tmp/cpu_pair pingpong   # ns per round trip of one cache line between CPUs 0 and 1
//   /tmp/cpu_pair fma        # 1e9 FMA/s on CPU 0 alone, CPU 1 alone, then both at once
// A round trip of about 110 ns is two cores of one core complex; about 480 ns, two cores
// the host has placed far apart. Both FMA rates at once near their rates alone: the two CPUs
// are not the two threads of one core.
#define _GNU_SOURCE
#include <immintrin.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

static _Alignas(128) atomic_long flag;
static const long TRIPS = 2000000;
static double rate[2];

static void pin(int cpu) {
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  pthread_setaffinity_np(pthread_self(), sizeof s, &s);
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void *answer(void *unused) {
  (void)unused;
  pin(1);
  for (long i = 0; i < TRIPS; i++) {
    while (atomic_load_explicit(&flag, memory_order_acquire) != 2 * i + 1) {
    }
    atomic_store_explicit(&flag, 2 * i + 2, memory_order_release);
  }
  return NULL;
}

// Twelve independent FMA chains: enough to keep both FMA pipes of a core busy.
static void *fma_loop(void *cpu) {
  int c = (int)(long)cpu;
  pin(c);
  __m256d a[12], m = _mm256_set1_pd(0.9999999), k = _mm256_set1_pd(1e-7);
  for (int i = 0; i < 12; i++) a[i] = _mm256_set1_pd(1.0 + i * 1e-9);
  const long n = 300000000;
  double t0 = now();
  for (long j = 0; j < n; j++) {
#pragma GCC unroll 12
    for (int i = 0; i < 12; i++) a[i] = _mm256_fmadd_pd(a[i], m, k);
  }
  double t = now() - t0;
  double s = 0, v[4];
  for (int i = 0; i < 12; i++) {
    _mm256_storeu_pd(v, a[i]);
    s += v[0];
  }
  rate[c] = n * 12.0 / t / 1e9;
  if (s == 0) rate[c] = 0; // keeps the chains alive
  return NULL;
}

int main(int argc, char **argv) {
  if (argc == 2 && !strcmp(argv[1], "pingpong")) {
    pthread_t other;
    pin(0);
    pthread_create(&other, NULL, answer, NULL);
    double t0 = now();
    for (long i = 0; i < TRIPS; i++) {
      atomic_store_explicit(&flag, 2 * i + 1, memory_order_release);
      while (atomic_load_explicit(&flag, memory_order_acquire) != 2 * i + 2) {
      }
    }
    double t = now() - t0;
    pthread_join(other, NULL);
    printf("round trip %.1f ns\n", t / TRIPS * 1e9);
    return 0;
  }
  if (argc == 2 && !strcmp(argv[1], "fma")) {
    pthread_t t[2];
    double alone[2];
    for (long c = 0; c < 2; c++) {
      pthread_create(&t[c], NULL, fma_loop, (void *)c);
      pthread_join(t[c], NULL);
      alone[c] = rate[c];
    }
    for (long c = 0; c < 2; c++) pthread_create(&t[c], NULL, fma_loop, (void *)c);
    for (long c = 0; c < 2; c++) pthread_join(t[c], NULL);
    printf("alone %.2f %.2f, together %.2f %.2f (1e9 FMA/s)\n", alone[0], alone[1], rate[0], rate[1]);
    return 0;
  }
  fprintf(stderr, "usage: cpu_pair pingpong | cpu_pair fma\n");
  return 2;
}
