//! Velocity Verlet's kicks and drift over the particle columns, as [`Lanes`] kernels (eight,
//! four or one sphere at a time, the same bits on every path):
//!
//! - [`drift`]: the first half kick and the drift, v += F/m dt/2, omega += T/I dt/2,
//!   x += v dt, and the largest squared displacement since the last neighbour build;
//! - [`damp_and_kick`]: the paper's particle damping on the gathered forces and the second
//!   half kick, with each sphere's damping power;
//! - [`kick_and_drift`]: both, one after the other, in one pass (the next step's drift done
//!   by this step's gather, with one division by the mass and the inertia fewer).

use super::simd::{run_blocks, Blocks, Lanes, Scalar, SimdPath, V, V3};
use crate::columns::Vec3Column;
use crate::contact::{LocalDamping, MassProportional, StiffnessSource};
use crate::particles::ParticleSet;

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
    pub radius: *const f64,
    pub material: *const u16,
}

impl Cols {
    /// Pointers to the columns of `ps`, whose columns must all have `ps.len()` entries
    /// (checked); the kernels are then given sphere ranges within `0..ps.len()`.
    pub fn of(ps: &mut ParticleSet) -> Cols {
        assert!(ps.is_consistent());
        let p = |c: &mut Vec3Column| [c.x.as_mut_ptr(), c.y.as_mut_ptr(), c.z.as_mut_ptr()];
        Cols {
            pos: p(&mut ps.pos),
            vel: p(&mut ps.vel),
            omega: p(&mut ps.omega),
            force: p(&mut ps.force),
            torque: p(&mut ps.torque),
            mass: ps.mass.as_ptr(),
            inertia: ps.inertia.as_ptr(),
            radius: ps.radius.as_ptr(),
            material: ps.material.as_ptr(),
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
unsafe fn load3<S: Lanes>(c: [*const f64; 3], i: usize) -> V3<S> {
    V3::new(
        V(S::load(c[0].add(i))),
        V(S::load(c[1].add(i))),
        V(S::load(c[2].add(i))),
    )
}

/// Columns `o..o + 3` of `e`.
#[inline(always)]
fn c3(e: [*mut f64; 6], o: usize) -> [*mut f64; 3] {
    [e[o], e[o + 1], e[o + 2]]
}

/// The same columns, for reading.
#[inline(always)]
fn ro(c: [*mut f64; 3]) -> [*const f64; 3] {
    c.map(|p| p as *const f64)
}

#[inline(always)]
unsafe fn store3<S: Lanes>(c: [*mut f64; 3], i: usize, v: V3<S>) {
    S::store(c[0].add(i), v.x.0);
    S::store(c[1].add(i), v.y.0);
    S::store(c[2].add(i), v.z.0);
}

/// What the drift measures of the spheres' motion since the last neighbour builds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct DriftStats {
    /// Largest squared displacement since the last full build, m².
    pub max_d2: f64,
    /// Smallest and largest displacement component since the last full build (x, y, z), m:
    /// a box that holds every sphere's displacement, so no two spheres moved relative to each
    /// other by more than its diagonal.
    pub lo: [f64; 3],
    /// See `lo`.
    pub hi: [f64; 3],
    /// Largest squared displacement since the last build of the sphere–wall list, m².
    pub max_wall_d2: f64,
}

impl DriftStats {
    /// No sphere yet: the identity of [`DriftStats::merge`] (an empty displacement box).
    pub const EMPTY: DriftStats = DriftStats {
        max_d2: 0.0,
        lo: [f64::INFINITY; 3],
        hi: [f64::NEG_INFINITY; 3],
        max_wall_d2: 0.0,
    };

    /// Both chunks' extremes (exact in any order: only comparisons).
    pub fn merge(self, o: DriftStats) -> DriftStats {
        let mx = |a: f64, b: f64| if b > a { b } else { a };
        let mn = |a: f64, b: f64| if b < a { b } else { a };
        DriftStats {
            max_d2: mx(self.max_d2, o.max_d2),
            lo: [0, 1, 2].map(|c| mn(self.lo[c], o.lo[c])),
            hi: [0, 1, 2].map(|c| mx(self.hi[c], o.hi[c])),
            max_wall_d2: mx(self.max_wall_d2, o.max_wall_d2),
        }
    }

    /// Diagonal of the displacement box, m: no pair's distance changed by more.
    pub fn relative(&self) -> f64 {
        let d = [0, 1, 2].map(|c| (self.hi[c] - self.lo[c]).max(0.0));
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }
}

/// Lane-wise running extremes of [`DriftStats`].
#[derive(Clone, Copy)]
struct Acc<S: Lanes> {
    max_d2: V<S>,
    lo: V3<S>,
    hi: V3<S>,
    max_wall_d2: V<S>,
}

#[inline(always)]
fn vmin<S: Lanes>(a: V<S>, b: V<S>) -> V<S> {
    V::select(b.lt(a), b, a)
}

/// The drift for spheres `i..i + S::N` from their kicked velocities `v` and spins `w`:
/// stores them, moves the spheres by `v dt` and folds their displacements into `acc`.
#[inline(always)]
unsafe fn advance<S: Lanes>(
    c: &Cols,
    refs: &Refs,
    i: usize,
    v: V3<S>,
    w: V3<S>,
    dt: V<S>,
    acc: &mut Acc<S>,
) {
    store3(c.vel, i, v);
    store3(c.omega, i, w);
    let x = load3::<S>(ro(c.pos), i) + v.scale(dt);
    store3(c.pos, i, x);
    // Displacements are finite, so compare-select extremes are exact in any order.
    if let Some(Build(b)) = refs.pairs {
        let d = x - load3::<S>(b, i);
        acc.max_d2 = d.norm2().max(acc.max_d2);
        acc.lo = V3::new(
            vmin(d.x, acc.lo.x),
            vmin(d.y, acc.lo.y),
            vmin(d.z, acc.lo.z),
        );
        acc.hi = V3::new(d.x.max(acc.hi.x), d.y.max(acc.hi.y), d.z.max(acc.hi.z));
    }
    if let Some(Build(b)) = refs.walls {
        let d = x - load3::<S>(b, i);
        acc.max_wall_d2 = d.norm2().max(acc.max_wall_d2);
    }
}

/// A pass over spheres that ends in a drift, block by block (see [`fold_range`]). Copied
/// into the pass, so that the stores through its column pointers are seen not to change them
/// (else every block would load them again).
trait Drifting: Copy {
    /// Spheres `i..i + S::N`, folding their displacements into `acc`.
    ///
    /// # Safety
    /// As [`drift`].
    unsafe fn block<S: Lanes>(&self, i: usize, acc: &mut Acc<S>);
}

/// The first half kick and the drift.
#[derive(Clone, Copy)]
struct Drift {
    c: Cols,
    refs: Refs,
    dt: f64,
}

impl Drifting for Drift {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, i: usize, acc: &mut Acc<S>) {
        let c = &self.c;
        let half = V::<S>::splat(0.5 * self.dt);
        let m = V::<S>(S::load(c.mass.add(i)));
        let inertia = V::<S>(S::load(c.inertia.add(i)));
        let v = load3::<S>(ro(c.vel), i) + load3::<S>(ro(c.force), i).scale(half / m);
        let w = load3::<S>(ro(c.omega), i) + load3::<S>(ro(c.torque), i).scale(half / inertia);
        advance(c, &self.refs, i, v, w, V::splat(self.dt), acc);
    }
}

/// Damping and the second half kick of one step, then the first half kick and the drift of
/// the next (with the same dt): the values of [`damp_and_kick`] followed by [`drift`], bit
/// for bit, with one pass over the spheres and one division by the mass and the inertia
/// fewer.
#[derive(Clone, Copy)]
struct KickDrift<const LOCAL: bool> {
    c: Cols,
    k: KickCtx,
    refs: Refs,
    dt: f64,
}

impl<const LOCAL: bool> Drifting for KickDrift<LOCAL> {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, i: usize, acc: &mut Acc<S>) {
        let k = kick_core::<S, LOCAL>(&self.c, &self.k, i);
        if let Some(e) = self.k.end {
            store3(c3(e, 0), i, k.v);
            store3(c3(e, 3), i, k.w);
        }
        // `half / m` of the drift is the kick's: the same dt.
        let v = k.v + k.f.scale(k.half_over_m);
        let w = k.w + k.t.scale(k.half_over_i);
        advance(&self.c, &self.refs, i, v, w, V::splat(self.dt), acc);
    }
}

