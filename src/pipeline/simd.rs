//! SIMD lanes for the batched kernels: one generic kernel, three instruction sets.
//!
//! A kernel is written once against [`Lanes`] and instantiated for [`Scalar`] (one f64), AVX2
//! (four) and AVX-512 (eight). Every lane operation is a single correctly rounded IEEE operation
//! (add, subtract, multiply, divide, square root, compare, select), applied in the same order
//! on every path and never fused into a multiply-add, so the three paths give the same bits.
//! `max(a, b)` is defined as `if a > b { a } else { b }` on every path (what `maxpd` does),
//! not as IEEE maxNum, so signed zeros and NaNs also agree.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Which instruction set the batched kernels use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SimdPath {
    /// Portable scalar code (one contact at a time).
    Scalar,
    /// AVX2: four contacts at a time.
    Avx2,
    /// AVX-512F: eight contacts at a time.
    Avx512,
}

impl SimdPath {
    /// The widest path this CPU supports.
    pub fn best() -> SimdPath {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return SimdPath::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return SimdPath::Avx2;
            }
        }
        SimdPath::Scalar
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            SimdPath::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Every path this CPU supports, narrowest first.
    pub fn all_supported() -> Vec<SimdPath> {
        [SimdPath::Scalar, SimdPath::Avx2, SimdPath::Avx512]
            .into_iter()
            .filter(|p| p.supported())
            .collect()
    }

    /// The path's name (`scalar`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Scalar => "scalar",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// Parses a name; `auto` is the best supported path. A path the CPU lacks is an error.
    pub fn from_name(name: &str) -> Result<SimdPath> {
        let p = match name {
            "auto" => return Ok(SimdPath::best()),
            "scalar" => SimdPath::Scalar,
            "avx2" => SimdPath::Avx2,
            "avx512" => SimdPath::Avx512,
            other => {
                return Err(Error::param(
                    "simd",
                    other,
                    "one of auto, scalar, avx2, avx512",
                ))
            }
        };
        if !p.supported() {
            return Err(Error::param(
                "simd",
                name,
                &format!(
                    "a path this CPU supports: {}",
                    SimdPath::all_supported()
                        .iter()
                        .map(|p| p.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        Ok(p)
    }
}

impl Default for SimdPath {
    fn default() -> Self {
        SimdPath::best()
    }
}

/// Whether the sphere-pair kernel is software-pipelined, issuing the next block's geometry
/// (gathers, a square root, a division) before this block's law so that the two latency chains
/// overlap. Either way each block runs the same operations in list order: the bits are the
/// same, only the speed differs. The default ([`Pipelining::best_for`] the run's law) is on for
/// the paper's law, but on AMD's Zen and Zen+ (family 23, models below 0x30), whose FP units
/// are 128 bits wide and run each 256-bit operation as two halves: there the overlapped
/// geometry's spilled registers cost more than the overlap gives (on a Zen 1, six interleaved
/// rounds: 5% slower on a settled pile, 12% on falling spheres; on an Intel Xeon it was 3–6%
/// faster). It is off for the laws that carry more through the block (a contact dashpot,
/// tangential dashpots, other Mindlin variants, rolling resistance), whose spills cost more
/// than the overlap gives on every path measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pipelining(pub bool);

impl Pipelining {
    /// On, unless this CPU is a Zen or Zen+ (asked of CPUID once per process: under a
    /// hypervisor each CPUID is a trip out of the VM).
    pub fn best() -> Pipelining {
        static ZEN: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        Pipelining(!*ZEN.get_or_init(half_width_zen))
    }

    /// [`Pipelining::best`] for the paper's law (Hertz or Hooke, simplified Mindlin, no contact
    /// dashpot, no rolling resistance); off for any other. Measured on the AMD EPYC Zen 5
    /// (`bench --case pile --steps 8000 --segments 80 --alternate pipeline=...`, each way twice
    /// on the AVX-512 and the AVX2 path): with `--damping tsuji` one block at a time ran 2.0–5.7%
    /// faster in all eight runs (0.4–2.0% on two threads) and 5.5% fewer AVX2 instructions
    /// (callgrind, 629.1 against 594.7 per particle-step); with a tangential dashpot and SDS
    /// rolling 0.1–6.0% faster in all eight and 5.1% fewer (975.6 against 925.7). For the
    /// paper's law the two were within 3% either way, pipelined on the Xeon 3–6% faster.
    pub fn best_for(model: &crate::contact::ContactModel) -> Pipelining {
        let lean = model.plain_mindlin()
            && model.rolling == crate::contact::RollingModel::None
            && model.damping.contact_dashpot().is_none();
        Pipelining(lean && Self::best().0)
    }
}

/// Whether this CPU is an AMD Zen or Zen+ (family 23, model below 0x30), from CPUID.
fn half_width_zen() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::__cpuid;
        #[allow(unused_unsafe)]
        // SAFETY: every x86_64 CPU has CPUID leaves 0 and 1.
        let (v, f) = unsafe { (__cpuid(0), __cpuid(1).eax) };
        // "AuthenticAMD" in EBX, EDX, ECX.
        let amd = (v.ebx, v.edx, v.ecx) == (0x6874_7541, 0x6974_6e65, 0x444d_4163);
        let base = (f >> 8) & 0xf;
        let (family, model) = if base == 0xf {
            (
                base + ((f >> 20) & 0xff),
                ((f >> 4) & 0xf) | (((f >> 16) & 0xf) << 4),
            )
        } else {
            (base, (f >> 4) & 0xf)
        };
        amd && family == 23 && model < 0x30
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// A set of f64 lanes and the operations the kernels use on them.
///
/// # Safety
/// The pointer operations read or write `N` consecutive elements (or the indexed ones); the
/// caller guarantees they are in bounds. An implementation's methods may only be called on a
/// CPU that has its instruction set (the dispatch checks this once).
pub unsafe trait Lanes: Copy {
    /// Number of lanes.
    const N: usize;
    /// N f64 values.
    type F: Copy;
    /// N booleans.
    type M: Copy;
    /// N u32 indices.
    type I: Copy;
    /// Every lane `x`.
    fn splat(x: f64) -> Self::F;
    /// Loads `N` consecutive values.
    unsafe fn load(p: *const f64) -> Self::F;
    /// Stores `N` consecutive values.
    unsafe fn store(p: *mut f64, v: Self::F);
    /// Loads `N` consecutive indices.
    unsafe fn load_idx(p: *const u32) -> Self::I;
    /// Lane l = `base[idx[l]]`.
    unsafe fn gather(base: *const f64, idx: Self::I) -> Self::F;
    /// A permutation of `N` consecutive values (see [`Lanes::near`]).
    type P: Copy;
    /// Where every index of `idx` lies in `lo..lo + N` with `lo + N <= len`: `lo` and the
    /// permutation that [`Lanes::load_near`] applies; `None` otherwise.
    fn near(idx: Self::I, len: usize) -> Option<(usize, Self::P)>;
    /// Lane l = `base[lo + p[l]]`: what [`Lanes::gather`] gives for indices from
    /// [`Lanes::near`], by one load and one permute.
    unsafe fn load_near(base: *const f64, lo: usize, p: Self::P) -> Self::F;
    /// a + b.
    fn add(a: Self::F, b: Self::F) -> Self::F;
    /// a - b.
    fn sub(a: Self::F, b: Self::F) -> Self::F;
    /// a * b (never fused with a neighbouring add).
    fn mul(a: Self::F, b: Self::F) -> Self::F;
    /// a / b, correctly rounded.
    fn div(a: Self::F, b: Self::F) -> Self::F;
    /// Square root, correctly rounded.
    fn sqrt(a: Self::F) -> Self::F;
    /// a < b.
    fn lt(a: Self::F, b: Self::F) -> Self::M;
    /// a > b.
    fn gt(a: Self::F, b: Self::F) -> Self::M;
    /// a == b.
    fn eq(a: Self::F, b: Self::F) -> Self::M;
    /// m ? a : b, lane by lane.
    fn select(m: Self::M, a: Self::F, b: Self::F) -> Self::F;
    /// Whether any lane of `m` is set.
    fn any(m: Self::M) -> bool;
    /// Whether every lane of `m` is set.
    fn all(m: Self::M) -> bool;
    /// The lanes of `m` as bits (lane l is bit l).
    fn bits(m: Self::M) -> u32;
    /// Stores the `N` records of eight values of a block, record l (holding lane l of each of
    /// `rows` in order: a transpose, the values' bits untouched) at `at(l)`, and with `RING`
    /// also at `ring(l)`. With `STREAM` the stores at `at` go past the caches (non-temporal, for
    /// records no one reads soon). Every address is 64-byte aligned.
    unsafe fn store_records<const STREAM: bool, const RING: bool>(
        rows: [Self::F; 8],
        at: impl Fn(usize) -> *mut f64,
        ring: impl Fn(usize) -> *mut f64,
    );
}

/// Sums of the gather's 64-byte records (eight f64s, see `ForceColumns`) in registers of one
/// instruction set: each lane's sum is the same additions in the same order on every set, so
/// the bits are those of eight scalar sums. Also the lane-by-lane largest value (`r > k ? r :
/// k`, the compare-select of the scalar code).
///
/// # Safety
/// As for [`Lanes`]: a record pointer is valid for eight f64s, and an implementation's
/// methods run only on a CPU with its instruction set.
pub unsafe trait RecordSums: Copy {
    /// Eight running values.
    type Acc: Copy;
    /// Eight +0s.
    fn zero() -> Self::Acc;
    /// `acc + r`, lane by lane.
    unsafe fn add(acc: Self::Acc, r: *const f64) -> Self::Acc;
    /// `acc + (-r)` in lanes 0–2 (the force: the sign bit of r flipped, which for any r but a
    /// NaN is `acc - r`), `acc + r` in the others.
    unsafe fn sub_force(acc: Self::Acc, r: *const f64) -> Self::Acc;
    /// `r > k ? r : k`, lane by lane.
    unsafe fn max(k: Self::Acc, r: *const f64) -> Self::Acc;
    /// The eight values.
    fn out(acc: Self::Acc) -> [f64; 8];
}

// SAFETY: plain code.
unsafe impl RecordSums for Scalar {
    type Acc = [f64; 8];
    #[inline(always)]
    fn zero() -> [f64; 8] {
        [0.0; 8]
    }
    #[inline(always)]
    unsafe fn add(mut acc: [f64; 8], r: *const f64) -> [f64; 8] {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += *r.add(l);
        }
        acc
    }
    #[inline(always)]
    unsafe fn sub_force(mut acc: [f64; 8], r: *const f64) -> [f64; 8] {
        for (l, a) in acc.iter_mut().enumerate() {
            let x = *r.add(l);
            // `-x` flips the sign bit, as the vector paths do.
            *a += if l < 3 { -x } else { x };
        }
        acc
    }
    #[inline(always)]
    unsafe fn max(mut k: [f64; 8], r: *const f64) -> [f64; 8] {
        for (l, a) in k.iter_mut().enumerate() {
            let x = *r.add(l);
            *a = if x > *a { x } else { *a };
        }
        k
    }
    #[inline(always)]
    fn out(acc: [f64; 8]) -> [f64; 8] {
        acc
    }
}

/// A kernel over consecutive positions (contacts in list order, or spheres): `block::<S>(k)`
/// handles the `S::N` positions from `k`. [`run_blocks`] runs it over a range with the chosen
/// instruction set.
pub(super) trait Blocks {
    /// Positions `k..k + S::N`.
    ///
    /// # Safety
    /// As [`Lanes`]: the positions are in bounds of every column the kernel touches, and `S`'s
    /// instruction set is available.
    unsafe fn block<S: Lanes>(&self, k: usize);

    /// Positions `lo..hi`: full blocks of `S::N`, then the rest one by one with the same
    /// generic code, so the bits do not depend on where a block boundary falls. A kernel may
    /// reorder the work of its blocks (not their results) by overriding this.
    ///
    /// # Safety
    /// As [`Blocks::block`], for every position of `lo..hi`.
    #[inline(always)]
    unsafe fn range<S: Lanes>(&self, lo: usize, hi: usize)
    where
        Self: Sized,
    {
        blocks_range::<Self, S>(self, lo, hi)
    }
}

/// Positions `lo..hi`: full blocks of `S::N`, then the rest one by one with the same generic
/// code, so the bits do not depend on where a block boundary falls.
#[inline(always)]
pub(super) unsafe fn blocks_range<B: Blocks, S: Lanes>(b: &B, lo: usize, hi: usize) {
    let mut k = lo;
    while k + S::N <= hi {
        b.block::<S>(k);
        k += S::N;
    }
    while k < hi {
        b.block::<Scalar>(k);
        k += 1;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blocks_avx2<B: Blocks>(b: &B, lo: usize, hi: usize) {
    b.range::<Avx2>(lo, hi)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn blocks_avx512<B: Blocks>(b: &B, lo: usize, hi: usize) {
    b.range::<Avx512>(lo, hi)
}

/// Runs `b` over positions `lo..hi` with the instruction set `path`.
///
/// # Safety
/// `path` was checked against the CPU, and `lo..hi` is in bounds of what `b` touches.
pub(super) unsafe fn run_blocks<B: Blocks>(path: SimdPath, b: &B, lo: usize, hi: usize) {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => blocks_avx512(b, lo, hi),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => blocks_avx2(b, lo, hi),
        _ => b.range::<Scalar>(lo, hi),
    }
}

/// Defines `$name(path, $arg) -> $ret` as `$body`, compiled for AVX2 where `path` allows it
/// (an AVX-512 path's CPU has AVX2): for the reductions over whole columns that the serial
/// parts of a step do, which the compiler then vectorises four lanes wide.
macro_rules! column_reduction {
    ($(#[$doc:meta])* $name:ident($arg:ident: $ty:ty) -> $ret:ty $body:block) => {
        $(#[$doc])*
        pub(super) fn $name(path: SimdPath, $arg: $ty) -> $ret {
            #[inline(always)]
            fn plain($arg: $ty) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            fn avx2($arg: $ty) -> $ret {
                plain($arg)
            }
            match path {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the path was checked against the CPU when it was chosen.
                SimdPath::Avx2 | SimdPath::Avx512 => unsafe { avx2($arg) },
                _ => plain($arg),
            }
        }
    };
}

column_reduction! {
    /// Whether every value of `v.0` has the bits of `v.1`.
    all_bits_equal(v: (&[f64], f64)) -> bool {
        let x = v.1.to_bits();
        // Without an early exit, so that it vectorises.
        v.0.iter().fold(0, |a, y| a | (y.to_bits() ^ x)) == 0
    }
}

column_reduction! {
    /// The sum of `v`.
    sum_u16(v: &[u16]) -> u64 {
        v.iter().map(|&c| c as u64).sum()
    }
}

/// One lane: plain f64 code.
#[derive(Clone, Copy, Debug)]
pub struct Scalar;

unsafe impl Lanes for Scalar {
    const N: usize = 1;
    type F = f64;
    type M = bool;
    type I = u32;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    unsafe fn load(p: *const f64) -> f64 {
        *p
    }
    #[inline(always)]
    unsafe fn store(p: *mut f64, v: f64) {
        *p = v
    }
    #[inline(always)]
    unsafe fn load_idx(p: *const u32) -> u32 {
        *p
    }
    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: u32) -> f64 {
        *base.add(idx as usize)
    }
    type P = ();
    #[inline(always)]
    fn near(idx: u32, len: usize) -> Option<(usize, ())> {
        ((idx as usize) < len).then_some((idx as usize, ()))
    }
    #[inline(always)]
    unsafe fn load_near(base: *const f64, lo: usize, _: ()) -> f64 {
        *base.add(lo)
    }
    #[inline(always)]
    fn add(a: f64, b: f64) -> f64 {
        a + b
    }
    #[inline(always)]
    fn sub(a: f64, b: f64) -> f64 {
        a - b
    }
    #[inline(always)]
    fn mul(a: f64, b: f64) -> f64 {
        a * b
    }
    #[inline(always)]
    fn div(a: f64, b: f64) -> f64 {
        a / b
    }
    #[inline(always)]
    fn sqrt(a: f64) -> f64 {
        a.sqrt()
    }
    #[inline(always)]
    fn lt(a: f64, b: f64) -> bool {
        a < b
    }
    #[inline(always)]
    fn gt(a: f64, b: f64) -> bool {
        a > b
    }
    #[inline(always)]
    fn eq(a: f64, b: f64) -> bool {
        a == b
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn bits(m: bool) -> u32 {
        m as u32
    }
    #[inline(always)]
    unsafe fn store_records<const STREAM: bool, const RING: bool>(
        rows: [f64; 8],
        at: impl Fn(usize) -> *mut f64,
        ring: impl Fn(usize) -> *mut f64,
    ) {
        for (v, x) in rows.into_iter().enumerate() {
            *at(0).add(v) = x;
            if RING {
                *ring(0).add(v) = x;
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Lanes;
    use std::arch::x86_64::*;

    /// The smallest lane of `a` and the largest of `b` (four u32 lanes each): the end of the
    /// index range reductions of both `near`s.
    #[inline(always)]
    fn min_max_u32x4(a: __m128i, b: __m128i) -> (usize, usize) {
        // SAFETY: SSE4.1 integer operations, which every AVX2 CPU has (only reached from the
        // AVX2 and AVX-512 paths).
        unsafe {
            let (mut a, mut b) = (
                _mm_min_epu32(a, _mm_shuffle_epi32::<0b01001110>(a)),
                _mm_max_epu32(b, _mm_shuffle_epi32::<0b01001110>(b)),
            );
            a = _mm_min_epu32(a, _mm_shuffle_epi32::<0b10110001>(a));
            b = _mm_max_epu32(b, _mm_shuffle_epi32::<0b10110001>(b));
            (
                _mm_cvtsi128_si32(a) as u32 as usize,
                _mm_cvtsi128_si32(b) as u32 as usize,
            )
        }
    }

    /// Four lanes of AVX2.
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2;

    // SAFETY (whole impl): only reached through the dispatch, after AVX2 was detected; the
    // kernels are instantiated inside `#[target_feature(enable = "avx2")]` functions.
    unsafe impl Lanes for Avx2 {
        const N: usize = 4;
        type F = __m256d;
        type M = __m256d;
        type I = __m128i;
        #[inline(always)]
        fn splat(x: f64) -> __m256d {
            unsafe { _mm256_set1_pd(x) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> __m256d {
            _mm256_loadu_pd(p)
        }
        #[inline(always)]
        unsafe fn store(p: *mut f64, v: __m256d) {
            _mm256_storeu_pd(p, v)
        }
        #[inline(always)]
        unsafe fn load_idx(p: *const u32) -> __m128i {
            _mm_loadu_si128(p as *const __m128i)
        }
        #[inline(always)]
        unsafe fn gather(base: *const f64, idx: __m128i) -> __m256d {
            // Four loads and an insert rather than `vgatherdpd`: AMD's gathers are
            // microcoded, and on the AVX2-only EPYC (Zen 3) these loads made the settled
            // pile's step 17-19% faster (docs/performance.md); the values are the same bits.
            let i0 = _mm_cvtsi128_si32(idx) as u32 as usize;
            let i1 = _mm_extract_epi32::<1>(idx) as u32 as usize;
            let i2 = _mm_extract_epi32::<2>(idx) as u32 as usize;
            let i3 = _mm_extract_epi32::<3>(idx) as u32 as usize;
            let lo = _mm_loadh_pd(_mm_load_sd(base.add(i0)), base.add(i1));
            let hi = _mm_loadh_pd(_mm_load_sd(base.add(i2)), base.add(i3));
            _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(lo), hi)
        }
        type P = __m256i;
        #[inline(always)]
        fn near(idx: __m128i, len: usize) -> Option<(usize, __m256i)> {
            unsafe {
                let (lo, hi) = min_max_u32x4(idx, idx);
                // Not `bool::then`: see the AVX-512 `near`.
                if hi < lo + 4 && lo + 4 <= len {
                    // Lane l takes the two 32-bit halves 2 r and 2 r + 1 of element r.
                    let rel = _mm_sub_epi32(idx, _mm_set1_epi32(lo as i32));
                    let t = _mm256_slli_epi64::<1>(_mm256_cvtepu32_epi64(rel));
                    let odd = _mm256_add_epi64(t, _mm256_set1_epi64x(1));
                    Some((lo, _mm256_or_si256(t, _mm256_slli_epi64::<32>(odd))))
                } else {
                    None
                }
            }
        }
        #[inline(always)]
        unsafe fn load_near(base: *const f64, lo: usize, p: __m256i) -> __m256d {
            let v = _mm256_castpd_ps(_mm256_loadu_pd(base.add(lo)));
            _mm256_castps_pd(_mm256_permutevar8x32_ps(v, p))
        }
        #[inline(always)]
        fn add(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_mul_pd(a, b) }
        }
        #[inline(always)]
        fn div(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_div_pd(a, b) }
        }
        #[inline(always)]
        fn sqrt(a: __m256d) -> __m256d {
            unsafe { _mm256_sqrt_pd(a) }
        }
        #[inline(always)]
        fn lt(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) }
        }
        #[inline(always)]
        fn gt(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(a, b) }
        }
        #[inline(always)]
        fn eq(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(a, b) }
        }
        #[inline(always)]
        fn select(m: __m256d, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_blendv_pd(b, a, m) }
        }
        #[inline(always)]
        fn any(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn all(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) == 0xf }
        }
        #[inline(always)]
        fn bits(m: __m256d) -> u32 {
            unsafe { _mm256_movemask_pd(m) as u32 }
        }
        #[inline(always)]
        unsafe fn store_records<const STREAM: bool, const RING: bool>(
            r: [__m256d; 8],
            at: impl Fn(usize) -> *mut f64,
            ring: impl Fn(usize) -> *mut f64,
        ) {
            #[inline(always)]
            unsafe fn put<const STREAM: bool>(q: *mut f64, v: __m256d) {
                if STREAM {
                    _mm256_stream_pd(q, v)
                } else {
                    _mm256_storeu_pd(q, v)
                }
            }
            // Each record's address once (through the slots: a load that the stores below
            // might alias, so asked again for each half unless taken here).
            let at: [*mut f64; 4] = std::array::from_fn(&at);
            let ring: [*mut f64; 4] = if RING {
                std::array::from_fn(&ring)
            } else {
                [std::ptr::null_mut(); 4]
            };
            // Two 4 x 4 transposes: rows 0-3 give each record's first half, rows 4-7 its
            // second.
            for h in 0..2 {
                let [r0, r1, r2, r3] = [r[4 * h], r[4 * h + 1], r[4 * h + 2], r[4 * h + 3]];
                let t0 = _mm256_unpacklo_pd(r0, r1);
                let t1 = _mm256_unpackhi_pd(r0, r1);
                let t2 = _mm256_unpacklo_pd(r2, r3);
                let t3 = _mm256_unpackhi_pd(r2, r3);
                let v = [
                    _mm256_permute2f128_pd::<0x20>(t0, t2),
                    _mm256_permute2f128_pd::<0x20>(t1, t3),
                    _mm256_permute2f128_pd::<0x31>(t0, t2),
                    _mm256_permute2f128_pd::<0x31>(t1, t3),
                ];
                for (l, &v) in v.iter().enumerate() {
                    put::<STREAM>(at[l].add(4 * h), v);
                    if RING {
                        put::<false>(ring[l].add(4 * h), v);
                    }
                }
            }
        }
    }

    /// Eight lanes of AVX-512F.
    #[derive(Clone, Copy, Debug)]
    pub struct Avx512;

    // SAFETY (whole impl): only reached through the dispatch, after AVX-512F was detected; the
    // kernels are instantiated inside `#[target_feature(enable = "avx512f")]` functions.
    unsafe impl Lanes for Avx512 {
        const N: usize = 8;
        type F = __m512d;
        type M = __mmask8;
        type I = __m256i;
        #[inline(always)]
        fn splat(x: f64) -> __m512d {
            unsafe { _mm512_set1_pd(x) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> __m512d {
            _mm512_loadu_pd(p)
        }
        #[inline(always)]
        unsafe fn store(p: *mut f64, v: __m512d) {
            _mm512_storeu_pd(p, v)
        }
        #[inline(always)]
        unsafe fn load_idx(p: *const u32) -> __m256i {
            _mm256_loadu_si256(p as *const __m256i)
        }
        #[inline(always)]
        unsafe fn gather(base: *const f64, idx: __m256i) -> __m512d {
            _mm512_i32gather_pd::<8>(idx, base)
        }
        type P = __m512i;
        #[inline(always)]
        fn near(idx: __m256i, len: usize) -> Option<(usize, __m512i)> {
            unsafe {
                let (l, h) = (
                    _mm256_castsi256_si128(idx),
                    _mm256_extracti128_si256::<1>(idx),
                );
                let (lo, hi) = min_max_u32x4(_mm_min_epu32(l, h), _mm_max_epu32(l, h));
                // Not `bool::then`: its closure would not inherit the caller's target
                // features, and the intrinsics in it would be calls.
                if hi < lo + 8 && lo + 8 <= len {
                    let rel = _mm256_sub_epi32(idx, _mm256_set1_epi32(lo as i32));
                    Some((lo, _mm512_cvtepu32_epi64(rel)))
                } else {
                    None
                }
            }
        }
        #[inline(always)]
        unsafe fn load_near(base: *const f64, lo: usize, p: __m512i) -> __m512d {
            _mm512_permutexvar_pd(p, _mm512_loadu_pd(base.add(lo)))
        }
        #[inline(always)]
        fn add(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_mul_pd(a, b) }
        }
        #[inline(always)]
        fn div(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_div_pd(a, b) }
        }
        #[inline(always)]
        fn sqrt(a: __m512d) -> __m512d {
            unsafe { _mm512_sqrt_pd(a) }
        }
        #[inline(always)]
        fn lt(a: __m512d, b: __m512d) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b) }
        }
        #[inline(always)]
        fn gt(a: __m512d, b: __m512d) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a, b) }
        }
        #[inline(always)]
        fn eq(a: __m512d, b: __m512d) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(a, b) }
        }
        #[inline(always)]
        fn select(m: __mmask8, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_mask_blend_pd(m, b, a) }
        }
        #[inline(always)]
        fn any(m: __mmask8) -> bool {
            m != 0
        }
        #[inline(always)]
        fn all(m: __mmask8) -> bool {
            m == 0xff
        }
        #[inline(always)]
        fn bits(m: __mmask8) -> u32 {
            m as u32
        }
        #[inline(always)]
        unsafe fn store_records<const STREAM: bool, const RING: bool>(
            r: [__m512d; 8],
            at: impl Fn(usize) -> *mut f64,
            ring: impl Fn(usize) -> *mut f64,
        ) {
            #[inline(always)]
            unsafe fn put<const STREAM: bool>(q: *mut f64, v: __m512d) {
                if STREAM {
                    _mm512_stream_pd(q, v)
                } else {
                    _mm512_storeu_pd(q, v)
                }
            }
            // An 8 x 8 transpose in three rounds: pairs of rows interleaved within 128-bit
            // chunks, then chunks of two such within 256-bit halves, then the halves.
            let a: [__m512d; 8] = [
                _mm512_unpacklo_pd(r[0], r[1]),
                _mm512_unpackhi_pd(r[0], r[1]),
                _mm512_unpacklo_pd(r[2], r[3]),
                _mm512_unpackhi_pd(r[2], r[3]),
                _mm512_unpacklo_pd(r[4], r[5]),
                _mm512_unpackhi_pd(r[4], r[5]),
                _mm512_unpacklo_pd(r[6], r[7]),
                _mm512_unpackhi_pd(r[6], r[7]),
            ];
            let even = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
            let odd = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
            // b[0]: lanes 0 and 4 of rows 0-3; b[1]: lanes 1 and 5; b[2]: 2 and 6; b[3]: 3
            // and 7; b[4..8] the same of rows 4-7.
            let b: [__m512d; 8] = [
                _mm512_permutex2var_pd(a[0], even, a[2]),
                _mm512_permutex2var_pd(a[1], even, a[3]),
                _mm512_permutex2var_pd(a[0], odd, a[2]),
                _mm512_permutex2var_pd(a[1], odd, a[3]),
                _mm512_permutex2var_pd(a[4], even, a[6]),
                _mm512_permutex2var_pd(a[5], even, a[7]),
                _mm512_permutex2var_pd(a[4], odd, a[6]),
                _mm512_permutex2var_pd(a[5], odd, a[7]),
            ];
            for l in 0..4 {
                let lo = _mm512_shuffle_f64x2::<0x44>(b[l], b[l + 4]);
                let hi = _mm512_shuffle_f64x2::<0xee>(b[l], b[l + 4]);
                put::<STREAM>(at(l), lo);
                put::<STREAM>(at(l + 4), hi);
                if RING {
                    put::<false>(ring(l), lo);
                    put::<false>(ring(l + 4), hi);
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86_records {
    use super::{Avx2, Avx512, RecordSums};
    use std::arch::x86_64::*;

    // SAFETY (whole impl): only reached from the gather's AVX2 instantiation, after AVX2 was
    // detected.
    unsafe impl RecordSums for Avx2 {
        type Acc = (__m256d, __m256d);
        #[inline(always)]
        fn zero() -> (__m256d, __m256d) {
            unsafe { (_mm256_setzero_pd(), _mm256_setzero_pd()) }
        }
        #[inline(always)]
        unsafe fn add(a: (__m256d, __m256d), r: *const f64) -> (__m256d, __m256d) {
            (
                _mm256_add_pd(a.0, _mm256_loadu_pd(r)),
                _mm256_add_pd(a.1, _mm256_loadu_pd(r.add(4))),
            )
        }
        #[inline(always)]
        unsafe fn sub_force(a: (__m256d, __m256d), r: *const f64) -> (__m256d, __m256d) {
            let sign = _mm256_castsi256_pd(_mm256_set_epi64x(0, i64::MIN, i64::MIN, i64::MIN));
            (
                _mm256_add_pd(a.0, _mm256_xor_pd(_mm256_loadu_pd(r), sign)),
                _mm256_add_pd(a.1, _mm256_loadu_pd(r.add(4))),
            )
        }
        #[inline(always)]
        unsafe fn max(k: (__m256d, __m256d), r: *const f64) -> (__m256d, __m256d) {
            // MAXPD gives its first operand where it is greater, else the second.
            (
                _mm256_max_pd(_mm256_loadu_pd(r), k.0),
                _mm256_max_pd(_mm256_loadu_pd(r.add(4)), k.1),
            )
        }
        #[inline(always)]
        fn out(a: (__m256d, __m256d)) -> [f64; 8] {
            let mut o = [0.0; 8];
            // SAFETY: o holds eight f64s.
            unsafe {
                _mm256_storeu_pd(o.as_mut_ptr(), a.0);
                _mm256_storeu_pd(o.as_mut_ptr().add(4), a.1);
            }
            o
        }
    }

    // SAFETY (whole impl): only reached from the gather's AVX-512 instantiation, after
    // AVX-512F was detected.
    unsafe impl RecordSums for Avx512 {
        type Acc = __m512d;
        #[inline(always)]
        fn zero() -> __m512d {
            unsafe { _mm512_setzero_pd() }
        }
        #[inline(always)]
        unsafe fn add(a: __m512d, r: *const f64) -> __m512d {
            _mm512_add_pd(a, _mm512_loadu_pd(r))
        }
        #[inline(always)]
        unsafe fn sub_force(a: __m512d, r: *const f64) -> __m512d {
            // The sign bit flipped off the sum's chain of dependent additions.
            let sign = _mm512_set_epi64(0, 0, 0, 0, 0, i64::MIN, i64::MIN, i64::MIN);
            let x = _mm512_xor_si512(_mm512_castpd_si512(_mm512_loadu_pd(r)), sign);
            _mm512_add_pd(a, _mm512_castsi512_pd(x))
        }
        #[inline(always)]
        unsafe fn max(k: __m512d, r: *const f64) -> __m512d {
            // MAXPD gives its first operand where it is greater, else the second.
            _mm512_max_pd(_mm512_loadu_pd(r), k)
        }
        #[inline(always)]
        fn out(a: __m512d) -> [f64; 8] {
            let mut o = [0.0; 8];
            // SAFETY: o holds eight f64s.
            unsafe { _mm512_storeu_pd(o.as_mut_ptr(), a) };
            o
        }
    }
}

/// N lanes with arithmetic operators, so kernels read like the scalar law.
#[derive(Clone, Copy)]
pub struct V<S: Lanes>(pub S::F);

impl<S: Lanes> V<S> {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        V(S::splat(x))
    }
    /// Square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        V(S::sqrt(self.0))
    }
    /// `if self > o { self } else { o }`.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        V(S::select(S::gt(self.0, o.0), self.0, o.0))
    }
    /// `if self < o { self } else { o }`.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        V(S::select(S::lt(self.0, o.0), self.0, o.0))
    }
    /// Lane-wise `self > o`.
    #[inline(always)]
    pub fn gt(self, o: Self) -> S::M {
        S::gt(self.0, o.0)
    }
    /// Lane-wise `self < o`.
    #[inline(always)]
    pub fn lt(self, o: Self) -> S::M {
        S::lt(self.0, o.0)
    }
    /// Lane-wise `self == o`.
    #[inline(always)]
    pub fn eq(self, o: Self) -> S::M {
        S::eq(self.0, o.0)
    }
    /// `m ? a : b`.
    #[inline(always)]
    pub fn select(m: S::M, a: Self, b: Self) -> Self {
        V(S::select(m, a.0, b.0))
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:ident) => {
        impl<S: Lanes> $tr for V<S> {
            type Output = V<S>;
            #[inline(always)]
            fn $f(self, o: V<S>) -> V<S> {
                V(S::$op(self.0, o.0))
            }
        }
    };
}
binop!(Add, add, add);
binop!(Sub, sub, sub);
binop!(Mul, mul, mul);
binop!(Div, div, div);

