#!/usr/bin/env bash
# Checks that grainfall gives the same bits on another architecture: builds it for aarch64
# (64-bit ARM, where only the scalar path exists), runs a few scenes under QEMU's user-mode
# emulator, and compares each final state hash with the native build's on this machine (x86-64,
# whatever SIMD path it picks). The scenes: the settled 6000-sphere pile (1000 steps), the
# falling spheres (2000 steps, two threads), and two runs from scratch, each a random
# placement, a preparation and a drop: tests/data/tiny.toml (one size) and tiny-mix.toml (two
# materials from a sieve table). About 20 minutes on the project's 2-core VM beside other work, most
# of it the emulator.
#
# Needs (Debian): apt-get install qemu-user gcc-aarch64-linux-gnu libc6-dev-arm64-cross, and
# rustup target add aarch64-unknown-linux-gnu. Writes into target/cross-arch/.
#
# usage: scripts/cross_arch_check.sh        exit status 0 when every hash agrees
set -euo pipefail
cd "$(dirname "$0")/.."
for t in qemu-aarch64 aarch64-linux-gnu-gcc; do
  command -v "$t" > /dev/null || { echo "needs $t: apt-get install qemu-user gcc-aarch64-linux-gnu libc6-dev-arm64-cross" >&2; exit 2; }
done
rustup target list --installed 2>/dev/null | grep -qx aarch64-unknown-linux-gnu ||
  { echo "needs the aarch64 standard library: rustup target add aarch64-unknown-linux-gnu" >&2; exit 2; }
OUT=target/cross-arch
mkdir -p "$OUT"
cargo build --release --quiet
CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc \
  cargo build --release --quiet --target aarch64-unknown-linux-gnu
X86=target/release/grainfall
ARM=target/aarch64-unknown-linux-gnu/release/grainfall
export QEMU_LD_PREFIX=/usr/aarch64-linux-gnu
arm() { qemu-aarch64 "$ARM" "$@"; }
bench_hash() { grep -o 'state "[0-9a-f]*"' | grep -o '[0-9a-f]\{16\}'; }
run_hash() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['state_hash'])" "$1/summary.json"; }
fail=0
check() {
  if [ "$2" = "$3" ]; then
    echo "$1: x86-64 $2, aarch64 $3: the same"
  else
    echo "$1: x86-64 $2, aarch64 $3: DIFFERENT" >&2
    fail=1
  fi
}
# The pile is settled once by the native build (cached in target/grainfall-bench/); both
# builds then start from that sample.
a=$("$X86" bench --case pile --threads 1 --steps 1000 2>&1 | bench_hash)
b=$(arm bench --case pile --threads 1 --steps 1000 2>&1 | bench_hash)
check "pile, 1000 steps" "$a" "$b"
a=$("$X86" bench --case fall --threads 2 --steps 2000 2>&1 | bench_hash)
b=$(arm bench --case fall --threads 2 --steps 2000 2>&1 | bench_hash)
check "fall, 2000 steps, 2 threads" "$a" "$b"
for s in tiny tiny-mix; do
  rm -rf "$OUT/x86-$s" "$OUT/arm-$s"
  "$X86" run "tests/data/$s.toml" --out "$OUT/x86-$s" > "$OUT/x86-$s.log" 2>&1
  arm run "tests/data/$s.toml" --out "$OUT/arm-$s" > "$OUT/arm-$s.log" 2>&1
  check "$s.toml, prepared and dropped" "$(run_hash "$OUT/x86-$s")" "$(run_hash "$OUT/arm-$s")"
done
exit $fail