#[inline(always)]
unsafe fn fold_range<S: Lanes, D: Drifting>(d: &D, lo: usize, hi: usize) -> DriftStats {
    let d = *d;
    let z = V::<S>::splat(0.0);
    let (inf, ninf) = (
        V::<S>::splat(f64::INFINITY),
        V::<S>::splat(f64::NEG_INFINITY),
    );
    let mut acc = Acc {
        max_d2: z,
        lo: V3::new(inf, inf, inf),
        hi: V3::new(ninf, ninf, ninf),
        max_wall_d2: z,
    };
    let (inf1, ninf1) = (V::<Scalar>(f64::INFINITY), V::<Scalar>(f64::NEG_INFINITY));
    let mut one = Acc::<Scalar> {
        max_d2: V(0.0),
        lo: V3::new(inf1, inf1, inf1),
        hi: V3::new(ninf1, ninf1, ninf1),
        max_wall_d2: V(0.0),
    };
    let mut i = lo;
    while i + S::N <= hi {
        d.block::<S>(i, &mut acc);
        i += S::N;
    }
    while i < hi {
        d.block::<Scalar>(i, &mut one);
        i += 1;
    }
    let lanes = |v: V<S>| {
        let mut a = [0.0f64; 8];
        S::store(a.as_mut_ptr(), v.0);
        a
    };
    let mut s = DriftStats {
        max_d2: one.max_d2.0,
        lo: [one.lo.x.0, one.lo.y.0, one.lo.z.0],
        hi: [one.hi.x.0, one.hi.y.0, one.hi.z.0],
        max_wall_d2: one.max_wall_d2.0,
    };
    let (m, w) = (lanes(acc.max_d2), lanes(acc.max_wall_d2));
    let (l, h) = (
        [lanes(acc.lo.x), lanes(acc.lo.y), lanes(acc.lo.z)],
        [lanes(acc.hi.x), lanes(acc.hi.y), lanes(acc.hi.z)],
    );
    for k in 0..S::N {
        s = s.merge(DriftStats {
            max_d2: m[k],
            lo: [l[0][k], l[1][k], l[2][k]],
            hi: [h[0][k], h[1][k], h[2][k]],
            max_wall_d2: w[k],
        });
    }
    s
}