impl<S: Lanes> Neg for V<S> {
    type Output = V<S>;
    /// Exact negation (0 - x would turn -0 into +0; this flips the sign bit as `-x` does).
    #[inline(always)]
    fn neg(self) -> V<S> {
        V(S::mul(self.0, S::splat(-1.0)))
    }
}

/// A 3-vector of lanes, with the operations of [`crate::math::Vec3`] in the same order.
#[derive(Clone, Copy)]
pub struct V3<S: Lanes> {
    /// x components.
    pub x: V<S>,
    /// y components.
    pub y: V<S>,
    /// z components.
    pub z: V<S>,
}

impl<S: Lanes> V3<S> {
    /// Builds from components.
    #[inline(always)]
    pub fn new(x: V<S>, y: V<S>, z: V<S>) -> Self {
        V3 { x, y, z }
    }
    /// Every lane zero.
    #[inline(always)]
    pub fn zero() -> Self {
        let z = V::splat(0.0);
        V3 { x: z, y: z, z }
    }
    /// Dot product, (x x' + y y') + z z'.
    #[inline(always)]
    pub fn dot(self, o: Self) -> V<S> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Squared norm.
    #[inline(always)]
    pub fn norm2(self) -> V<S> {
        self.dot(self)
    }
    /// Cross product `self × o`.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Each component times `s`.
    #[inline(always)]
    pub fn scale(self, s: V<S>) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
    /// Lane-wise `m ? a : b`.
    #[inline(always)]
    pub fn select(m: S::M, a: Self, b: Self) -> Self {
        V3::new(
            V::select(m, a.x, b.x),
            V::select(m, a.y, b.y),
            V::select(m, a.z, b.z),
        )
    }
}

