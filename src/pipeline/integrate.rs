//! Velocity Verlet's kicks and drift over the particle columns, as [`Lanes`] kernels (eight,
//! four or one sphere at a time, the same bits on every path):
//!
//! - [`drift`]: the first half kick and the drift, v += F/m dt/2, omega += T/I dt/2,
//!   x += v dt, and the largest squared displacement since the last neighbour build;
//! - [`damp_and_kick`]: the paper's particle damping on the gathered forces and the second
//!   half kick, with each sphere's damping power.

use super::simd::{Lanes, Scalar, SimdPath, V, V3};
use crate::columns::Vec3Column;
use crate::contact::{MassProportional, StiffnessSource};

/// Raw column pointers of one chunk (sphere `lo` of the set at offset 0).
#[derive(Clone, Copy)]
pub(super) struct Cols {
    pub pos: [*mut f64; 3],
    pub vel: [*mut f64; 3],
    pub omega: [*mut f64; 3],
    pub force: [*mut f64; 3],
    pub torque: [*mut f64; 3],
    pub mass: *const f64,
    pub inertia: *const f64,
}

impl Cols {
    /// Pointers to the columns, offset to sphere `lo`. Every column must have at least
    /// `lo + len` entries where `len` is what the caller passes to a kernel.
    pub fn new(
        pos: &mut Vec3Column,
        vel: &mut Vec3Column,
        omega: &mut Vec3Column,
        force: &mut Vec3Column,
        torque: &mut Vec3Column,
        mass: &[f64],
        inertia: &[f64],
    ) -> Cols {
        let p = |c: &mut Vec3Column| [c.x.as_mut_ptr(), c.y.as_mut_ptr(), c.z.as_mut_ptr()];
        Cols {
            pos: p(pos),
            vel: p(vel),
            omega: p(omega),
            force: p(force),
            torque: p(torque),
            mass: mass.as_ptr(),
            inertia: inertia.as_ptr(),
        }
    }
}

/// The x, y and z columns of the positions at the last neighbour build.
#[derive(Clone, Copy)]
pub(super) struct Build(pub [*const f64; 3]);

// SAFETY: read only, while no one writes them (the drift does not).
unsafe impl Send for Build {}
unsafe impl Sync for Build {}

// SAFETY: each chunk of spheres is touched by one thread only; the pointed-to columns outlive
// every pass that uses them.
unsafe impl Send for Cols {}
unsafe impl Sync for Cols {}

#[inline(always)]
unsafe fn load3<S: Lanes>(c: [*mut f64; 3], i: usize) -> V3<S> {
    V3::new(
        V(S::load(c[0].add(i))),
        V(S::load(c[1].add(i))),
        V(S::load(c[2].add(i))),
    )
}

#[inline(always)]
unsafe fn store3<S: Lanes>(c: [*mut f64; 3], i: usize, v: V3<S>) {
    S::store(c[0].add(i), v.x.0);
    S::store(c[1].add(i), v.y.0);
    S::store(c[2].add(i), v.z.0);
}

/// The drift for spheres `i..i + S::N`; returns their largest squared displacement from
/// `build` (zeros without one).
#[inline(always)]
unsafe fn drift_block<S: Lanes>(c: &Cols, build: Option<Build>, i: usize, dt: f64) -> V<S> {
    let half = V::<S>::splat(0.5 * dt);
    let dt = V::<S>::splat(dt);
    let m = V::<S>(S::load(c.mass.add(i)));
    let inertia = V::<S>(S::load(c.inertia.add(i)));
    // New values go through locals and are stored once.
    let v = load3::<S>(c.vel, i) + load3::<S>(c.force, i).scale(half / m);
    store3(c.vel, i, v);
    let w = load3::<S>(c.omega, i) + load3::<S>(c.torque, i).scale(half / inertia);
    store3(c.omega, i, w);
    let x = load3::<S>(c.pos, i) + v.scale(dt);
    store3(c.pos, i, x);
    match build {
        Some(Build(b)) => {
            let b = V3::new(
                V(S::load(b[0].add(i))),
                V(S::load(b[1].add(i))),
                V(S::load(b[2].add(i))),
            );
            (x - b).norm2()
        }
        None => V::splat(0.0),
    }
}