/// Reference positions the drift measures displacements from.
#[derive(Clone, Copy)]
pub(super) struct Refs {
    /// At the last full neighbour build.
    pub pairs: Option<Build>,
    /// At the last build of the sphere–wall list.
    pub walls: Option<Build>,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fold_avx2<D: Drifting>(d: &D, lo: usize, hi: usize) -> DriftStats {
    fold_range::<super::simd::Avx2, D>(d, lo, hi)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn fold_avx512<D: Drifting>(d: &D, lo: usize, hi: usize) -> DriftStats {
    fold_range::<super::simd::Avx512, D>(d, lo, hi)
}

/// `d` over spheres `lo..hi` with the instruction set `path`.
unsafe fn fold_on<D: Drifting>(path: SimdPath, d: &D, lo: usize, hi: usize) -> DriftStats {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => fold_avx512(d, lo, hi),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => fold_avx2(d, lo, hi),
        _ => fold_range::<Scalar, D>(d, lo, hi),
    }
}

/// Drift of spheres `lo..hi`; returns what they moved since the reference positions.
///
/// # Safety
/// Every column of `c` (and of the references) has at least `hi` entries, no other thread
/// touches spheres `lo..hi`, and `path` runs on this CPU.
pub(super) unsafe fn drift(
    path: SimdPath,
    c: &Cols,
    refs: &Refs,
    lo: usize,
    hi: usize,
    dt: f64,
) -> DriftStats {
    fold_on(
        path,
        &Drift {
            c: *c,
            refs: *refs,
            dt,
        },
        lo,
        hi,
    )
}

/// [`damp_and_kick`] of spheres `lo..hi`, then the next step's [`drift`] with the same `dt`
/// (the kick's is `k.half`, half of it); returns what they moved since the reference
/// positions.
///
/// # Safety
/// As [`damp_and_kick`] and [`drift`].
pub(super) unsafe fn kick_and_drift(
    path: SimdPath,
    c: &Cols,
    k: &KickCtx,
    refs: &Refs,
    lo: usize,
    hi: usize,
    dt: f64,
) -> DriftStats {
    assert!(k.kick && 0.5 * dt == k.half);
    let (c, k, refs) = (*c, *k, *refs);
    if k.sums.is_some() {
        fold_on(path, &KickDrift::<true> { c, k, refs, dt }, lo, hi)
    } else {
        fold_on(path, &KickDrift::<false> { c, k, refs, dt }, lo, hi)
    }
}

/// What the second half of the step needs besides the columns.
#[derive(Clone, Copy)]
pub(super) struct KickCtx {
    /// Largest contact stiffness of each sphere, N/m, at `kmax.wrapping_add(i)` for sphere i
    /// (a chunk's own buffer may stand for the n spheres').
    pub kmax: *mut f64,
    /// Each sphere's damping power (F_d . v + M_d . omega after the kick), W: output; as
    /// `kmax`.
    pub power: *mut f64,
    /// Where the gather left the force (x, y, z) and torque (x, y, z) of each sphere, as
    /// `kmax`, when not in the columns: where nothing reads them after the step (the fused
    /// drift), the gather keeps them in its chunk's buffer and the kick does not store its
    /// damped values. None: in the columns, where the kick stores the damped values.
    pub sums: Option<[*const f64; 6]>,
    /// Where the fused drift also leaves each sphere's end-of-step velocity and spin (x, y, z
    /// columns of each, n long, at sphere i's index), for the dissipation taken with them
    /// after the gather (see `ContactModel::needs_end_velocities`); None where nothing needs
    /// them or the velocities stay in the columns.
    pub end: Option<[*mut f64; 6]>,
    /// The paper's damping, if on.
    pub damping: Option<MassProportional>,
    /// Cundall's local damping of a preparation, if on.
    pub local: Option<LocalDamping>,
    /// Whether to kick (false: forces only).
    pub kick: bool,
    /// Half the time step, s.
    pub half: f64,
}

unsafe impl Send for KickCtx {}
unsafe impl Sync for KickCtx {}

/// What [`kick_core`] leaves for the store or for the drift that follows.
struct Kicked<S: Lanes> {
    /// Force and torque with the damping, N and N m (stored).
    f: V3<S>,
    t: V3<S>,
    /// Velocity and spin after the second half kick (not stored), m/s and rad/s.
    v: V3<S>,
    w: V3<S>,
    /// `0.5 dt / m` and `0.5 dt / I` of the kick.
    half_over_m: V<S>,
    half_over_i: V<S>,
}

/// Damping and the second half kick for spheres `i..i + S::N`: exactly the per-sphere code
/// it replaces (F_d = -c v with c = 2 beta sqrt(m k) while the sphere touches something,
/// M_d = -c (I/m) omega; then v += F/m dt/2, omega += T/I dt/2). Stores the damped force and
/// torque and the damping power; the new velocities are left to the caller (with `k.kick`;
/// without it they are the old ones).
#[inline(always)]
unsafe fn kick_core<S: Lanes, const LOCAL: bool>(c: &Cols, k: &KickCtx, i: usize) -> Kicked<S> {
    debug_assert!(LOCAL == k.sums.is_some());
    let zero = V::<S>::splat(0.0);
    let m = V::<S>(S::load(c.mass.add(i)));
    let inertia = V::<S>(S::load(c.inertia.add(i)));
    let v = load3::<S>(ro(c.vel), i);
    let w = load3::<S>(ro(c.omega), i);
    let mut fd = V3::<S>::zero();
    let mut td = V3::<S>::zero();
    if let Some(d) = k.damping {
        let kmax = V::<S>(S::load(k.kmax.wrapping_add(i)));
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
    let (f0, t0) = match k.sums {
        Some(p) if LOCAL => {
            let mut v = [V::<S>::splat(0.0); 6];
            for (v, p) in v.iter_mut().zip(p) {
                *v = V(S::load(p.wrapping_add(i)));
            }
            (V3::new(v[0], v[1], v[2]), V3::new(v[3], v[4], v[5]))
        }
        _ => (load3::<S>(ro(c.force), i), load3::<S>(ro(c.torque), i)),
    };
    if let Some(l) = k.local {
        // `LocalDamping::component` on each component, on the resultant before the paper's
        // damping; added to it, so that the damping power counts it.
        let alpha = V::<S>::splat(l.alpha);
        // Functions, not closures: a closure does not inherit the caller's target features.
        #[inline(always)]
        fn comp<S: Lanes>(alpha: V<S>, f: V<S>, v: V<S>) -> V<S> {
            let zero = V::<S>::splat(0.0);
            let a = alpha * V::select(f.lt(zero), zero - f, f);
            V::select(v.gt(zero), zero - a, V::select(v.lt(zero), a, zero))
        }
        #[inline(always)]
        fn each<S: Lanes>(alpha: V<S>, f: V3<S>, v: V3<S>) -> V3<S> {
            V3::new(
                comp(alpha, f.x, v.x),
                comp(alpha, f.y, v.y),
                comp(alpha, f.z, v.z),
            )
        }
        fd = fd + each(alpha, f0, v);
        td = td + each(alpha, t0, w);
    }
    let f = f0 + fd;
    let t = t0 + td;
    if !LOCAL {
        store3(c.force, i, f);
        store3(c.torque, i, t);
    }
    if !k.kick {
        return Kicked {
            f,
            t,
            v,
            w,
            half_over_m: zero,
            half_over_i: zero,
        };
    }
    let half = V::<S>::splat(k.half);
    let (half_over_m, half_over_i) = (half / m, half / inertia);
    let v1 = v + f.scale(half_over_m);
    let w1 = w + t.scale(half_over_i);
    S::store(k.power.wrapping_add(i), (fd.dot(v1) + td.dot(w1)).0);
    Kicked {
        f,
        t,
        v: v1,
        w: w1,
        half_over_m,
        half_over_i,
    }
}

/// [`kick_core`] with the new velocities stored.
#[inline(always)]
unsafe fn kick_block<S: Lanes>(c: &Cols, k: &KickCtx, i: usize) {
    let r = kick_core::<S, false>(c, k, i);
    if k.kick {
        store3(c.vel, i, r.v);
        store3(c.omega, i, r.w);
    }
}

/// The damping and kick as a [`Blocks`] kernel over spheres.
struct Kick<'a>(&'a Cols, &'a KickCtx);

impl Blocks for Kick<'_> {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, i: usize) {
        kick_block::<S>(self.0, self.1, i)
    }
}

/// Damping and second half kick of spheres `lo..hi`.
///
/// # Safety
/// As for [`drift`]; `kmax` and `power` have at least `hi` entries.
pub(super) unsafe fn damp_and_kick(path: SimdPath, c: &Cols, k: &KickCtx, lo: usize, hi: usize) {
    run_blocks(path, &Kick(c, k), lo, hi)
}