impl<S: Lanes> Add for V3<S> {
    type Output = V3<S>;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<S: Lanes> Sub for V3<S> {
    type Output = V3<S>;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<S: Lanes> Neg for V3<S> {
    type Output = V3<S>;
    /// Exact negation of each component (see [`V`]'s `neg`).
    #[inline(always)]
    fn neg(self) -> Self {
        V3::new(-self.x, -self.y, -self.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest lane count.
    const MAX_N: usize = 8;

    /// `near` finds exactly the index sets that fit in one vector from their smallest index,
    /// and `load_near` then gives what `gather` gives, on every path this CPU has.
    fn check_near<S: Lanes>(path: SimdPath) {
        let len = 40;
        let col: Vec<f64> = (0..len).map(|k| 1.5 * k as f64 - 7.25).collect();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |m: u32| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % m as u64) as u32
        };
        let (mut found, mut missed) = (0, 0);
        for case in 0..4000 {
            // Sorted runs (as the pair list's i), shuffled ones, spread ones, and ones at the end.
            let lo = next(len as u32);
            let span = [S::N as u32, S::N as u32 + 3, len as u32][case % 3];
            let mut idx = [0u32; MAX_N];
            for v in idx.iter_mut().take(S::N) {
                *v = (lo + next(span)).min(len as u32 - 1);
            }
            if case % 2 == 0 {
                idx[..S::N].sort_unstable();
            }
            let (mn, mx) = (
                idx[..S::N].iter().min().unwrap(),
                idx[..S::N].iter().max().unwrap(),
            );
            let fits = (*mx as usize) < *mn as usize + S::N && *mn as usize + S::N <= len;
            // SAFETY: the indices are below `len`; `path` is supported (checked by the caller).
            unsafe {
                let i = S::load_idx(idx.as_ptr());
                let want = S::gather(col.as_ptr(), i);
                let mut a = [0.0; MAX_N];
                let mut b = [0.0; MAX_N];
                S::store(a.as_mut_ptr(), want);
                match S::near(i, len) {
                    Some((l, p)) => {
                        assert!(fits, "{path:?}: near for {:?}", &idx[..S::N]);
                        assert_eq!(l, *mn as usize);
                        S::store(b.as_mut_ptr(), S::load_near(col.as_ptr(), l, p));
                        assert_eq!(a, b, "{path:?}: {:?}", &idx[..S::N]);
                        found += 1;
                    }
                    None => {
                        assert!(!fits, "{path:?}: missed {:?}", &idx[..S::N]);
                        missed += 1;
                    }
                }
            }
        }
        // One lane is always near; wider ones must see both outcomes.
        assert!(
            found > 100 && (S::N == 1 || missed > 100),
            "{path:?}: {found}, {missed}"
        );
    }

    #[test]
    fn near_loads_match_gathers_on_every_path() {
        for path in SimdPath::all_supported() {
            // Only paths this CPU supports (the intrinsics need the CPU to have them).
            match path {
                SimdPath::Scalar => check_near::<Scalar>(path),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => check_near::<Avx2>(path),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => check_near::<Avx512>(path),
                #[allow(unreachable_patterns)]
                _ => {}
            }
        }
    }

    /// The records' sums on path `R` over `recs` (every third added as the second body's,
    /// the rest as the first's) and their lane-by-lane maxima, as bits.
    fn record_sums<R: RecordSums>(recs: &[[f64; 8]]) -> ([u64; 8], [u64; 8]) {
        let (mut acc, mut k) = (R::zero(), R::zero());
        for (q, r) in recs.iter().enumerate() {
            // SAFETY: each record holds eight f64s; the path is supported (the caller checks).
            unsafe {
                acc = if q % 3 == 2 {
                    R::sub_force(acc, r.as_ptr())
                } else {
                    R::add(acc, r.as_ptr())
                };
                k = R::max(k, r.as_ptr());
            }
        }
        (R::out(acc).map(bits), R::out(k).map(bits))
    }

    /// The bits of `x`, every NaN as one: Rust's arithmetic leaves a NaN's sign unspecified
    /// (LLVM may turn `a + (-b)` into `a - b`), so a NaN must stay a NaN, its sign aside.
    fn bits(x: f64) -> u64 {
        if x.is_nan() {
            f64::NAN.to_bits()
        } else {
            x.to_bits()
        }
    }

    /// Every path's record sums and maxima have the bits of the plain code's, with signed
    /// zeros, equal values and a NaN among the records (and with none: the NaN-free sums are
    /// checked apart, so that the NaN cannot hide them).
    #[test]
    fn record_sums_match_the_plain_code_on_every_path() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let specials = [0.0, -0.0, 1.0, -1.0, 1e-300, f64::NAN];
        let recs: Vec<[f64; 8]> = (0..200)
            .map(|_| {
                std::array::from_fn(|_| {
                    let u = next();
                    if u % 5 == 0 {
                        specials[(u >> 8) as usize % specials.len()]
                    } else {
                        (u >> 11) as f64 / (1u64 << 40) as f64 - 2048.0
                    }
                })
            })
            .collect();
        let want = plain_sums(&recs);
        assert!(
            want.0.contains(&f64::NAN.to_bits()),
            "a NaN reaches the sums"
        );
        check_record_sums(&recs, want);
        // Without the NaNs, every sum and maximum is a number.
        let clean: Vec<[f64; 8]> = recs
            .iter()
            .map(|r| r.map(|x| if x.is_nan() { 0.5 } else { x }))
            .collect();
        let want = plain_sums(&clean);
        assert!(want.0.iter().all(|&x| x != bits(f64::NAN) && x != 0));
        check_record_sums(&clean, want);
    }

    /// The sums and maxima of [`record_sums`], written out in plain code.
    fn plain_sums(recs: &[[f64; 8]]) -> ([u64; 8], [u64; 8]) {
        let mut sum = [0.0f64; 8];
        let mut max = [0.0f64; 8];
        for (q, r) in recs.iter().enumerate() {
            for l in 0..8 {
                sum[l] += if q % 3 == 2 && l < 3 { -r[l] } else { r[l] };
                max[l] = if r[l] > max[l] { r[l] } else { max[l] };
            }
        }
        (sum.map(bits), max.map(bits))
    }

    fn check_record_sums(recs: &[[f64; 8]], want: ([u64; 8], [u64; 8])) {
        assert_eq!(record_sums::<Scalar>(recs), want, "scalar");
        for path in SimdPath::all_supported() {
            // Typed, so that without x86's arms (another architecture) it still compiles.
            let got: Option<([u64; 8], [u64; 8])> = match path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => Some(record_sums::<Avx2>(recs)),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => Some(record_sums::<Avx512>(recs)),
                _ => None,
            };
            if let Some(got) = got {
                assert_eq!(got, want, "{path:?}");
            }
        }
    }
}