#[inline(always)]
unsafe fn drift_range<S: Lanes>(
    c: &Cols,
    build: Option<Build>,
    lo: usize,
    hi: usize,
    dt: f64,
) -> f64 {
    let mut i = lo;
    let mut m2 = V::<S>::splat(0.0);
    while i + S::N <= hi {
        // Displacements are finite and >= 0, so the compare-select max is exact in any order.
        m2 = drift_block::<S>(c, build, i, dt).max(m2);
        i += S::N;
    }
    let mut lanes = [0.0f64; 8];
    S::store(lanes.as_mut_ptr(), m2.0);
    let mut best = lanes[..S::N]
        .iter()
        .fold(0.0f64, |a, &b| if b > a { b } else { a });
    while i < hi {
        let d2 = drift_block::<Scalar>(c, build, i, dt).0;
        best = if d2 > best { d2 } else { best };
        i += 1;
    }
    best
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn drift_avx2(c: &Cols, b: Option<Build>, lo: usize, hi: usize, dt: f64) -> f64 {
    drift_range::<super::simd::Avx2>(c, b, lo, hi, dt)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn drift_avx512(c: &Cols, b: Option<Build>, lo: usize, hi: usize, dt: f64) -> f64 {
    drift_range::<super::simd::Avx512>(c, b, lo, hi, dt)
}

/// Drift of spheres `lo..hi`; returns their largest squared displacement since the build
/// whose positions are `build` (0 without one), m².
///
/// # Safety
/// Every column of `c` (and of `build`) has at least `hi` entries, no other thread touches
/// spheres `lo..hi`, and `path` runs on this CPU.
pub(super) unsafe fn drift(
    path: SimdPath,
    c: &Cols,
    build: Option<Build>,
    lo: usize,
    hi: usize,
    dt: f64,
) -> f64 {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => drift_avx512(c, build, lo, hi, dt),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => drift_avx2(c, build, lo, hi, dt),
        _ => drift_range::<Scalar>(c, build, lo, hi, dt),
    }
}

/// What the second half of the step needs besides the columns.
#[derive(Clone, Copy)]
pub(super) struct KickCtx {
    /// Largest contact stiffness of each sphere, N/m.
    pub kmax: *mut f64,
    /// Each sphere's damping power (F_d . v + M_d . omega after the kick), W: output.
    pub power: *mut f64,
    /// The paper's damping, if on.
    pub damping: Option<MassProportional>,
    /// Whether to kick (false: forces only).
    pub kick: bool,
    /// Half the time step, s.
    pub half: f64,
}

unsafe impl Send for KickCtx {}
unsafe impl Sync for KickCtx {}

/// Damping and the second half kick for spheres `i..i + S::N`: exactly the per-sphere code
/// it replaces (F_d = -c v with c = 2 beta sqrt(m k) while the sphere touches something,
/// M_d = -c (I/m) omega; then v += F/m dt/2, omega += T/I dt/2).
#[inline(always)]
unsafe fn kick_block<S: Lanes>(c: &Cols, k: &KickCtx, i: usize) {
    let zero = V::<S>::splat(0.0);
    let m = V::<S>(S::load(c.mass.add(i)));
    let inertia = V::<S>(S::load(c.inertia.add(i)));
    let v = load3::<S>(c.vel, i);
    let w = load3::<S>(c.omega, i);
    let mut fd = V3::<S>::zero();
    let mut td = V3::<S>::zero();
    if let Some(d) = k.damping {
        let kmax = V::<S>(S::load(k.kmax.add(i)));
        let stiff = match d.stiffness {
            StiffnessSource::Current => kmax,
            StiffnessSource::Fixed(kf) => V::splat(kf),
        };
        // `MassProportional::coefficient`: zero without a contact.
        let cd = V::select(
            kmax.gt(zero),
            V::splat(2.0 * d.beta) * (m * stiff).sqrt(),
            zero,
        );
        let on = cd.gt(zero);
        fd = V3::select(on, v.scale(-cd), V3::zero());
        if d.rotation {
            td = V3::select(on, w.scale(-cd * inertia / m), V3::zero());
        }
    }
    let f = load3::<S>(c.force, i) + fd;
    let t = load3::<S>(c.torque, i) + td;
    store3(c.force, i, f);
    store3(c.torque, i, t);
    if k.kick {
        let half = V::<S>::splat(k.half);
        let v1 = v + f.scale(half / m);
        let w1 = w + t.scale(half / inertia);
        store3(c.vel, i, v1);
        store3(c.omega, i, w1);
        S::store(k.power.add(i), (fd.dot(v1) + td.dot(w1)).0);
    }
}

#[inline(always)]
unsafe fn kick_range<S: Lanes>(c: &Cols, k: &KickCtx, lo: usize, hi: usize) {
    let mut i = lo;
    while i + S::N <= hi {
        kick_block::<S>(c, k, i);
        i += S::N;
    }
    while i < hi {
        kick_block::<Scalar>(c, k, i);
        i += 1;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn kick_avx2(c: &Cols, k: &KickCtx, lo: usize, hi: usize) {
    kick_range::<super::simd::Avx2>(c, k, lo, hi)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn kick_avx512(c: &Cols, k: &KickCtx, lo: usize, hi: usize) {
    kick_range::<super::simd::Avx512>(c, k, lo, hi)
}

/// Damping and second half kick of spheres `lo..hi`.
///
/// # Safety
/// As for [`drift`]; `kmax` and `power` have at least `hi` entries.
pub(super) unsafe fn damp_and_kick(path: SimdPath, c: &Cols, k: &KickCtx, lo: usize, hi: usize) {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => kick_avx512(c, k, lo, hi),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => kick_avx2(c, k, lo, hi),
        _ => kick_range::<Scalar>(c, k, lo, hi),
    }
}
