//! The per-contact passes: every listed pair's force, one entry per contact (half list), in
//! parallel chunks; no two threads write the same place.
//!
//! Sphere–sphere pairs go through one batched kernel, written once against [`Lanes`] and run
//! as AVX-512 (eight pairs at a time), AVX2 (four) or scalar code, all with the same bits (see
//! [`super::simd`]). It is the law of [`crate::contact::ContactModel::evaluate`] (Hertz or
//! Hooke, optional Tsuji dashpot, simplified Mindlin with Coulomb cap) with its branches made
//! selects: a pair that does not touch is evaluated at zero overlap, which gives exactly the
//! released history's stiffening source, and its outputs are set to zero. Sphere–wall pairs
//! run through the same law with their own geometry (the wall as a body of infinite radius
//! and mass), eight or four at a time too.

use super::simd::{all_bits_equal, run_blocks, Blocks, Lanes, Pipelining, Scalar, SimdPath, V, V3};
use super::{ContactForce, ForceColumns, PropTables, CONTACT_CHUNK};
use crate::contact::history::HistoryColumns;
use crate::contact::{
    ContactInput, ContactModel, DashpotMass, History, MindlinHistory, NormalModel, RollingModel,
    TangentialDamping,
};
use crate::material::PairProps;

#[cfg(test)]
use crate::math::Vec3;
use crate::particles::ParticleSet;
#[cfg(test)]
use crate::team::Crew;
use crate::team::Parts;
use crate::walls::WallSet;
use std::sync::atomic::{AtomicU8, Ordering};

/// What the contact law of the batched kernels writes, and its settings: the per-contact
/// history and outputs as columns in list order, and the chunk's energy sums. Each chunk of
/// [`CONTACT_CHUNK`] contacts is touched by one thread only, which is what makes sharing the
/// pointers sound.
#[derive(Clone, Copy)]
struct LawCtx {
    hist: [*mut f64; 4],
    /// The results' records (see `ForceColumns`), as f64s: the first body's at `8 k`, the
    /// second's at `8 (n + k)`.
    rec: *mut f64,
    /// Number of contacts of the list, n.
    n: usize,
    /// Where each list position's records go (see `ForceColumns`): record slot `slot[k]`;
    /// null where it is k.
    slot: *const u32,
    /// The gather's working copy of the records, as f64s (see `RecordRing`): list position
    /// k's first record at `8 ring_slot[k]`, its second at `8 (ring_len + ring_slot[k])`; null
    /// where the gather reads the records themselves. Where it is set, the records themselves
    /// are stored past the caches.
    ring: *mut f64,
    ring_slot: *const u32,
    ring_len: usize,
    /// Whether the touching pairs' records themselves are stored: false only with a ring (see
    /// [`ContactJob::leave_records`]).
    keep: bool,
    /// The dashpot forces, n; null without a dashpot (they are then zero, and left so).
    damping: *mut f64,
    /// The chunk's running (slip, stiffening) sums, J, by list position mod 8 (see
    /// [`EnergySums`]); set per chunk by [`ContactJob::run`].
    sums: *mut EnergySums,
    /// The outputs' known-zero flags, one per contact (see `ForceColumns`).
    zero: *mut u8,
    dt: f64,
    hooke: Option<f64>,
    /// 2 beta of a contact dashpot, and whether it uses the particle mass.
    dashpot: Option<(f64, bool)>,
    /// The mass the dashpots use, where there is one (normal or Tsuji tangential): whether it
    /// is the particle mass (else m*).
    dash_mass: Option<bool>,
    /// Whether there is a Mindlin spring at all.
    mindlin: bool,
    /// Whether it is the paper's (displacement history, no rescaling, no dashpot): the law of
    /// the paper's bits; else `law_general` with `flavour` and `tdamp`.
    plain: bool,
    flavour: MindlinHistory,
    tdamp: TDamp,
    /// The tangential dashpot forces and their torques on both bodies (see `ForceColumns`: nine
    /// columns, n each); null without one.
    tdamp_out: [*mut f64; 9],
    /// The unit normals of the pairs with a contact dashpot (x, y, z columns, n each), whose
    /// power is taken with them; null without a dashpot and for the walls.
    dnorm_out: [*mut f64; 3],
    /// Rolling resistance of either kind (the spins, inertia and rolling friction are read).
    rolling: bool,
    /// The SDS rolling spring's (k_roll, gamma_roll), where it is the model (else the
    /// constant torque, where `rolling`).
    sds: Option<(f64, f64)>,
    /// The rolling displacements (x, y, z columns, n each); null without SDS.
    roll_hist: [*mut f64; 3],
    /// The rolling torques on the first body (x, y, z columns); null without rolling.
    roll_out: [*mut f64; 3],
    /// Whether the second body's records are written: not for a wall, which has none, nor
    /// where the results are folded (see `ForceColumns`).
    second: bool,
}

impl LawCtx {
    fn of(model: &ContactModel, dt: f64) -> LawCtx {
        LawCtx {
            hist: [std::ptr::null_mut(); 4],
            rec: std::ptr::null_mut(),
            n: 0,
            slot: std::ptr::null(),
            ring: std::ptr::null_mut(),
            ring_slot: std::ptr::null(),
            ring_len: 0,
            keep: true,
            damping: std::ptr::null_mut(),
            sums: std::ptr::null_mut(),
            zero: std::ptr::null_mut(),
            dt,
            hooke: match model.normal {
                NormalModel::Hertz(_) => None,
                NormalModel::Hooke(h) => Some(h.stiffness),
            },
            dashpot: model
                .damping
                .contact_dashpot()
                .map(|d| (2.0 * d.beta, d.mass == DashpotMass::Particle)),
            dash_mass: match (model.damping.contact_dashpot(), model.tangential_damping) {
                (Some(d), _) => Some(d.mass == DashpotMass::Particle),
                (None, TangentialDamping::Tsuji(_)) => Some(false),
                (None, _) => None,
            },
            mindlin: model.tangential.history().is_some(),
            plain: model.plain_mindlin(),
            flavour: model.tangential.history().unwrap_or_default(),
            tdamp: match model.tangential_damping {
                TangentialDamping::None => TDamp::None,
                TangentialDamping::XGammat(x) => TDamp::XGammat(x),
                TangentialDamping::Tsuji(_) => TDamp::Tsuji(model.tangential_two_beta()),
            },
            tdamp_out: [std::ptr::null_mut(); 9],
            dnorm_out: [std::ptr::null_mut(); 3],
            rolling: model.rolling != RollingModel::None,
            sds: match model.rolling {
                RollingModel::Sds { k_roll, gamma_roll } => Some((k_roll, gamma_roll)),
                _ => None,
            },
            roll_hist: [std::ptr::null_mut(); 3],
            roll_out: [std::ptr::null_mut(); 3],
            second: true,
        }
    }

    /// Where the kernel writes, from `out`'s columns sized for this law.
    fn with_outputs(self, o: super::Outputs) -> LawCtx {
        LawCtx {
            rec: o.rec,
            slot: o.slot,
            ring: o.ring,
            ring_slot: o.ring_slot,
            ring_len: o.ring_len,
            damping: o.damping,
            tdamp_out: o.tdamp,
            dnorm_out: o.dnorm,
            roll_out: o.roll,
            ..self
        }
    }

    /// This law of `model` bound to the histories `hist` it advances and the results `out`
    /// it writes (sized for the list), the second records too where `second`, the dashpots'
    /// normals where `pairs` (a list of sphere pairs, not of walls).
    fn bound_to(
        self,
        model: &ContactModel,
        hist: &mut HistoryColumns,
        out: &mut ForceColumns,
        second: bool,
        pairs: bool,
    ) -> LawCtx {
        let outputs = out.outputs_mut(model, pairs);
        LawCtx {
            hist: [
                hist.x.as_mut_ptr(),
                hist.y.as_mut_ptr(),
                hist.z.as_mut_ptr(),
                hist.k.as_mut_ptr(),
            ],
            roll_hist: roll_ptrs(hist),
            n: out.len(),
            zero: out.zero.as_mut_ptr(),
            second,
            ..self
        }
        .with_outputs(outputs)
    }
}

impl LawCtx {
    /// Stores the records of the `S::N` contacts from list position `k`: the first body's,
    /// or with `second` the second body's (and their copies in the ring, where there is one:
    /// the records themselves then go past the caches).
    #[inline(always)]
    unsafe fn put_records<S: Lanes>(&self, second: bool, k: usize, rows: [S::F; 8]) {
        match (self.slot.is_null(), self.ring.is_null()) {
            (true, true) => {
                let at = self.full_at(second, k, false);
                S::store_records::<false, false>(rows, at, at)
            }
            (false, true) => {
                let at = self.full_at(second, k, true);
                S::store_records::<false, false>(rows, at, at)
            }
            (_, false) if !self.keep => {
                let ring = self.ring_at(second, k);
                S::store_records::<false, false>(rows, ring, ring)
            }
            (true, false) => S::store_records::<true, true>(
                rows,
                self.full_at(second, k, false),
                self.ring_at(second, k),
            ),
            (false, false) => S::store_records::<true, true>(
                rows,
                self.full_at(second, k, true),
                self.ring_at(second, k),
            ),
        }
    }

    /// Where the record of the contact at list position `k + l` goes (the first body's, or
    /// with `second` the second body's), through the slots or not.
    #[inline(always)]
    unsafe fn full_at(
        &self,
        second: bool,
        k: usize,
        slotted: bool,
    ) -> impl Fn(usize) -> *mut f64 + Copy {
        let base = self.rec.add(if second { 8 * self.n } else { 0 });
        let slot = self.slot;
        move |l| {
            if slotted {
                base.add(8 * *slot.add(k + l) as usize)
            } else {
                base.add(8 * (k + l))
            }
        }
    }

    /// Where the ring's copy of that record goes (there is a ring).
    #[inline(always)]
    unsafe fn ring_at(&self, second: bool, k: usize) -> impl Fn(usize) -> *mut f64 + Copy {
        let base = self.ring.add(if second { 8 * self.ring_len } else { 0 });
        let slot = self.ring_slot;
        move |l| base.add(8 * *slot.add(k + l) as usize)
    }
}

/// The tangential dashpot's form, as the kernel takes it.
#[derive(Clone, Copy, Debug)]
enum TDamp {
    None,
    /// eta_t = x eta_n.
    XGammat(f64),
    /// eta_t = (2 beta_t) sqrt(m k_t), with 2 beta_t.
    Tsuji(f64),
}

/// Raw views of the sphere columns the kernels read (every column has `n` entries).
#[derive(Clone, Copy)]
pub(super) struct SphereCols {
    pos: [*const f64; 3],
    vel: [*const f64; 3],
    omega: [*const f64; 3],
    radius: *const f64,
    mass: *const f64,
    inertia: *const f64,
    material: *const u16,
    /// Number of spheres.
    n: usize,
}

impl SphereCols {
    /// The columns of `n` spheres that `c` points to (`Cols::of` of a consistent set).
    pub(super) fn of_cols(c: &super::integrate::Cols, n: usize) -> SphereCols {
        let ro = |p: [*mut f64; 3]| p.map(|q| q as *const f64);
        SphereCols {
            pos: ro(c.pos),
            vel: ro(c.vel),
            omega: ro(c.omega),
            radius: c.radius,
            mass: c.mass,
            inertia: c.inertia,
            material: c.material,
            n,
        }
    }

    /// The columns of `ps` (valid while `ps` is neither moved nor changed in length).
    pub(super) fn of(ps: &ParticleSet) -> SphereCols {
        let c3 = |c: &crate::columns::Vec3Column| [c.x.as_ptr(), c.y.as_ptr(), c.z.as_ptr()];
        SphereCols {
            pos: c3(&ps.pos),
            vel: c3(&ps.vel),
            omega: c3(&ps.omega),
            radius: ps.radius.as_ptr(),
            mass: ps.mass.as_ptr(),
            inertia: ps.inertia.as_ptr(),
            material: ps.material.as_ptr(),
            n: ps.len(),
        }
    }
}

/// Raw views of everything the batched pair kernel reads (see [`LawCtx`] for what it
/// writes).
#[derive(Clone, Copy)]
pub(super) struct PairCtx {
    pi: *const u32,
    pj: *const u32,
    s: SphereCols,
    nmat: usize,
    e_star: *const f64,
    friction: *const f64,
    kt_over_kn: *const f64,
    rolling_friction: *const f64,
    /// 2 beta of each pair's contact dashpot (0 without one).
    two_beta: *const f64,
    /// With several materials, each pair's row of the tables above, in list order (see
    /// `Pipeline::pair_rows`); else unused.
    rows: *const u32,
    /// With one material, its row of the tables above (e_star, friction, kt_over_kn,
    /// rolling friction, 2 beta) as values: the kernel's loop then keeps them rather than
    /// loading them through the pointers every block (which its stores might alias).
    one: [f64; 5],
    law: LawCtx,
    /// Where to mark the spheres of touching pairs (when the gather uses the marks).
    touched: Option<*const AtomicU8>,
    /// The radius and mass every sphere has, where all have the same (see [`Alike`]) and
    /// there is one material (whose properties the kernel then takes from `one` unasked).
    alike: Option<Alike>,
    /// Whether [`pair_range`] overlaps the next block's geometry with this block's law (see
    /// [`Pipelining`]).
    pipelined: bool,
    /// Whether the kernel asks for the list's lines ahead ([`prefetch_list`]).
    prefetch: bool,
    /// How far ahead, in list positions (read by the x86 hints alone).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    ahead: usize,
}

/// One radius and one mass shared by every sphere (the paper's spheres: one size, one
/// material), and what the law derives from them, computed once with the operations the
/// kernel would apply lane by lane (so the same bits): the kernel takes them as constants
/// instead of loading the radii and masses of both spheres of every pair and dividing.
#[derive(Clone, Copy, Debug)]
pub(super) struct Alike {
    /// Radius, m.
    r: f64,
    /// r + r, m.
    sum: f64,
    /// (r + r)^2, m^2.
    sum2: f64,
    /// Effective radius r r / (r + r), m.
    r_eff: f64,
    /// Mass of a contact dashpot (see `pair_geometry`), kg.
    m_dash: f64,
    /// Reduced inertia I I / (I + I), kg m^2 (with rolling resistance; else 0).
    i_red: f64,
}

impl Alike {
    /// The shared radius and mass of `s`'s spheres, if there are any and all are alike
    /// (bit for bit).
    ///
    /// # Safety
    /// `s`'s radius and mass columns have `s.n` entries.
    unsafe fn of(s: &SphereCols, path: SimdPath, law: &LawCtx) -> Option<Alike> {
        let radius = std::slice::from_raw_parts(s.radius, s.n);
        let mass = std::slice::from_raw_parts(s.mass, s.n);
        let (&r, &m) = (radius.first()?, mass.first()?);
        if !(all_bits_equal(path, (radius, r)) && all_bits_equal(path, (mass, m))) {
            return None;
        }
        let mut i_red = 0.0;
        if law.rolling {
            let inertia = std::slice::from_raw_parts(s.inertia, s.n);
            let i = inertia[0];
            if !all_bits_equal(path, (inertia, i)) {
                return None;
            }
            i_red = i * i / (i + i);
        }
        let sum = r + r;
        Some(Alike {
            r,
            sum,
            sum2: sum * sum,
            r_eff: r * r / (r + r),
            m_dash: match law.dash_mass {
                Some(true) => 0.5 * (m + m),
                Some(false) => m * m / (m + m),
                None => 0.0,
            },
            i_red,
        })
    }
}

/// [`Alike::of`] as last found, for the settings it depends on: a scan of the radius and
/// mass columns (n-long, on the calling thread) that a step whose spheres nothing outside the
/// engine can have changed since need not repeat (see `Pipeline::spheres_unchanged`).
#[derive(Clone, Copy, Debug)]
pub(super) struct AlikeMemo {
    n: usize,
    rolling: bool,
    dash_mass: Option<bool>,
    alike: Option<Alike>,
}

// SAFETY: see the type's comment; the pointed-to buffers outlive the pass.
unsafe impl Sync for PairCtx {}
unsafe impl Send for PairCtx {}

/// Raw views of everything the batched sphere–wall kernel reads: the spheres, and the walls
/// as columns (a wall's index is its row).
#[derive(Clone, Copy)]
pub(super) struct WallCtx {
    wp: *const u32,
    ww: *const u32,
    s: SphereCols,
    normal: [*const f64; 3],
    point: [*const f64; 3],
    wall_vel: [*const f64; 3],
    /// 1 for an active wall, 0 for one switched off.
    active: *const f64,
    /// Row of the wall's material in the wall property columns (0: the sphere's own, 1: rigid,
    /// 2 + k: material k).
    wall_mat: *const u32,
    /// Wall rows per sphere material.
    wall_stride: u32,
    /// Whether every sphere–wall pair has the properties of row 0 (one material, walls alike).
    uniform: bool,
    /// Where `uniform`, that row (e_star, friction, kt_over_kn, rolling friction, 2 beta) as
    /// values, which the loop keeps (see `PairCtx::one`).
    one: [f64; 5],
    e_star: *const f64,
    friction: *const f64,
    kt_over_kn: *const f64,
    rolling_friction: *const f64,
    two_beta: *const f64,
    law: LawCtx,
    /// How many list positions ahead the kernel asks for the spheres' lines (0: none).
    ahead: usize,
}

// SAFETY: as for `PairCtx`.
unsafe impl Sync for WallCtx {}
unsafe impl Send for WallCtx {}

/// What rolling resistance reads of `S::N` contacts: nothing without it ([`NoRoll`], so the
/// paper's law carries nothing more through the kernel's pipeline), else [`Roll`].
trait RollIn<S: Lanes>: Copy {
    /// Whether there is rolling resistance.
    const ON: bool;
    /// The same for one lane (the scalar tail of a range).
    type Tail: RollIn<Scalar>;
    /// From the relative spin (first body's less the second's, rad/s), the reduced inertia
    /// (kg m^2) and the rolling friction.
    fn make(w_rel: V3<S>, i_red: V<S>, mu_r: V<S>) -> Self;
    /// (relative spin, reduced inertia, rolling friction).
    fn get(&self) -> (V3<S>, V<S>, V<S>);
}

/// No rolling resistance: nothing read.
#[derive(Clone, Copy)]
struct NoRoll;

impl<S: Lanes> RollIn<S> for NoRoll {
    const ON: bool = false;
    type Tail = NoRoll;
    #[inline(always)]
    fn make(_: V3<S>, _: V<S>, _: V<S>) -> Self {
        NoRoll
    }
    #[inline(always)]
    fn get(&self) -> (V3<S>, V<S>, V<S>) {
        let z = V::splat(0.0);
        (V3::zero(), z, z)
    }
}

/// Rolling resistance's inputs.
#[derive(Clone, Copy)]
struct Roll<S: Lanes> {
    w_rel: V3<S>,
    i_red: V<S>,
    mu_r: V<S>,
}

impl<S: Lanes> RollIn<S> for Roll<S> {
    const ON: bool = true;
    type Tail = Roll<Scalar>;
    #[inline(always)]
    fn make(w_rel: V3<S>, i_red: V<S>, mu_r: V<S>) -> Self {
        Roll { w_rel, i_red, mu_r }
    }
    #[inline(always)]
    fn get(&self) -> (V3<S>, V<S>, V<S>) {
        (self.w_rel, self.i_red, self.mu_r)
    }
}

/// The geometry and properties of `S::N` contacts, whatever the bodies: what the law needs.
#[derive(Clone, Copy)]
struct Geometry<S: Lanes, R: RollIn<S>> {
    touch: S::M,
    /// Unit normal from the first body towards the second.
    n: V3<S>,
    /// Overlap, m (0 where apart).
    overlap: V<S>,
    /// Lever arms of the two bodies, m (0 for a wall).
    li: V<S>,
    lj: V<S>,
    /// Relative velocity of the contact points, first minus second, m/s.
    rel: V3<S>,
    r_eff: V<S>,
    /// Mass of the contact dashpot, kg (unused without one).
    m_dash: V<S>,
    e_star: V<S>,
    friction: V<S>,
    kt_over_kn: V<S>,
    /// 2 beta of the contact dashpot (unused without one).
    two_beta: V<S>,
    /// What rolling resistance reads.
    roll: R,
}

/// Gathers the vectors at `idx` from x, y and z columns.
#[inline(always)]
unsafe fn gather3<S: Lanes>(col: [*const f64; 3], idx: S::I) -> V3<S> {
    V3::new(
        V(S::gather(col[0], idx)),
        V(S::gather(col[1], idx)),
        V(S::gather(col[2], idx)),
    )
}

/// A material's row of the property tables, each in lanes: e_star, Pa; friction; kt/kn; rolling
/// friction; 2 beta.
type PropLanes<S> = (V<S>, V<S>, V<S>, V<S>, V<S>);

/// One material's row (e_star, friction, kt_over_kn, rolling friction, 2 beta) in every lane.
#[inline(always)]
fn splat_props<S: Lanes>(one: [f64; 5]) -> PropLanes<S> {
    let [e, f, kt, mr, tb] = one;
    (
        V::splat(e),
        V::splat(f),
        V::splat(kt),
        V::splat(mr),
        V::splat(tb),
    )
}

/// `col` at `idx`, from one load where [`Lanes::near`] found the indices consecutive.
#[inline(always)]
unsafe fn gi<S: Lanes>(idx: S::I, near: Option<(usize, S::P)>, col: *const f64) -> V<S> {
    match near {
        Some((lo, p)) => V(S::load_near(col, lo, p)),
        None => V(S::gather(col, idx)),
    }
}

/// [`gi`] for x, y and z columns.
#[inline(always)]
unsafe fn gi3<S: Lanes>(idx: S::I, near: Option<(usize, S::P)>, col: [*const f64; 3]) -> V3<S> {
    V3::new(
        gi::<S>(idx, near, col[0]),
        gi::<S>(idx, near, col[1]),
        gi::<S>(idx, near, col[2]),
    )
}

/// The law for the `S::N` pairs starting at list position `k`.
#[inline(always)]
unsafe fn pair_block<S: Lanes, const ALIKE: bool, R: RollIn<S>, const PLAIN: bool>(
    c: &PairCtx,
    k: usize,
) {
    if let Some(g) = pair_geometry::<S, ALIKE, R>(c, k) {
        law::<S, R, PLAIN>(&c.law, k, g);
    }
}

/// The geometry of the `S::N` pairs at list position `k` (the first stage of
/// [`pair_block`]); None where the block is done (none touches, none has a history to
/// release: see [`untouched`]). With `ALIKE`, every sphere has the radius and mass of
/// `c.alike`, which must be set, and there is one material.
#[inline(always)]
unsafe fn pair_geometry<S: Lanes, const ALIKE: bool, R: RollIn<S>>(
    c: &PairCtx,
    k: usize,
) -> Option<Geometry<S, R>> {
    let zero = V::<S>::splat(0.0);
    let half = V::<S>::splat(0.5);
    let ii = S::load_idx(c.pi.add(k));
    let jj = S::load_idx(c.pj.add(k));
    let alike = if ALIKE {
        c.alike.unwrap_unchecked()
    } else {
        Alike {
            r: 0.0,
            sum: 0.0,
            sum2: 0.0,
            r_eff: 0.0,
            m_dash: 0.0,
            i_red: 0.0,
        }
    };
    // 1. geometry.
    // The first spheres of a block are few and consecutive (the list is sorted by i): one
    // load and a permute each where they fit in one vector.
    let near = S::near(ii, c.s.n);
    let pa = gi3::<S>(ii, near, c.s.pos);
    let pb = gather3::<S>(c.s.pos, jj);
    let (ri, rj) = if ALIKE {
        (V::splat(alike.r), V::splat(alike.r))
    } else {
        (
            gi::<S>(ii, near, c.s.radius),
            V::<S>(S::gather(c.s.radius, jj)),
        )
    };
    let d = pb - pa;
    let sum = if ALIKE { V::splat(alike.sum) } else { ri + rj };
    let sum2 = if ALIKE {
        V::splat(alike.sum2)
    } else {
        sum * sum
    };
    let dist2 = d.norm2();
    let touch = dist2.lt(sum2);
    // Pairs listed but apart, none with a history to release (most of a dilute fall): their
    // outputs are zero and their history stays as it is, as the full law below would leave
    // them, so a block of them is done here.
    if untouched::<S>(&c.law, k, touch) {
        return None;
    }
    let dist = dist2.sqrt();
    let n = d.scale(V::splat(1.0) / dist);
    let overlap = V::select(touch, sum - dist, zero);
    let li = ri - half * overlap;
    let lj = rj - half * overlap;
    let va = gi3::<S>(ii, near, c.s.vel);
    let vb = gather3::<S>(c.s.vel, jj);
    let wa = gi3::<S>(ii, near, c.s.omega);
    let wb = gather3::<S>(c.s.omega, jj);
    let rel = (va - vb) + (wa.scale(li) + wb.scale(lj)).cross(n);
    let (r_eff, m_dash) = if ALIKE {
        (V::splat(alike.r_eff), V::splat(alike.m_dash))
    } else {
        let mi = gi::<S>(ii, near, c.s.mass);
        let mj = V::<S>(S::gather(c.s.mass, jj));
        let m_dash = match c.law.dash_mass {
            Some(true) => half * (mi + mj),
            Some(false) => mi * mj / (mi + mj),
            None => zero,
        };
        (ri * rj / (ri + rj), m_dash)
    };
    let (w_rel, i_red) = if !R::ON {
        (V3::zero(), zero)
    } else if ALIKE {
        (wa - wb, V::splat(alike.i_red))
    } else {
        let ia = gi::<S>(ii, near, c.s.inertia);
        let ib = V::<S>(S::gather(c.s.inertia, jj));
        (wa - wb, ia * ib / (ia + ib))
    };
    // Alike spheres are of one material (see `PairCtx::alike`).
    let (e_star, friction, kt_over_kn, mu_r, two_beta) = if ALIKE || c.nmat == 1 {
        splat_props::<S>(c.one)
    } else {
        // Several materials: the pairs' rows of the property table, kept from the list's
        // last change.
        let row = S::load_idx(c.rows.add(k));
        (
            V(S::gather(c.e_star, row)),
            V(S::gather(c.friction, row)),
            V(S::gather(c.kt_over_kn, row)),
            if R::ON {
                V(S::gather(c.rolling_friction, row))
            } else {
                zero
            },
            if c.law.dashpot.is_some() {
                V(S::gather(c.two_beta, row))
            } else {
                zero
            },
        )
    };
    let roll = R::make(w_rel, i_red, mu_r);
    if let Some(t) = c.touched {
        // Both spheres of a touching pair touch something. Several threads may mark the same
        // sphere; they all write 1, so the marks do not depend on the order.
        let mut b = S::bits(touch);
        while b != 0 {
            let l = b.trailing_zeros() as usize;
            b &= b - 1;
            (*t.add(*c.pi.add(k + l) as usize)).store(1, Ordering::Relaxed);
            (*t.add(*c.pj.add(k + l) as usize)).store(1, Ordering::Relaxed);
        }
    }
    Some(Geometry {
        touch,
        n,
        overlap,
        li,
        lj,
        rel,
        r_eff,
        m_dash,
        e_star,
        friction,
        kt_over_kn,
        two_beta,
        roll,
    })
}

/// A block of contacts none of which touches, none with a history to release (most listed
/// pairs of a dilute fall): their outputs are zero and their history stays as it is, as the
/// full law would leave them. Returns whether the block was done here.
#[inline(always)]
unsafe fn untouched<S: Lanes>(c: &LawCtx, k: usize, touch: S::M) -> bool {
    let zero = V::<S>::splat(0.0);
    // An SDS rolling displacement left by a contact that has just opened must be forgotten by
    // the full law (only a frictionless law leaves k_t at 0 while it is there).
    let no_roll = || {
        c.roll_hist[0].is_null()
            || c.roll_hist
                .iter()
                .all(|p| S::all(V::<S>(S::load(p.add(k))).eq(zero)))
    };
    if !S::any(touch)
        && (!c.mindlin || S::all(V::<S>(S::load(c.hist[3].add(k))).eq(zero)))
        && no_roll()
    {
        let z = [zero.0; 8];
        let ring = !c.ring.is_null();
        let bodies = [false, true].into_iter().take(1 + c.second as usize);
        // The ring's slots hold other pairs' records between steps: its zeros are written
        // every step.
        if ring {
            for second in bodies.clone() {
                let at = c.ring_at(second, k);
                S::store_records::<false, false>(z, at, at);
            }
        }
        // A block that stayed apart since it last wrote its zeros has nothing more to write.
        if !zero_flags::<S>(c.zero, k) {
            for second in bodies {
                let at = c.full_at(second, k, !c.slot.is_null());
                if ring {
                    S::store_records::<true, false>(z, at, at);
                } else {
                    S::store_records::<false, false>(z, at, at);
                }
            }
            if !c.damping.is_null() {
                S::store(c.damping.add(k), zero.0);
            }
            for p in c.tdamp_out.iter().chain(&c.roll_out).chain(&c.dnorm_out) {
                if !p.is_null() {
                    S::store(p.add(k), zero.0);
                }
            }
            set_zero_flags::<S>(c.zero, k, true);
        }
        return true;
    }
    false
}

/// Whether the outputs of the `S::N` contacts from `k` are all known to be zero.
#[inline(always)]
unsafe fn zero_flags<S: Lanes>(p: *const u8, k: usize) -> bool {
    match S::N {
        8 => std::ptr::read_unaligned(p.add(k) as *const u64) == 0x0101_0101_0101_0101,
        4 => std::ptr::read_unaligned(p.add(k) as *const u32) == 0x0101_0101,
        _ => (0..S::N).all(|l| *p.add(k + l) == 1),
    }
}

/// Marks the outputs of the `S::N` contacts from `k` as known zero, or not.
#[inline(always)]
unsafe fn set_zero_flags<S: Lanes>(p: *mut u8, k: usize, zero: bool) {
    let b = zero as u8;
    match S::N {
        8 => std::ptr::write_unaligned(p.add(k) as *mut u64, 0x0101_0101_0101_0101 * b as u64),
        4 => std::ptr::write_unaligned(p.add(k) as *mut u32, 0x0101_0101 * b as u32),
        _ => (0..S::N).for_each(|l| *p.add(k + l) = b),
    }
}

/// The contact law for the `S::N` contacts at list position `k` of `c`'s columns: Hertz or
/// Hooke, the optional contact dashpot, simplified Mindlin with its Coulomb cap (or a variant
/// with a tangential dashpot, [`law_general`]), the optional rolling torque, with branches as
/// selects (a contact that does not touch is evaluated at zero overlap, which gives exactly the
/// released history's stiffening source, and its outputs are set to zero).
#[inline(always)]
/// With `R` = [`Roll`] (which must be where `c.rolling`), the rolling resistance; `PLAIN`
/// must be `c.plain` (the paper's tangential law is then compiled alone, as it was before the
/// options came).
unsafe fn law<S: Lanes, R: RollIn<S>, const PLAIN: bool>(c: &LawCtx, k: usize, g: Geometry<S, R>) {
    debug_assert!(PLAIN == c.plain && R::ON == c.rolling);
    // The paper's law has a Mindlin spring and no tangential dashpot; without rolling there
    // are no rolling outputs: tests the compiler can drop from the block.
    debug_assert!(!PLAIN || (c.mindlin && c.tdamp_out[0].is_null()));
    debug_assert!(R::ON || c.roll_out[0].is_null());
    let zero = V::<S>::splat(0.0);
    let half = V::<S>::splat(0.5);
    let Geometry {
        touch,
        n,
        overlap,
        li,
        lj,
        rel,
        r_eff,
        m_dash,
        e_star,
        friction,
        kt_over_kn,
        two_beta,
        roll: roll_in,
    } = g;
    // 2. normal elastic force and stiffness.
    let (f_el, k_n) = match c.hooke {
        None => {
            let a = (r_eff * overlap).sqrt();
            (
                V::splat(4.0 / 3.0) * e_star * a * overlap,
                V::splat(2.0) * e_star * a,
            )
        }
        Some(k) => (V::splat(k) * overlap, V::select(touch, V::splat(k), zero)),
    };
    // 3. contact dashpot, total normal force clamped at zero.
    let v_n = rel.dot(n);
    let mut f_n = f_el;
    let mut cn = zero;
    if c.dashpot.is_some() {
        cn = two_beta * (m_dash * k_n).sqrt();
        f_n = (f_el + cn * v_n).max(zero);
    }
    let mut force = n.scale(-f_n);
    let damping = f_n - f_el;
    // 4. simplified Mindlin with Coulomb cap (see `Mindlin::update`).
    let mut tangential = V3::<S>::zero();
    let mut f_d = V3::<S>::zero();
    let (mut slip, mut stiff) = (zero, zero);
    if PLAIN || c.mindlin {
        let v_t = rel - n.scale(v_n);
        let k_t = k_n * kt_over_kn;
        let f_max = friction * f_n;
        // 4a. the history rotated onto the contact plane, its length kept.
        let xi = V3::new(
            V::<S>(S::load(c.hist[0].add(k))),
            V(S::load(c.hist[1].add(k))),
            V(S::load(c.hist[2].add(k))),
        );
        let k_old = V::<S>(S::load(c.hist[3].add(k)));
        let len2 = xi.norm2();
        let p = xi - n.scale(xi.dot(n));
        let p2 = p.norm2();
        let rotated = V3::select(p2.gt(zero), p.scale((len2 / p2).sqrt()), V3::zero());
        let x_old = V3::select(len2.eq(zero), xi, rotated);
        // 4b. the trial displacement and force, the cap, the energies.
        let ds = v_t.scale(V::splat(c.dt));
        let (x, f) = if PLAIN {
            let x_trial = x_old + ds;
            let f_trial = x_trial.scale(-k_t);
            let f2 = f_trial.norm2();
            stiff = half * (k_t - k_old) * x_old.dot(x_trial);
            let slide = f2.gt(f_max * f_max);
            // A block with no sliding lane skips the cap (a division and a square root), which
            // leaves exactly the trial values the selects below would keep. In the bench's
            // settled pile a third of the touching contacts slide each step and two blocks in
            // three have a sliding lane; the cap computed for every block was no faster there
            // (docs/performance.md).
            if S::any(slide) {
                let scale = f_max / f2.sqrt();
                let x = V3::select(slide, x_trial.scale(scale), x_trial);
                let f = V3::select(slide, f_trial.scale(scale), f_trial);
                let d_slip = half * (x_old.scale(k_old) + x.scale(k_t)).dot(ds)
                    - half * k_t * x.norm2()
                    + half * k_old * x_old.norm2()
                    + stiff;
                slip = V::select(slide, d_slip, zero);
                (x, f)
            } else {
                (x_trial, f_trial)
            }
        } else {
            let eta = match c.tdamp {
                TDamp::None => zero,
                TDamp::XGammat(x) => V::splat(x) * cn,
                TDamp::Tsuji(two_beta_t) => V::splat(two_beta_t) * (m_dash * k_t).sqrt(),
            };
            let lammps_cap = matches!(c.tdamp, TDamp::XGammat(_));
            // Mindlin–Deresiewicz's last load reversal, in the SDS spring's columns (see
            // `ContactOptions::checked`), rotated as the history is.
            let r_old = if c.flavour.micro_slip {
                let r = V3::new(
                    V::<S>(S::load(c.roll_hist[0].add(k))),
                    V(S::load(c.roll_hist[1].add(k))),
                    V(S::load(c.roll_hist[2].add(k))),
                );
                let len2 = r.norm2();
                let p = r - n.scale(r.dot(n));
                let p2 = p.norm2();
                let rotated = V3::select(p2.gt(zero), p.scale((len2 / p2).sqrt()), V3::zero());
                V3::select(len2.eq(zero), r, rotated)
            } else {
                V3::zero()
            };
            let t = law_general(
                c.flavour, touch, x_old, k_old, k_t, ds, v_t, eta, f_max, lammps_cap, r_old,
            );
            if c.flavour.micro_slip {
                let kept = V3::select(touch, t.r, V3::zero());
                S::store(c.roll_hist[0].add(k), kept.x.0);
                S::store(c.roll_hist[1].add(k), kept.y.0);
                S::store(c.roll_hist[2].add(k), kept.z.0);
            }
            (slip, stiff, f_d) = (t.slip, t.stiff, t.f_d);
            (t.x, t.f)
        };
        // 4c. the history stored. Touching: the new displacement; released this step: zero;
        // apart before and after: left as it was (zero, as the engine writes it).
        let apart = V3::select(k_old.eq(zero), xi, V3::zero());
        let kept = V3::select(touch, x, apart);
        S::store(c.hist[0].add(k), kept.x.0);
        S::store(c.hist[1].add(k), kept.y.0);
        S::store(c.hist[2].add(k), kept.z.0);
        S::store(c.hist[3].add(k), V::select(touch, k_t, zero).0);
        force = force + f;
        tangential = f;
    }
    let w = n.cross(tangential);
    let (mut ti, mut tj) = (w.scale(li), w.scale(lj));
    // 5. rolling resistance (see `rolling::constant_torque`).
    let mut roll = V3::<S>::zero();
    let (w_rel, i_red, mu_r) = roll_in.get();
    if !R::ON {
    } else if let Some((k_roll, gamma_roll)) = c.sds {
        // See `rolling::sds`.
        let v_r = w_rel.cross(n).scale(r_eff);
        let psi = V3::new(
            V::<S>(S::load(c.roll_hist[0].add(k))),
            V(S::load(c.roll_hist[1].add(k))),
            V(S::load(c.roll_hist[2].add(k))),
        );
        let len2 = psi.norm2();
        let p = psi - n.scale(psi.dot(n));
        let p2 = p.norm2();
        let rotated = V3::select(p2.gt(zero), p.scale((len2 / p2).sqrt()), V3::zero());
        let psi0 = V3::select(len2.eq(zero), psi, rotated);
        let g = V::splat(gamma_roll);
        let psi1 = psi0 + v_r.scale(V::splat(c.dt));
        let f = psi1.scale(-V::splat(k_roll)) - v_r.scale(g);
        let cap = mu_r * f_n;
        let f2 = f.norm2();
        let slide = f2.gt(cap * cap);
        let (psi, f) = if S::any(slide) {
            let fc = f.scale(cap / f2.sqrt());
            let a = fc + v_r.scale(g);
            let nk = V::splat(-k_roll);
            let pc = V3::new(a.x / nk, a.y / nk, a.z / nk);
            (V3::select(slide, pc, psi1), V3::select(slide, fc, f))
        } else {
            (psi1, f)
        };
        let kept = V3::select(touch, psi, V3::zero());
        S::store(c.roll_hist[0].add(k), kept.x.0);
        S::store(c.roll_hist[1].add(k), kept.y.0);
        S::store(c.roll_hist[2].add(k), kept.z.0);
        roll = n.cross(f).scale(r_eff);
        ti = ti + roll;
        tj = tj - roll;
    } else {
        let w_r = w_rel - n.scale(w_rel.dot(n));
        let wr = w_r.norm2().sqrt();
        let m_max = mu_r * r_eff * f_n;
        let m = if c.dt > 0.0 {
            (i_red * wr / V::splat(c.dt)).min(m_max)
        } else {
            m_max
        };
        roll = V3::select(wr.gt(zero), w_r.scale(-(m / wr)), V3::zero());
        ti = ti + roll;
        tj = tj - roll;
    }
    // 6. the records, the dashpot and rolling outputs, the energy sums.
    // Functions, not closures: a closure does not inherit the kernel's target features, and
    // where it stays out of line its intrinsics are calls.
    #[inline(always)]
    fn on<S: Lanes>(touch: S::M, v: V<S>) -> S::F {
        V::select(touch, v, V::splat(0.0)).0
    }
    #[inline(always)]
    fn rows<S: Lanes>(touch: S::M, f: V3<S>, t: V3<S>, k_n: V<S>, count: S::F) -> [S::F; 8] {
        [
            on(touch, f.x),
            on(touch, f.y),
            on(touch, f.z),
            on(touch, t.x),
            on(touch, t.y),
            on(touch, t.z),
            k_n.0,
            count,
        ]
    }
    let k_n = V(on(touch, k_n));
    let count = V::select(k_n.gt(zero), V::splat(1.0), zero).0;
    c.put_records::<S>(false, k, rows(touch, force, ti, k_n, count));
    // A wall has no record of its own; folded results leave the second body's unwritten.
    if c.second {
        c.put_records::<S>(true, k, rows(touch, -force, tj, k_n, count));
    }
    if !c.damping.is_null() {
        S::store(c.damping.add(k), on(touch, damping));
        if !c.dnorm_out[0].is_null() {
            for (p, v) in c.dnorm_out.iter().zip([n.x, n.y, n.z]) {
                S::store(p.add(k), on(touch, v));
            }
        }
    }
    if !PLAIN && !c.tdamp_out[0].is_null() {
        let wd = n.cross(f_d);
        let (a, b) = (wd.scale(li), wd.scale(lj));
        let v = [f_d.x, f_d.y, f_d.z, a.x, a.y, a.z, b.x, b.y, b.z];
        for (p, v) in c.tdamp_out.iter().zip(v) {
            S::store(p.add(k), on(touch, v));
        }
    }
    if R::ON && !c.roll_out[0].is_null() {
        for (p, v) in c.roll_out.iter().zip([roll.x, roll.y, roll.z]) {
            S::store(p.add(k), on(touch, v));
        }
    }
    // Each contact's energies go to the running sum of its list position mod 8, in list order
    // within each (a block of N lanes starts at a multiple of N within the chunk, and the
    // chunks at multiples of 8): the same sums whatever the lane width. Apart blocks add
    // nothing, which is what adding their zeros would do (a sum that starts at +0 is never -0).
    let sums = &mut *c.sums;
    let l = k % 8;
    for (acc, v) in sums.0.iter_mut().zip([slip, stiff]) {
        let p = acc.as_mut_ptr().add(l);
        S::store(p, (V::<S>(S::load(p)) + v).0);
    }
    set_zero_flags::<S>(c.zero, k, false);
}

/// What [`law_general`] gives: the new history, the tangential force (spring and dashpot), the
/// dashpot's share, and the (slip, stiffening) energies, J.
struct General<S: Lanes> {
    x: V3<S>,
    f: V3<S>,
    f_d: V3<S>,
    slip: V<S>,
    stiff: V<S>,
    /// Mindlin–Deresiewicz's last load reversal (zero for the other variants).
    r: V3<S>,
}

/// [`crate::contact::Mindlin::micro_slip`] lane by lane, operation for operation (the cube
/// root taken lane by lane with `f64::cbrt`, as the scalar law takes it).
#[inline(always)]
unsafe fn micro_slip<S: Lanes>(
    f: V3<S>,
    r: V3<S>,
    ds: V3<S>,
    k_t: V<S>,
    f_max: V<S>,
) -> (V3<S>, V3<S>) {
    let zero = V::<S>::splat(0.0);
    let one = V::<S>::splat(1.0);
    let inc = ds.scale(-k_t);
    let reverses = inc.dot(f - r).lt(zero);
    let r = V3::select(reverses, f, r);
    let virgin_c = V::select(
        r.x.eq(zero),
        V::select(
            r.y.eq(zero),
            V::select(r.z.eq(zero), one, V::splat(2.0)),
            V::splat(2.0),
        ),
        V::splat(2.0),
    );
    let dev = (f - r).norm2().sqrt();
    let t3 = V::select(
        f_max.gt(zero),
        (one - dev / (virgin_c * f_max)).max(zero),
        one,
    );
    let mut buf = [0.0f64; 8];
    S::store(buf.as_mut_ptr(), t3.0);
    for b in buf.iter_mut().take(S::N) {
        *b = b.cbrt();
    }
    let theta = V::<S>(S::load(buf.as_ptr()));
    (f + inc.scale(theta), r)
}

/// The Mindlin variants and the tangential dashpot: [`crate::contact::Mindlin::update_general`]
/// lane by lane, operation for operation (see there for the energies), from the rotated
/// history `x_old`, the old and new stiffness, the displacement increment `ds`, the tangential
/// velocity `v_t`, the dashpot coefficient `eta` and the cap `f_max`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn law_general<S: Lanes>(
    h: MindlinHistory,
    touch: S::M,
    x_old: V3<S>,
    k_old: V<S>,
    k_t: V<S>,
    ds: V3<S>,
    v_t: V3<S>,
    eta: V<S>,
    f_max: V<S>,
    lammps_cap: bool,
    r_old: V3<S>,
) -> General<S> {
    let zero = V::<S>::splat(0.0);
    let half = V::<S>::splat(0.5);
    let (f_prev, u0) = if h.force {
        let u0 = V::select(k_old.gt(zero), half * x_old.norm2() / k_old, zero);
        (x_old, u0)
    } else {
        (x_old.scale(-k_old), half * k_old * x_old.norm2())
    };
    let h0 = if h.rescale {
        V3::select(k_t.lt(k_old), x_old.scale(k_t / k_old), x_old)
    } else {
        x_old
    };
    let (x_tr, f_tr, u_tr) = if h.force {
        let f = V3::select(touch, h0 - ds.scale(k_t), V3::zero());
        (f, f, V::select(touch, half * f.norm2() / k_t, zero))
    } else {
        let x = h0 + ds;
        (x, x.scale(-k_t), half * k_t * x.norm2())
    };
    let stiff = u_tr - u0 + half * (f_prev + f_tr).dot(ds);
    let (x_tr, f_tr, u_tr, f_el, u_el, r) = if h.micro_slip {
        let (f, r) = micro_slip(h0, r_old, ds, k_t, f_max);
        let f = V3::select(touch, f, V3::zero());
        let u = V::select(touch, half * f.norm2() / k_t, zero);
        (f, f, u, f_tr, u_tr, r)
    } else {
        (x_tr, f_tr, u_tr, f_tr, u_tr, V3::zero())
    };
    let rest = if h.micro_slip {
        u_el - u_tr + half * (f_el - f_tr).dot(ds)
    } else {
        zero
    };
    let f_d = v_t.scale(-eta);
    let f_tot = f_tr + f_d;
    let f2 = f_tot.norm2();
    // A contact apart has f_max = 0 and f_tot = 0 (k_t and eta are 0): it never slides.
    let slide = f2.gt(f_max * f_max);
    let (x, f, f_d, slip) = if S::any(slide) {
        let (x, f_s, f_dc) = if lammps_cap {
            let f = f_tot.scale(f_max / f2.sqrt());
            let f_s = f - f_d;
            let x = if h.force {
                f_s
            } else {
                let nk = -k_t;
                V3::new(f_s.x / nk, f_s.y / nk, f_s.z / nk)
            };
            (x, f_s, f_d)
        } else {
            let el = f_tr.norm2().sqrt();
            let vd = f_d.norm2().sqrt();
            let against = f_tr.dot(f_d).lt(zero);
            let one = V::<S>::splat(1.0);
            let (yes_vd, yes_el) = (
                V::select(vd.lt(el), one, zero),
                V::select(el.gt(f_max), one, zero),
            );
            let spring_slides = V::select(against, yes_vd, yes_el).gt(half);
            let sc = f_max / el;
            let x_sl = if h.force {
                f_tr.scale(sc)
            } else {
                x_tr.scale(sc)
            };
            let fill = V::select(against, f_max + el, f_max - el);
            (
                V3::select(spring_slides, x_sl, x_tr),
                V3::select(spring_slides, f_tr.scale(sc), f_tr),
                V3::select(spring_slides, V3::zero(), f_d.scale(fill / vd)),
            )
        };
        let x = V3::select(slide, x, x_tr);
        let f_s = V3::select(slide, f_s, f_tr);
        let f_dc = V3::select(slide, f_dc, f_d);
        let u1 = if h.force {
            half * f_s.norm2() / k_t
        } else {
            half * k_t * x.norm2()
        };
        let d = u_el - u1 + half * (f_el - f_s).dot(ds);
        let f = V3::select(slide, f_s + f_dc, f_tot);
        (x, f, f_dc, V::select(slide, d, rest))
    } else {
        (x_tr, f_tot, f_d, rest)
    };
    General {
        x,
        f,
        f_d,
        slip,
        stiff,
        r,
    }
}

/// Calls `$f::<S, ALIKE, R, PLAIN>$args` with the instantiation that `$c`'s spheres and law
/// need (one radius or several; rolling resistance or none; the paper's tangential law or
/// another).
macro_rules! pair_dispatch {
    ($c:expr, $f:ident, $s:ty, $args:tt) => {
        match ($c.alike.is_some(), $c.law.rolling, $c.law.plain) {
            (true, false, true) => $f::<$s, true, NoRoll, true> $args,
            (false, false, true) => $f::<$s, false, NoRoll, true> $args,
            (true, true, true) => $f::<$s, true, Roll<$s>, true> $args,
            (false, true, true) => $f::<$s, false, Roll<$s>, true> $args,
            (true, false, false) => $f::<$s, true, NoRoll, false> $args,
            (false, false, false) => $f::<$s, false, NoRoll, false> $args,
            (true, true, false) => $f::<$s, true, Roll<$s>, false> $args,
            (false, true, false) => $f::<$s, false, Roll<$s>, false> $args,
        }
    };
}

impl Blocks for PairCtx {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, k: usize) {
        pair_dispatch!(self, pair_block, S, (self, k))
    }

    /// Software-pipelined where the context says so ([`Pipelining`]): the geometry of the next
    /// block (gathers, a square root and a division: a long chain of latencies) is issued
    /// before the law of this one, so the two chains overlap. The blocks' laws run in list
    /// order with the same operations, so the bits are those of `block` one block after
    /// another, pipelined or not.
    #[inline(always)]
    unsafe fn range<S: Lanes>(&self, lo: usize, hi: usize) {
        pair_dispatch!(self, pair_range, S, (self, lo, hi))
    }
}

/// [`Blocks::range`] of the pair kernel, with `ALIKE` as in [`pair_geometry`].
/// Whether a test asked for the hints on every list (they change no results, so a test may
/// set this while others run).
#[cfg(test)]
static PREFETCH_ALWAYS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[inline]
fn prefetch_forced() -> bool {
    #[cfg(test)]
    return PREFETCH_ALWAYS.load(Ordering::Relaxed);
    #[cfg(not(test))]
    false
}

/// How far ahead of the kernel, in list positions, [`prefetch_list`] asks for the list's lines
/// on one thread. Measured within single runs on the Zen 5 (`bench --alternate`, the 48000
/// pile): 512 against 128 +2 to +9% on the AVX-512 path, +10 to +12% on the AVX2 one, the
/// 384,000 pile +10%; 64 and 256 no better than 128, 768 and 1024 no better than 512.
pub(super) const PREFETCH_PAIRS_ALONE: usize = 512;

/// How far ahead of the sphere–wall kernel, in list positions, it asks for the lines of the
/// spheres it will read ([`prefetch_wall_spheres`]), where the list's hints are on. A step of a
/// large pile streams every sphere through the caches, so that by the sphere–wall pairs, which
/// come first and read the spheres along the walls (a fifth of a pile's, spread over the whole
/// order), their lines are gone: measured on the Zen 5 (`bench --chunk-times`, the 48000 pile,
/// one thread), the sphere–wall pairs' 132–136 µs a step became 85–98 µs with 16, 32 or 64.
pub(super) const PREFETCH_WALL_PAIRS: usize = 32;

/// The same on a team, whose threads share the memory's bandwidth and each other's lines:
/// there 512 ran 7–8% slower than 128 (the 48000 pile on two threads), 256 2% slower.
pub(super) const PREFETCH_PAIRS_TEAM: usize = 128;

/// Asks for the history columns' lines (8 pairs each), the pair list's and ring index's (16
/// pairs each) and the position, velocity and spin lines of one second sphere per eight pairs,
/// [`PREFETCH_PAIRS_ALONE`] (on a team [`PREFETCH_PAIRS_TEAM`]) list positions past `k`. In a large pile these stream from beyond the
/// L2, and the hardware's prefetchers did not keep up with so many streams at once: the kernel
/// waited on the history's and the second spheres' loads (the 48000 pile). A hint only: the
/// list's addresses may lie past the columns' ends, where nothing is read.
#[inline(always)]
unsafe fn prefetch_list(c: &PairCtx, k: usize) {
    #[cfg(target_arch = "x86_64")]
    if k.is_multiple_of(8) {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let ahead = k + c.ahead;
        for h in c.law.hist {
            _mm_prefetch::<_MM_HINT_T0>(h.wrapping_add(ahead) as *const i8);
        }
        // One second sphere's lines per eight pairs: the second spheres run ahead along the
        // curve in a few streams of their own, which one in eight finds often enough.
        if ahead + 7 < c.law.n {
            let j = *c.pj.add(ahead + 7) as usize;
            for col in [c.s.pos, c.s.vel, c.s.omega] {
                for p in col {
                    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(j) as *const i8);
                }
            }
        }
        if k.is_multiple_of(16) {
            _mm_prefetch::<_MM_HINT_T0>(c.pi.wrapping_add(ahead) as *const i8);
            _mm_prefetch::<_MM_HINT_T0>(c.pj.wrapping_add(ahead) as *const i8);
            if !c.law.ring_slot.is_null() {
                _mm_prefetch::<_MM_HINT_T0>(c.law.ring_slot.wrapping_add(ahead) as *const i8);
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (c, k);
}

#[inline(always)]
unsafe fn pair_range<S: Lanes, const ALIKE: bool, R: RollIn<S>, const PLAIN: bool>(
    c: &PairCtx,
    lo: usize,
    hi: usize,
) {
    // Two loops, with and without the hints, rather than a test per block: the test alone
    // cost the short lists about 9 instructions per particle-step (callgrind, AVX2 path).
    let k = if c.prefetch {
        pair_blocks::<S, ALIKE, R, PLAIN, true>(c, lo, hi)
    } else {
        pair_blocks::<S, ALIKE, R, PLAIN, false>(c, lo, hi)
    };
    for k in k..hi {
        pair_block::<Scalar, ALIKE, R::Tail, PLAIN>(c, k);
    }
}

/// The whole blocks of `lo..hi`, with the hints of [`prefetch_list`] where `PF`; returns where
/// the tail starts.
#[inline(always)]
unsafe fn pair_blocks<
    S: Lanes,
    const ALIKE: bool,
    R: RollIn<S>,
    const PLAIN: bool,
    const PF: bool,
>(
    c: &PairCtx,
    lo: usize,
    hi: usize,
) -> usize {
    let mut k = lo;
    if !c.pipelined {
        while k + S::N <= hi {
            if PF {
                prefetch_list(c, k);
            }
            pair_block::<S, ALIKE, R, PLAIN>(c, k);
            k += S::N;
        }
    } else if k + S::N <= hi {
        let mut cur = pair_geometry::<S, ALIKE, R>(c, k);
        while k + 2 * S::N <= hi {
            if PF {
                prefetch_list(c, k);
            }
            let next = pair_geometry::<S, ALIKE, R>(c, k + S::N);
            if let Some(g) = cur {
                law::<S, R, PLAIN>(&c.law, k, g);
            }
            cur = next;
            k += S::N;
        }
        if let Some(g) = cur {
            law::<S, R, PLAIN>(&c.law, k, g);
        }
        k += S::N;
    }
    k
}

impl Blocks for WallCtx {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, k: usize) {
        wall_block::<S>(self, k)
    }

    #[inline(always)]
    unsafe fn range<S: Lanes>(&self, lo: usize, hi: usize) {
        if self.ahead == 0 {
            return super::simd::blocks_range::<Self, S>(self, lo, hi);
        }
        // The same blocks and tail as `blocks_range`, each block first asking for the lines
        // of the spheres `ahead` positions on.
        let mut k = lo;
        while k + S::N <= hi {
            prefetch_wall_spheres(self, k + self.ahead, S::N);
            wall_block::<S>(self, k);
            k += S::N;
        }
        while k < hi {
            wall_block::<Scalar>(self, k);
            k += 1;
        }
    }
}

/// Asks for the position, velocity, spin, radius and mass lines of the spheres of wall pairs
/// `k..k + m` (those below the list's end).
#[inline(always)]
unsafe fn prefetch_wall_spheres(c: &WallCtx, k: usize, m: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        for q in k..(k + m).min(c.law.n) {
            let i = *c.wp.add(q) as usize;
            for col in [c.s.pos, c.s.vel, c.s.omega] {
                for p in col {
                    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(i) as *const i8);
                }
            }
            _mm_prefetch::<_MM_HINT_T0>(c.s.radius.wrapping_add(i) as *const i8);
            _mm_prefetch::<_MM_HINT_T0>(c.s.mass.wrapping_add(i) as *const i8);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (c, k, m);
}

/// One mark per sphere: whether it touches another sphere (see `Pipeline::use_marks`).
#[derive(Debug, Default)]
pub(super) struct Marks(pub Vec<AtomicU8>);

impl Clone for Marks {
    fn clone(&self) -> Marks {
        Marks(
            self.0
                .iter()
                .map(|m| AtomicU8::new(m.load(Ordering::Relaxed)))
                .collect(),
        )
    }
}

/// A chunk's running (slip, stiffening) energy sums, J, one per list position mod 8, each in
/// list order; [`EnergySums::total`] combines them in a fixed order.
#[derive(Clone, Copy, Default)]
pub(super) struct EnergySums([[f64; 8]; 2]);

impl EnergySums {
    /// Adds the energies of the contact at list position `k` (the reference order).
    #[cfg(test)]
    fn add(&mut self, k: usize, e: [f64; 2]) {
        self.0[0][k % 8] += e[0];
        self.0[1][k % 8] += e[1];
    }
    /// (slip, stiffening) of the chunk: the eight sums combined pairwise, in a fixed order.
    fn total(&self) -> [f64; 2] {
        self.0
            .map(|a| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])))
    }
}

/// Gives a kernel context its chunk's energy sums.
pub(super) trait WithSums: Blocks + Copy {
    /// The context, summing into `sums`.
    fn with_sums(self, sums: *mut EnergySums) -> Self;
}

impl WithSums for PairCtx {
    fn with_sums(mut self, sums: *mut EnergySums) -> Self {
        self.law.sums = sums;
        self
    }
}

impl WithSums for WallCtx {
    fn with_sums(mut self, sums: *mut EnergySums) -> Self {
        self.law.sums = sums;
        self
    }
}

/// One parallel pass of a batched kernel over a contact list, in chunks of [`CONTACT_CHUNK`]
/// contacts: each chunk runs the kernel and sums its (slip, stiffening) energies in list
/// order. Built by [`pair_job_on`] or [`wall_job`], whose callers prove the list's entries in
/// range (so the kernel's gathers stay in bounds), it holds the borrows of what the kernel
/// reads and writes.
pub(super) struct ContactJob<'a, C: WithSums> {
    ctx: C,
    path: SimdPath,
    n: usize,
    parts: Parts<'a, [f64; 2]>,
}

// SAFETY: every chunk writes only its own list positions and its own partial (see `LawCtx`).
unsafe impl<C: WithSums> Sync for ContactJob<'_, C> {}

impl ContactJob<'_, PairCtx> {
    /// Leaves the records themselves as they were, the kernel writing the ring alone, where
    /// it writes one. For a step whose records no one reads: the gather reads the ring, and
    /// the caller takes the next step, which writes the records again, straight away (see
    /// `Pipeline::step`'s `go_on`). Returns whether they are left. The same bits: only what is
    /// stored changes.
    ///
    /// Only the touching pairs' records are left: a block found apart still writes its zeros
    /// to the records once, where their known-zero flags do not say so already, and sets the
    /// flags; a block that touches clears them. So the flags keep their meaning (1: the
    /// records hold zeros; 0 claims nothing), and the next step that stores the records writes
    /// every one not known to be zero.
    pub(super) fn leave_records(&mut self) -> bool {
        let l = &mut self.ctx.law;
        l.keep = l.ring.is_null();
        !l.keep
    }
    /// Where the gather reads the kernel's records (see `ForceColumns`): the records
    /// themselves or their ring; how many contacts (or ring slots) they are for; whether they
    /// are folded; and whether they are the ring.
    pub(super) fn records(&self) -> (*const super::Record, usize, bool, bool) {
        let l = &self.ctx.law;
        if l.ring.is_null() {
            (l.rec as *const super::Record, l.n, !l.second, false)
        } else {
            (l.ring as *const super::Record, l.ring_len, !l.second, true)
        }
    }
}

impl<'a, C: WithSums> ContactJob<'a, C> {
    /// The job of `n` contacts in `ctx` on `path`, its energy partials in `partials` (one
    /// per chunk, zeroed here).
    fn new(ctx: C, path: SimdPath, n: usize, partials: &'a mut Vec<[f64; 2]>) -> Self {
        partials.clear();
        partials.resize(n.div_ceil(CONTACT_CHUNK), [0.0; 2]);
        ContactJob {
            ctx,
            path,
            n,
            parts: Parts::new(partials),
        }
    }

    /// Number of chunks.
    pub(super) fn chunks(&self) -> usize {
        self.n.div_ceil(CONTACT_CHUNK)
    }

    /// Chunk `ch` (each chunk exactly once per pass).
    pub(super) fn run(&self, ch: usize) {
        let lo = ch * CONTACT_CHUNK;
        let hi = (lo + CONTACT_CHUNK).min(self.n);
        let mut sums = EnergySums::default();
        let ctx = self.ctx.with_sums(&mut sums);
        // SAFETY: chunk `ch` owns list positions lo..hi of every output column; the job's
        // builder had its indices proven in range (see `pair_job_on`, `wall_job`) and the path was checked against the CPU when it was chosen;
        // `sums` is this chunk's own.
        unsafe { run_blocks(self.path, &ctx, lo, hi) };
        // SAFETY: `ch` is this job's own chunk.
        unsafe { self.parts.chunk(ch, 1)[0] = sums.total() };
    }

    /// Runs every chunk on `crew` (one phase).
    #[cfg(test)]
    pub(super) fn run_all(&self, crew: &Crew) {
        crew.for_each(self.chunks(), &|c| self.run(c));
    }
}

/// The rolling displacement columns of `hist` for the kernel, null where it keeps none.
fn roll_ptrs(hist: &mut HistoryColumns) -> [*mut f64; 3] {
    if hist.has_roll() {
        [0, 1, 2].map(|a| hist.roll[a].as_mut_ptr())
    } else {
        [std::ptr::null_mut(); 3]
    }
}

/// What the pair kernel needs of the spheres besides their columns: consistent columns and,
/// with several materials, every material in the property table.
pub(super) fn check_spheres(ps: &ParticleSet, tables: &PropTables) {
    assert!(ps.is_consistent());
    let nmat = tables.n;
    // Only the per-pair property rows (several materials) read the spheres' materials.
    assert!(nmat == 1 || ps.material.iter().all(|&m| (m as usize) < nmat) || ps.is_empty());
}

/// The pass over every sphere–sphere pair of the list, reading the sphere columns `s`;
/// `partials` gets each chunk's (slip, stiffening) energies, summed in list order.
///
/// # Safety
/// `s` points to the columns of a set that passed [`check_spheres`] with `tables`, alive for
/// the job's life, whose spheres' position, velocity, spin, radius, mass and material nothing
/// writes while a chunk that reads them runs; every entry of `pair_i` and `pair_j` is below
/// `s.n` (`ContactSet::indices_in_range`: the kernel reads through them unchecked). With
/// several materials, `rows` has a row of the property tables per pair, each below
/// `tables.n`² (the kernel reads the tables through them unchecked).
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn pair_job_on<'a>(
    path: SimdPath,
    model: &ContactModel,
    tables: &'a PropTables,
    s: SphereCols,
    pair_i: &'a [u32],
    pair_j: &'a [u32],
    hist: &'a mut HistoryColumns,
    out: &'a mut ForceColumns,
    partials: &'a mut Vec<[f64; 2]>,
    dt: f64,
    touched: Option<&'a [AtomicU8]>,
    fold: bool,
    pipelining: Pipelining,
    hints: Option<usize>,
    memo: &mut Option<AlikeMemo>,
    unchanged: bool,
    rows: &'a [u32],
) -> ContactJob<'a, PairCtx> {
    let n = pair_i.len();
    let law = LawCtx::of(model, dt);
    hist.keep_roll(law.sds.is_some() || law.flavour.micro_slip);
    assert!(pair_j.len() == n && hist.len() == n && hist.is_consistent());
    let np = s.n;
    let nmat = tables.n;
    let alike = match *memo {
        Some(m)
            if unchanged
                && m.n == np
                && m.rolling == law.rolling
                && m.dash_mass == law.dash_mass =>
        {
            m.alike
        }
        _ => {
            // SAFETY: `s` has `np` spheres (the caller's guarantee).
            let alike = Alike::of(&s, path, &law);
            *memo = Some(AlikeMemo {
                n: np,
                rolling: law.rolling,
                dash_mass: law.dash_mass,
                alike,
            });
            alike
        }
    };
    out.resize(n);
    // Alike spheres have the same lever arm on both sides of a contact, bit for bit; a
    // rolling torque is not the same on both.
    out.fold(fold && alike.is_some() && !law.rolling);
    let second = !out.folded;
    let ctx = PairCtx {
        pi: pair_i.as_ptr(),
        pj: pair_j.as_ptr(),
        s,
        nmat,
        e_star: tables.e_star.as_ptr(),
        friction: tables.friction.as_ptr(),
        kt_over_kn: tables.kt_over_kn.as_ptr(),
        rolling_friction: tables.rolling_friction.as_ptr(),
        two_beta: tables.two_beta.as_ptr(),
        rows: {
            // The kernel reads a row per pair through this, unchecked.
            assert!(nmat == 1 || rows.len() == n);
            rows.as_ptr()
        },
        one: if nmat == 1 {
            [
                tables.e_star[0],
                tables.friction[0],
                tables.kt_over_kn[0],
                tables.rolling_friction[0],
                tables.two_beta[0],
            ]
        } else {
            [0.0; 5]
        },
        law: law.bound_to(model, hist, out, second, true),
        touched: touched.map(|t| {
            assert!(t.len() == np);
            t.as_ptr()
        }),
        alike: alike.filter(|_| nmat == 1),
        pipelined: pipelining.0,
        prefetch: hints.is_some() || prefetch_forced(),
        ahead: hints.unwrap_or(PREFETCH_PAIRS_ALONE),
    };
    ContactJob::new(ctx, path, n, partials)
}

/// [`pair_job_on`] over the columns of `ps`, run as one phase on `crew`.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_pass(
    crew: &Crew,
    path: SimdPath,
    model: &ContactModel,
    tables: &PropTables,
    ps: &ParticleSet,
    pair_i: &[u32],
    pair_j: &[u32],
    hist: &mut HistoryColumns,
    out: &mut ForceColumns,
    partials: &mut Vec<[f64; 2]>,
    dt: f64,
    touched: Option<&[AtomicU8]>,
) {
    check_spheres(ps, tables);
    let n = ps.len() as u32;
    assert!(
        pair_i.iter().chain(pair_j).all(|&s| s < n),
        "a pair out of range"
    );
    let nmat = tables.n;
    let rows: Vec<u32> = pair_i
        .iter()
        .zip(pair_j)
        .map(|(&i, &j)| {
            (ps.material[i as usize] as usize * nmat + ps.material[j as usize] as usize) as u32
        })
        .collect();
    // SAFETY: the columns of `ps` and the pairs, checked just above, borrowed until the pass
    // is done; the rows are of the spheres' materials, which `check_spheres` bounds.
    unsafe {
        pair_job_on(
            path,
            model,
            tables,
            SphereCols::of(ps),
            pair_i,
            pair_j,
            hist,
            out,
            partials,
            dt,
            touched,
            true,
            Pipelining::best(),
            super::ListHints::Auto
                .wants(pair_i.len())
                .then_some(PREFETCH_PAIRS_ALONE),
            &mut None,
            false,
            &rows,
        )
    }
    .run_all(crew);
}

/// The law for the `S::N` sphere–wall pairs starting at list position `k`: the geometry of
/// [`wall_force`] (the sphere is the first body, the wall the second, of infinite radius and
/// mass), then the same law as the sphere pairs.
#[inline(always)]
unsafe fn wall_block<S: Lanes>(c: &WallCtx, k: usize) {
    let zero = V::<S>::splat(0.0);
    let ii = S::load_idx(c.wp.add(k));
    let ww = S::load_idx(c.ww.add(k));
    let pa = gather3::<S>(c.s.pos, ii);
    let ri = V::<S>(S::gather(c.s.radius, ii));
    let normal = gather3::<S>(c.normal, ww);
    let point = gather3::<S>(c.point, ww);
    let active = V::<S>(S::gather(c.active, ww));
    let gap = (pa - point).dot(normal);
    // Touching: an active wall nearer than the radius (`!active || gap >= ri` is apart).
    let reach = V::select(active.gt(zero), ri, V::splat(f64::NEG_INFINITY));
    let touch = gap.lt(reach);
    if untouched::<S>(&c.law, k, touch) {
        return;
    }
    let n = normal.scale(V::splat(-1.0));
    let overlap = V::select(touch, ri - gap, zero);
    let li = ri - overlap;
    let va = gather3::<S>(c.s.vel, ii);
    let wa = gather3::<S>(c.s.omega, ii);
    let wv = gather3::<S>(c.wall_vel, ww);
    let rel = (va - wv) + wa.scale(li).cross(n);
    let m = V::<S>(S::gather(c.s.mass, ii));
    let (e_star, friction, kt_over_kn, mu_r, two_beta) = if c.uniform {
        splat_props::<S>(c.one)
    } else {
        let mut row = [0u32; 8];
        for (l, r) in row.iter_mut().enumerate().take(S::N) {
            let a = *c.s.material.add(*c.wp.add(k + l) as usize) as u32;
            *r = a * c.wall_stride + *c.wall_mat.add(*c.ww.add(k + l) as usize);
        }
        let row = S::load_idx(row.as_ptr());
        (
            V(S::gather(c.e_star, row)),
            V(S::gather(c.friction, row)),
            V(S::gather(c.kt_over_kn, row)),
            if c.law.rolling {
                V(S::gather(c.rolling_friction, row))
            } else {
                zero
            },
            if c.law.dashpot.is_some() {
                V(S::gather(c.two_beta, row))
            } else {
                zero
            },
        )
    };
    let (w_rel, i_red) = if c.law.rolling {
        (wa, V(S::gather(c.s.inertia, ii)))
    } else {
        (V3::zero(), zero)
    };
    macro_rules! geometry {
        ($roll:expr) => {
            Geometry {
                touch,
                n,
                overlap,
                li,
                lj: zero,
                rel,
                r_eff: ri,
                m_dash: m,
                e_star,
                friction,
                kt_over_kn,
                two_beta,
                roll: $roll,
            }
        };
    }
    match (c.law.rolling, c.law.plain) {
        (true, true) => {
            law::<S, Roll<S>, true>(&c.law, k, geometry!(Roll::make(w_rel, i_red, mu_r)))
        }
        (true, false) => {
            law::<S, Roll<S>, false>(&c.law, k, geometry!(Roll::make(w_rel, i_red, mu_r)))
        }
        (false, true) => law::<S, NoRoll, true>(&c.law, k, geometry!(NoRoll)),
        (false, false) => law::<S, NoRoll, false>(&c.law, k, geometry!(NoRoll)),
    }
}

/// The walls as columns for the sphere–wall kernel (a handful of rows, refilled every pass).
#[derive(Clone, Debug, Default)]
pub(super) struct WallColumns {
    normal: [Vec<f64>; 3],
    point: [Vec<f64>; 3],
    vel: [Vec<f64>; 3],
    active: Vec<f64>,
    material: Vec<u32>,
}

impl WallColumns {
    fn fill(&mut self, walls: &WallSet) {
        for c in self
            .normal
            .iter_mut()
            .chain(&mut self.point)
            .chain(&mut self.vel)
        {
            c.clear();
        }
        self.active.clear();
        self.material.clear();
        for w in &walls.walls {
            for c in 0..3 {
                self.normal[c].push(w.normal.get(c));
                self.point[c].push(w.point.get(c));
                self.vel[c].push(w.velocity.get(c));
            }
            self.active.push(if w.active { 1.0 } else { 0.0 });
            self.material.push(PropTables::wall_row(w.material) as u32);
        }
    }
}

/// The pass over every sphere–wall pair, writing `out`; `partials` gets each chunk's (slip,
/// stiffening) energies, summed in list order.
///
/// # Safety
/// Every entry of `wall_p` is below `ps.len()` and every entry of `wall_w` below
/// `walls.len()` (`ContactSet::indices_in_range`: the kernel reads through them unchecked).
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn wall_job<'a>(
    path: SimdPath,
    model: &ContactModel,
    tables: &'a PropTables,
    ps: &'a ParticleSet,
    walls: &WallSet,
    wall_p: &'a [u32],
    wall_w: &'a [u32],
    hist: &'a mut HistoryColumns,
    out: &'a mut ForceColumns,
    scratch: &'a mut WallColumns,
    partials: &'a mut Vec<[f64; 2]>,
    dt: f64,
    hints: bool,
) -> ContactJob<'a, WallCtx> {
    let n = wall_p.len();
    hist.keep_roll(
        matches!(model.rolling, RollingModel::Sds { .. })
            || model.tangential.history().is_some_and(|h| h.micro_slip),
    );
    assert!(wall_w.len() == n && hist.len() == n && hist.is_consistent());
    assert!(ps.is_consistent());
    let nmat = tables.n;
    scratch.fill(walls);
    let uniform = nmat == 1 && scratch.material.windows(2).all(|w| w[0] == w[1]);
    // Only the per-pair property rows read the spheres' materials.
    assert!(uniform || ps.material.iter().all(|&m| (m as usize) < nmat) || n == 0);
    let first_row = scratch.material.first().copied().unwrap_or(0) as usize;
    let row0 = if uniform { first_row } else { 0 };
    let w = &*scratch;
    out.resize(n);
    let law = LawCtx::of(model, dt);
    let ctx = WallCtx {
        wp: wall_p.as_ptr(),
        ww: wall_w.as_ptr(),
        s: SphereCols::of(ps),
        normal: [
            w.normal[0].as_ptr(),
            w.normal[1].as_ptr(),
            w.normal[2].as_ptr(),
        ],
        point: [
            w.point[0].as_ptr(),
            w.point[1].as_ptr(),
            w.point[2].as_ptr(),
        ],
        wall_vel: [w.vel[0].as_ptr(), w.vel[1].as_ptr(), w.vel[2].as_ptr()],
        active: w.active.as_ptr(),
        wall_mat: w.material.as_ptr(),
        wall_stride: tables.wall_stride() as u32,
        uniform,
        one: {
            let at = |c: &[f64]| c.get(row0).copied().unwrap_or(0.0);
            [
                at(&tables.wall_e_star),
                at(&tables.wall_friction),
                at(&tables.wall_kt_over_kn),
                at(&tables.wall_rolling_friction),
                at(&tables.wall_two_beta),
            ]
        },
        // SAFETY (of the offsets): the wall columns have 2 + n rows per material.
        e_star: unsafe { tables.wall_e_star.as_ptr().add(row0) },
        friction: unsafe { tables.wall_friction.as_ptr().add(row0) },
        kt_over_kn: unsafe { tables.wall_kt_over_kn.as_ptr().add(row0) },
        rolling_friction: unsafe { tables.wall_rolling_friction.as_ptr().add(row0) },
        two_beta: unsafe { tables.wall_two_beta.as_ptr().add(row0) },
        law: law.bound_to(model, hist, out, false, false),
        ahead: if hints { PREFETCH_WALL_PAIRS } else { 0 },
    };
    assert!(tables.wall_e_star.len() == tables.wall_stride() * nmat || n == 0);
    assert!(
        scratch
            .material
            .iter()
            .all(|&r| (r as usize) < tables.wall_stride())
            || n == 0
    );
    ContactJob::new(ctx, path, n, partials)
}

/// What [`dashpot_powers`] reads: the spheres' end-of-step velocities (x, y, z columns), the
/// pair list, each pair's dashpot force (N, 0 where there is none) and its unit normal from
/// the first sphere to the second (x, y, z columns: the kernel's, whose positions are the
/// end of the step's).
#[derive(Clone, Copy)]
pub(super) struct PowerCols {
    pub normal: [*const f64; 3],
    pub vel: [*const f64; 3],
    pub pi: *const u32,
    pub pj: *const u32,
    pub damping: *const f64,
    /// Number of spheres (the length of every sphere column).
    pub n: usize,
}

// SAFETY: read only, by any number of threads at once.
unsafe impl Sync for PowerCols {}

/// The sum of the sphere pairs' dashpot powers in `lo..hi`, W, each the dashpot force times
/// the relative normal velocity at the end of the step, `damping ((v_i - v_j).n)`, added in
/// list order to a sum started at +0 (a pair without a dashpot force adds +0, which leaves it
/// as it is). The same operations in the same order as one pair at a time, so the same bits
/// on every path.
///
/// # Safety
/// `c`'s pair columns, normals and forces have at least `hi` entries; every listed sphere is
/// in its columns; and `path` runs on this CPU.
pub(super) unsafe fn dashpot_powers(path: SimdPath, c: &PowerCols, lo: usize, hi: usize) -> f64 {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn avx2(c: &PowerCols, lo: usize, hi: usize) -> f64 {
        powers_range::<super::simd::Avx2>(c, lo, hi)
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(c: &PowerCols, lo: usize, hi: usize) -> f64 {
        powers_range::<super::simd::Avx512>(c, lo, hi)
    }
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => avx512(c, lo, hi),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => avx2(c, lo, hi),
        _ => powers_range::<Scalar>(c, lo, hi),
    }
}

#[inline(always)]
unsafe fn powers_range<S: Lanes>(c: &PowerCols, lo: usize, hi: usize) -> f64 {
    #[inline(always)]
    unsafe fn block<S: Lanes>(c: &PowerCols, k: usize, sum: &mut f64) {
        let zero = V::<S>::splat(0.0);
        let damping = V::<S>(S::load(c.damping.add(k)));
        // Pairs apart, and touching ones in a block of apart ones, carry no dashpot force.
        let none = damping.eq(zero);
        if S::all(none) {
            return;
        }
        let (i, j) = (S::load_idx(c.pi.add(k)), S::load_idx(c.pj.add(k)));
        // A block's first spheres are few and consecutive (the list is sorted by i within
        // each chunk): one load and a permute each, where they lie within N slots.
        let near = S::near(i, c.n);
        let (vi, vj) = (gi3::<S>(i, near, c.vel), gather3::<S>(c.vel, j));
        let nrm = V3::new(
            V::<S>(S::load(c.normal[0].add(k))),
            V(S::load(c.normal[1].add(k))),
            V(S::load(c.normal[2].add(k))),
        );
        // Vec3's operations in their order (no fused multiply-add).
        let power = damping * (vi - vj).dot(nrm);
        let mut lanes = [0.0; 8];
        S::store(lanes.as_mut_ptr(), V::select(none, zero, power).0);
        for &t in &lanes[..S::N] {
            *sum += t;
        }
    }
    // The sum's chain of additions overlaps the next blocks' loads.
    let (mut k, mut sum) = (lo, 0.0);
    while k + S::N <= hi {
        block::<S>(c, k, &mut sum);
        k += S::N;
    }
    while k < hi {
        block::<Scalar>(c, k, &mut sum);
        k += 1;
    }
    sum
}

/// What [`tangential_rolling_powers`] reads: the spheres' end-of-step velocities and spins
/// (x, y, z columns), the pair list, and each pair's tangential dashpot columns (its force on
/// the first sphere, N, then its torques on the first and on the second sphere, N m: nine
/// columns) and rolling torque on the first sphere (N m, three columns). A null column means
/// the run has no such law; a row of zeros, that the pair has none this step.
#[derive(Clone, Copy)]
pub(super) struct TrPowerCols {
    pub vel: [*const f64; 3],
    pub omega: [*const f64; 3],
    pub pi: *const u32,
    pub pj: *const u32,
    pub tdamp: [*const f64; 9],
    pub roll: [*const f64; 3],
    /// Number of spheres (the length of every sphere column).
    pub n: usize,
}

// SAFETY: read only, by any number of threads at once.
unsafe impl Sync for TrPowerCols {}

/// The sums over the sphere pairs in `lo..hi` of the tangential dashpots' and the rolling
/// torques' powers, W, each negated (what the contacts take from the spheres): a dashpot's
/// `f.(v_i - v_j) + a.w_i + b.w_j`, a rolling torque's `m.(w_i - w_j)`, with the end-of-step
/// velocities and spins. Each pair's term is subtracted from the running sum of its list
/// position mod 8 (in list order within each, from +0; a pair whose force, or torque, is zero
/// adds nothing), and the eight sums are added in order from +0, as the kernel sums its
/// energies: the same bits on every path, with no chain of additions one pair long.
/// `lo` is a multiple of 8.
///
/// # Safety
/// `c`'s pair columns, and its columns that are not null, have at least `hi` entries; every
/// listed sphere is in its sphere columns; and `path` runs on this CPU.
pub(super) unsafe fn tangential_rolling_powers(
    path: SimdPath,
    c: &TrPowerCols,
    lo: usize,
    hi: usize,
) -> [f64; 2] {
    // Inlined into each path's function, so that its lanes compile with that path's features.
    #[inline(always)]
    unsafe fn range<S: Lanes>(c: &TrPowerCols, lo: usize, hi: usize) -> [f64; 2] {
        match (c.tdamp[0].is_null(), c.roll[0].is_null()) {
            (false, false) => tr_range::<S, true, true>(c, lo, hi),
            (false, true) => tr_range::<S, true, false>(c, lo, hi),
            (true, false) => tr_range::<S, false, true>(c, lo, hi),
            (true, true) => [0.0; 2],
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn avx2(c: &TrPowerCols, lo: usize, hi: usize) -> [f64; 2] {
        range::<super::simd::Avx2>(c, lo, hi)
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(c: &TrPowerCols, lo: usize, hi: usize) -> [f64; 2] {
        range::<super::simd::Avx512>(c, lo, hi)
    }
    debug_assert!(lo.is_multiple_of(8));
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => avx512(c, lo, hi),
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => avx2(c, lo, hi),
        _ => range::<Scalar>(c, lo, hi),
    }
}

#[inline(always)]
unsafe fn tr_range<S: Lanes, const TD: bool, const RO: bool>(
    c: &TrPowerCols,
    lo: usize,
    hi: usize,
) -> [f64; 2] {
    #[inline(always)]
    unsafe fn block<S: Lanes, const TD: bool, const RO: bool>(
        c: &TrPowerCols,
        k: usize,
        sums: &mut [[f64; 8]; 2],
    ) {
        let zero = V::<S>::splat(0.0);
        let every = (1u32 << S::N) - 1;
        let col = |p: *const f64| V::<S>(S::load(p.add(k)));
        let cols3 = |p: &[*const f64]| V3::new(col(p[0]), col(p[1]), col(p[2]));
        let zeros =
            |v: V3<S>| S::bits(v.x.eq(zero)) & S::bits(v.y.eq(zero)) & S::bits(v.z.eq(zero));
        // Pairs apart, and the blocks of them that end each chunk of the list, are skipped
        // before any sphere is read.
        let (f, t_none) = if TD {
            let f = cols3(&c.tdamp[..3]);
            (f, zeros(f))
        } else {
            (V3::zero(), every)
        };
        let (m, r_none) = if RO {
            let m = cols3(&c.roll);
            (m, zeros(m))
        } else {
            (V3::zero(), every)
        };
        if t_none & r_none == every {
            return;
        }
        let (i, j) = (S::load_idx(c.pi.add(k)), S::load_idx(c.pj.add(k)));
        // A block's first spheres are few and consecutive (the list is sorted by i within
        // each chunk): one load and a permute each, where they lie within N slots.
        let near = S::near(i, c.n);
        let (wi, wj) = (gi3::<S>(i, near, c.omega), gather3::<S>(c.omega, j));
        // The lane's term where its vector is not zero, else +0, which leaves a sum as it is
        // (a sum started at +0 is never -0): what skipping the pair does.
        let unless_zero = |v: V3<S>, p: V<S>| {
            let q = V::select(v.z.eq(zero), zero, p);
            let q = V::select(v.y.eq(zero), q, p);
            V::select(v.x.eq(zero), q, p)
        };
        let take = |p: V<S>, sum: &mut [f64; 8]| {
            let at = sum.as_mut_ptr().add(k % 8);
            S::store(at, (V::<S>(S::load(at)) - p).0);
        };
        if TD && t_none != every {
            let (vi, vj) = (gi3::<S>(i, near, c.vel), gather3::<S>(c.vel, j));
            let (a, b) = (cols3(&c.tdamp[3..6]), cols3(&c.tdamp[6..]));
            // -x + y is y - x, bit for bit.
            let p = (f.dot(vi) + a.dot(wi)) + (b.dot(wj) - f.dot(vj));
            take(unless_zero(f, p), &mut sums[0]);
        }
        if RO && r_none != every {
            take(unless_zero(m, m.dot(wi - wj)), &mut sums[1]);
        }
    }
    let (mut k, mut sums) = (lo, [[0.0; 8]; 2]);
    while k + S::N <= hi {
        block::<S, TD, RO>(c, k, &mut sums);
        k += S::N;
    }
    while k < hi {
        block::<Scalar, TD, RO>(c, k, &mut sums);
        k += 1;
    }
    sums.map(|lanes| lanes.iter().fold(0.0, |s, &l| s + l))
}

/// [`wall_job`] run as one phase on `crew`.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(super) fn wall_pass(
    crew: &Crew,
    path: SimdPath,
    model: &ContactModel,
    tables: &PropTables,
    ps: &ParticleSet,
    walls: &WallSet,
    wall_p: &[u32],
    wall_w: &[u32],
    hist: &mut HistoryColumns,
    out: &mut ForceColumns,
    scratch: &mut WallColumns,
    partials: &mut Vec<[f64; 2]>,
    dt: f64,
    hints: bool,
) {
    assert!(
        wall_p.iter().all(|&p| (p as usize) < ps.len())
            && wall_w.iter().all(|&w| (w as usize) < walls.len()),
        "a sphere-wall pair out of range"
    );
    // SAFETY: the pairs, checked just above.
    unsafe {
        wall_job(
            path, model, tables, ps, walls, wall_p, wall_w, hist, out, scratch, partials, dt, hints,
        )
    }
    .run_all(crew);
}

/// The scalar reference for one sphere–wall pair: the force of wall `w` on sphere `i` by
/// [`ContactModel::evaluate`]; adds (slip, stiffening) energies to `acc`. The batched kernel
/// must give the same bits (tested below).
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn wall_force_reference(
    model: &ContactModel,
    tables: &PropTables,
    ps: &ParticleSet,
    walls: &WallSet,
    i: usize,
    w: usize,
    xi: &mut History,
    dt: f64,
    acc: &mut [f64; 2],
) -> ContactForce {
    let wall = &walls.walls[w];
    let ri = ps.radius[i];
    let gap = wall.distance(ps.pos(i));
    let n = -wall.normal;
    // Velocities are read only where the law needs them (most listed pairs do not touch).
    if !wall.active || gap >= ri {
        if xi.k_t != 0.0 {
            let rel = ps.vel(i) - wall.velocity + (ps.omega(i) * ri).cross(n);
            acc[1] += model.release(xi, n, rel, dt);
        }
        return ContactForce::default();
    }
    let overlap = ri - gap;
    let li = ri - overlap;
    let rel = ps.vel(i) - wall.velocity + (ps.omega(i) * li).cross(n);
    let m = ps.mass[i];
    let input = ContactInput {
        normal: n,
        overlap,
        rel_velocity: rel,
        r_eff: ri,
        m_eff: m,
        m_particle: m,
        props: *tables.wall(ps.material[i], wall.material),
        rel_spin: ps.omega(i),
        i_red: ps.inertia[i],
    };
    let out = model.evaluate(&input, xi, dt);
    acc[0] += out.slip_energy;
    acc[1] += out.stiffening_energy;
    let mut ti = n.cross(out.tangential) * li;
    if model.rolling != RollingModel::None {
        ti += out.rolling_torque;
    }
    ContactForce {
        force: out.force,
        torque: [ti, Vec3::ZERO],
        stiffness: out.stiffness,
        damping: out.damping_force,
    }
}

/// The scalar reference for one sphere–sphere pair, exactly as the law reads in
/// [`ContactModel::evaluate`]; the batched kernel must give the same bits (tested below).
#[allow(clippy::too_many_arguments)]
pub fn pair_force_reference(
    model: &ContactModel,
    props: &PairProps,
    ps: &ParticleSet,
    i: usize,
    j: usize,
    xi: &mut History,
    dt: f64,
    acc: &mut [f64; 2],
) -> ContactForce {
    let d = ps.pos(j) - ps.pos(i);
    let (ri, rj) = (ps.radius[i], ps.radius[j]);
    let sum = ri + rj;
    let dist2 = d.norm2();
    if dist2 >= sum * sum {
        if xi.k_t != 0.0 {
            let n = d * (1.0 / dist2.sqrt());
            let rel = ps.vel(i) - ps.vel(j) + (ps.omega(i) * ri + ps.omega(j) * rj).cross(n);
            acc[1] += model.release(xi, n, rel, dt);
        }
        return ContactForce::default();
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let overlap = sum - dist;
    let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let rel = ps.vel(i) - ps.vel(j) + (ps.omega(i) * li + ps.omega(j) * lj).cross(n);
    let (mi, mj) = (ps.mass[i], ps.mass[j]);
    let (ia, ib) = (ps.inertia[i], ps.inertia[j]);
    let input = ContactInput {
        normal: n,
        overlap,
        rel_velocity: rel,
        r_eff: ri * rj / (ri + rj),
        m_eff: mi * mj / (mi + mj),
        m_particle: 0.5 * (mi + mj),
        props: *props,
        rel_spin: ps.omega(i) - ps.omega(j),
        i_red: ia * ib / (ia + ib),
    };
    let out = model.evaluate(&input, xi, dt);
    acc[0] += out.slip_energy;
    acc[1] += out.stiffening_energy;
    let w = n.cross(out.tangential);
    let mut torque = [w * li, w * lj];
    if model.rolling != RollingModel::None {
        torque = [
            torque[0] + out.rolling_torque,
            torque[1] - out.rolling_torque,
        ];
    }
    ContactForce {
        force: out.force,
        torque,
        stiffness: out.stiffness,
        damping: out.damping_force,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{DampingModel, HistoryColumns};
    use crate::material::Material;
    use crate::team::Team;
    use rand::{RngExt, SeedableRng};

    /// The laws the kernel tests run: each damping model with the paper's tangential law,
    /// then the Mindlin variants, tangential dashpots and rolling resistance.
    fn test_models() -> Vec<(String, ContactModel)> {
        use crate::contact::{RollingModel, TangentialDamping, TangentialModel};
        let d = |name: &str| DampingModel::from_name(name, 0.3).unwrap();
        let t = |name: &str| TangentialModel::from_name(name).unwrap();
        let sds = RollingModel::Sds {
            k_roll: 3e4,
            gamma_roll: 0.5,
        };
        let mut v: Vec<(String, ContactModel)> = ["paper", "tsuji", "tsuji-particle-mass"]
            .map(|name| {
                (
                    name.to_string(),
                    ContactModel {
                        damping: d(name),
                        ..Default::default()
                    },
                )
            })
            .into();
        for (damping, tangential, td, rolling) in [
            (
                "tsuji",
                "mindlin",
                TangentialDamping::XGammat(0.7),
                RollingModel::None,
            ),
            (
                "paper",
                "mindlin",
                TangentialDamping::Tsuji(None),
                RollingModel::None,
            ),
            (
                "tsuji-particle-mass",
                "mindlin",
                TangentialDamping::Tsuji(Some(0.2)),
                RollingModel::None,
            ),
            (
                "tsuji",
                "mindlin_rescale",
                TangentialDamping::None,
                RollingModel::None,
            ),
            (
                "paper",
                "mindlin/force",
                TangentialDamping::None,
                RollingModel::None,
            ),
            (
                "tsuji",
                "mindlin_rescale/force",
                TangentialDamping::XGammat(1.0),
                RollingModel::None,
            ),
            (
                "paper",
                "mindlin",
                TangentialDamping::None,
                RollingModel::ConstantTorque,
            ),
            (
                "tsuji",
                "mindlin/force",
                TangentialDamping::Tsuji(None),
                RollingModel::ConstantTorque,
            ),
            (
                "tsuji",
                "frictionless",
                TangentialDamping::None,
                RollingModel::ConstantTorque,
            ),
            ("paper", "mindlin", TangentialDamping::None, sds),
            (
                "tsuji",
                "mindlin_rescale/force",
                TangentialDamping::Tsuji(None),
                sds,
            ),
            ("tsuji", "frictionless", TangentialDamping::None, sds),
            (
                "tsuji",
                "mindlin_deresiewicz",
                TangentialDamping::Tsuji(None),
                RollingModel::ConstantTorque,
            ),
            (
                "tsuji",
                "mindlin_deresiewicz",
                TangentialDamping::XGammat(1.0),
                RollingModel::None,
            ),
            (
                "paper",
                "mindlin_deresiewicz",
                TangentialDamping::None,
                RollingModel::None,
            ),
        ] {
            let model = ContactModel {
                damping: d(damping),
                tangential: t(tangential),
                tangential_damping: td,
                rolling,
                ..Default::default()
            };
            model.check().unwrap();
            v.push((format!("{damping} {tangential} {td:?} {rolling:?}"), model));
        }
        v
    }

    /// `h` with rolling displacements of up to 1 um where `model` keeps them (SDS), or
    /// Mindlin–Deresiewicz load reversals of up to 1 uN: live where the tangential history is,
    /// so that released ones are forgotten too.
    fn with_rolls(h: &HistoryColumns, model: &ContactModel) -> HistoryColumns {
        let mut h = h.clone();
        if matches!(model.rolling, crate::contact::RollingModel::Sds { .. })
            || model.tangential.history().is_some_and(|t| t.micro_slip)
        {
            h.keep_roll(true);
            for k in 0..h.len() {
                let mut e = h.get(k);
                if e.k_t != 0.0 {
                    let a = k as f64;
                    e.roll = Vec3::new(a.sin(), a.cos(), (1.7 * a).sin()) * 1e-6;
                }
                h.set(k, e);
            }
        }
        h
    }

    /// `n` contact histories: 70% live (a tangential displacement of up to 5 um and a
    /// stiffness of 1e5..1.1e6 N/m), the rest empty.
    fn random_histories(rng: &mut rand_xoshiro::Xoshiro256PlusPlus, n: usize) -> HistoryColumns {
        let mut h = HistoryColumns::default();
        for _ in 0..n {
            h.push(if rng.random::<f64>() < 0.7 {
                History {
                    xi: Vec3::new(
                        (rng.random::<f64>() - 0.5) * 1e-5,
                        (rng.random::<f64>() - 0.5) * 1e-5,
                        (rng.random::<f64>() - 0.5) * 1e-5,
                    ),
                    k_t: 1e5 + 1e6 * rng.random::<f64>(),
                    ..Default::default()
                }
            } else {
                History::default()
            });
        }
        h
    }

    /// The scalar reference over `len` contacts from the histories `hist0`, one contact at a
    /// time by `law(k, history, energies)`: the results, the histories after, and each
    /// chunk's (slip, stiffening) totals. Checks that some contacts touch and some do not.
    fn reference_pass(
        len: usize,
        hist0: &HistoryColumns,
        mut law: impl FnMut(usize, &mut History, &mut [f64; 2]) -> ContactForce,
    ) -> (Vec<ContactForce>, HistoryColumns, Vec<[f64; 2]>) {
        let mut want = Vec::new();
        let mut want_hist = hist0.clone();
        let mut sums = vec![EnergySums::default(); len.div_ceil(CONTACT_CHUNK)];
        for k in 0..len {
            let mut acc = [0.0; 2];
            let mut h = want_hist.get(k);
            want.push(law(k, &mut h, &mut acc));
            want_hist.set(k, h);
            sums[k / CONTACT_CHUNK].add(k, acc);
        }
        let touching = want.iter().filter(|c| c.stiffness > 0.0).count();
        assert!(touching > 20 && touching < len, "{touching} of {len}");
        (want, want_hist, sums.iter().map(|s| s.total()).collect())
    }

    /// The known-zero flags never leave stale outputs: listed pairs apart write zeros once;
    /// results put back by hand, or a pair that touched, are rewritten when they part again;
    /// a law without a dashpot zeroes dashpot forces put back by hand, then leaves them.
    #[test]
    fn blocks_that_stay_apart_keep_exact_zero_outputs() {
        let al = Material::paper_aluminium();
        let mut ps = ParticleSet::new();
        let n = 40;
        for s in 0..n {
            ps.add_sphere(Vec3::new(0.01 * s as f64, 0.0, 0.0), 0.004, &al, 0)
                .unwrap();
        }
        let pi: Vec<u32> = (0..n as u32 - 1).collect();
        let pj: Vec<u32> = (1..n as u32).collect();
        let model = ContactModel::default();
        let mut tables = PropTables::default();
        tables.refresh(std::slice::from_ref(&al), &[], None);
        for path in SimdPath::all_supported() {
            let mut hist = HistoryColumns::default();
            for _ in 0..pi.len() {
                hist.push(History::default());
            }
            let mut out = ForceColumns::default();
            let mut partials = Vec::new();
            let mut pass = |ps: &ParticleSet, out: &mut ForceColumns, hist: &mut HistoryColumns| {
                Team::new(1).scope(|crew| {
                    pair_pass(
                        crew,
                        path,
                        &model,
                        &tables,
                        ps,
                        &pi,
                        &pj,
                        hist,
                        out,
                        &mut partials,
                        2.7e-5,
                        None,
                    )
                })
            };
            let all_zero = |out: &ForceColumns| out.iter().all(|c| c == ContactForce::default());
            pass(&ps, &mut out, &mut hist);
            assert!(all_zero(&out), "{path:?}: apart");
            let junk = ContactForce {
                force: Vec3::new(1.0, 2.0, 3.0),
                torque: [Vec3::new(4.0, 5.0, 6.0), Vec3::new(7.0, 8.0, 9.0)],
                stiffness: 10.0,
                damping: 11.0,
            };
            out.set_from(&vec![junk; pi.len()]);
            pass(&ps, &mut out, &mut hist);
            assert!(all_zero(&out), "{path:?}: after set_from");
            assert!(out.folded(), "{path:?}: one radius folds the results");
            // Folded, the second records kept the junk; unfolded again (one radius differs),
            // they must not be taken as known to be zero.
            let mut unlike = ps.clone();
            unlike.radius[n / 2] = 0.0041;
            pass(&unlike, &mut out, &mut hist);
            assert!(!out.folded(), "{path:?}: two radii do not fold");
            assert!(all_zero(&out), "{path:?}: unfolded after folded");
            // Every pair touches (overlap 1 mm), then all part again.
            let mut touching = ps.clone();
            for s in 0..n {
                touching.set_pos(s, Vec3::new(0.007 * s as f64, 0.0, 0.0));
            }
            pass(&touching, &mut out, &mut hist);
            assert!(out.iter().all(|c| c.stiffness > 0.0), "{path:?}: touching");
            for k in 0..pi.len() {
                hist.set(k, History::default());
            }
            pass(&ps, &mut out, &mut hist);
            assert!(all_zero(&out), "{path:?}: parted");
        }
    }

    /// Random pairs: touching, separated with a live history (released this step), sliding and
    /// sticking; the batched kernel on every supported path must give the reference law's bits,
    /// with radii of all sizes and with one radius (the kernel's constants, see `Alike`).
    #[test]
    fn batched_kernel_matches_the_scalar_law_bit_for_bit() {
        for alike in [false, true] {
            kernel_matches_the_scalar_law(alike);
        }
    }

    fn kernel_matches_the_scalar_law(alike: bool) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(42);
        let mut al = Material::paper_aluminium();
        al.rolling_friction = 0.05;
        let mut ps = ParticleSet::new();
        let n = 203;
        for _ in 0..n {
            let p = Vec3::new(
                rng.random::<f64>() * 0.02,
                rng.random::<f64>() * 0.02,
                rng.random::<f64>() * 0.02,
            );
            let r = if alike {
                0.004
            } else {
                0.003 + 0.002 * rng.random::<f64>()
            };
            let s = ps.add_sphere(p, r, &al, 0).unwrap();
            let mut r = || rng.random::<f64>() - 0.5;
            ps.set_vel(s, Vec3::new(r(), r(), r()));
            ps.set_omega(s, Vec3::new(100.0 * r(), 100.0 * r(), 100.0 * r()));
        }
        // SAFETY: the columns of `ps`, which has n spheres.
        let constants = unsafe {
            Alike::of(
                &SphereCols::of(&ps),
                SimdPath::Scalar,
                &LawCtx::of(&ContactModel::default(), 0.0),
            )
        };
        assert!(
            constants.is_some() == alike,
            "the kernel's constants where one radius"
        );
        let (mut pi, mut pj) = (Vec::new(), Vec::new());
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                let d = (ps.pos(j as usize) - ps.pos(i as usize)).norm();
                if d < 1.1 * (ps.radius[i as usize] + ps.radius[j as usize]) {
                    pi.push(i);
                    pj.push(j);
                }
            }
        }
        let hist0 = random_histories(&mut rng, pi.len());
        let dt = 2.7e-5;
        for (damping, model) in test_models() {
            let hist0 = with_rolls(&hist0, &model);
            let mut tables = PropTables::default();
            tables.refresh(
                std::slice::from_ref(&al),
                &[],
                model.damping.contact_dashpot().map(|d| d.beta),
            );
            let props = PairProps::between(&al, &al);
            // The reference, pair by pair.
            let (want, want_hist, want_acc) = reference_pass(pi.len(), &hist0, |k, h, acc| {
                let (i, j) = (pi[k] as usize, pj[k] as usize);
                pair_force_reference(&model, &props, &ps, i, j, h, dt, acc)
            });
            // Each path with and without the hints of `prefetch_list` (which only lists of
            // RING_MIN_PAIRS or more get by themselves).
            let runs = SimdPath::all_supported()
                .into_iter()
                .flat_map(|p| [(p, false), (p, true)]);
            for (path, prefetch) in runs {
                let mut hist = hist0.clone();
                let mut out = ForceColumns::default();
                let mut partials = Vec::new();
                let marks: Vec<AtomicU8> = (0..n).map(|_| AtomicU8::new(0)).collect();
                PREFETCH_ALWAYS.store(prefetch, Ordering::Relaxed);
                assert!(
                    pi.len() > PREFETCH_PAIRS_ALONE + 8,
                    "a list the hints reach into"
                );
                Team::new(1).scope(|crew| {
                    pair_pass(
                        crew,
                        path,
                        &model,
                        &tables,
                        &ps,
                        &pi,
                        &pj,
                        &mut hist,
                        &mut out,
                        &mut partials,
                        dt,
                        Some(&marks),
                    )
                });
                let mut want_marks = vec![0u8; n];
                for (k, w) in want.iter().enumerate() {
                    if w.stiffness > 0.0 {
                        want_marks[pi[k] as usize] = 1;
                        want_marks[pj[k] as usize] = 1;
                    }
                }
                let folds = alike && model.rolling == crate::contact::RollingModel::None;
                assert!(out.folded() == folds, "{damping}, {path:?}: folding");
                let got_marks: Vec<u8> = marks.iter().map(|m| m.load(Ordering::Relaxed)).collect();
                assert!(
                    got_marks == want_marks,
                    "{damping}, {path:?}: touch marks differ"
                );
                for (k, w) in want.iter().enumerate() {
                    let got = out.get(k);
                    let same = |a: Vec3, b: Vec3| {
                        a.x.to_bits() == b.x.to_bits()
                            && a.y.to_bits() == b.y.to_bits()
                            && a.z.to_bits() == b.z.to_bits()
                    };
                    assert!(
                        same(got.force, w.force)
                            && same(got.torque[0], w.torque[0])
                            && same(got.torque[1], w.torque[1])
                            && got.stiffness.to_bits() == w.stiffness.to_bits()
                            && got.damping.to_bits() == w.damping.to_bits(),
                        "{damping}, {path:?} (hints {prefetch}), pair {k}: {got:?} vs {w:?}"
                    );
                }
                assert!(hist == want_hist, "{damping}, {path:?}: histories differ");
                assert!(partials == want_acc, "{damping}, {path:?}: energies differ");
            }
            PREFETCH_ALWAYS.store(false, Ordering::Relaxed);
        }
    }

    /// Random spheres near five walls (a floor, a tilted wall, a moving one, one switched off,
    /// a rigid one), of two materials, with live, released and empty histories: the batched
    /// sphere–wall kernel on every supported path must give the scalar law's bits, with one
    /// material (the uniform path) and with two.
    #[test]
    fn batched_wall_kernel_matches_the_scalar_law_bit_for_bit() {
        use crate::walls::{Wall, WallMaterial};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut mats = [Material::paper_aluminium(), Material::paper_steel()];
        mats[0].rolling_friction = 0.05;
        mats[1].rolling_friction = 0.02;
        // One material and walls alike: the uniform path; then a rigid wall; then two materials.
        for (nmat, rigid_wall) in [(1usize, false), (1, true), (2, true)] {
            let mut walls = WallSet::default();
            walls.add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
            walls.add(
                Wall::new(
                    "tilted",
                    Vec3::new(0.02, 0.0, 0.0),
                    Vec3::new(-1.0, 0.2, 0.1),
                )
                .unwrap(),
            );
            let mut moving = Wall::new("moving", Vec3::new(0.0, 0.02, 0.0), -Vec3::Y).unwrap();
            moving.velocity = Vec3::new(0.01, -0.3, 0.02);
            // With two materials, a wall of the second material with a pair override
            // (`[[pairs]]` friction and beta) for the spheres of the first.
            let mut pairs = Vec::new();
            if nmat == 2 {
                moving.material = WallMaterial::Material(1);
                pairs.push(crate::material::PairOverride {
                    materials: [0, 1],
                    friction: Some(0.4),
                    beta: Some(0.25),
                });
            }
            walls.add(moving);
            let mut off = Wall::new("off", Vec3::new(0.0, 0.0, 0.0), Vec3::X).unwrap();
            off.active = false;
            walls.add(off);
            let mut rigid = Wall::new("rigid", Vec3::new(0.0, 0.0, 0.02), -Vec3::Z).unwrap();
            rigid.material = WallMaterial::Rigid;
            if rigid_wall {
                walls.add(rigid);
            }
            let mut ps = ParticleSet::new();
            let n = 157;
            for _ in 0..n {
                let p = Vec3::new(
                    rng.random::<f64>() * 0.02,
                    rng.random::<f64>() * 0.02,
                    rng.random::<f64>() * 0.02,
                );
                let m = rng.random_range(0..nmat);
                let s = ps
                    .add_sphere(p, 0.003 + 0.002 * rng.random::<f64>(), &mats[m], m as u16)
                    .unwrap();
                let mut r = || rng.random::<f64>() - 0.5;
                ps.set_vel(s, Vec3::new(r(), r(), r()));
                ps.set_omega(s, Vec3::new(100.0 * r(), 100.0 * r(), 100.0 * r()));
            }
            let (mut wp, mut ww) = (Vec::new(), Vec::new());
            for i in 0..n {
                for (w, wall) in walls.walls.iter().enumerate() {
                    if wall.distance(ps.pos(i)) < 1.2 * ps.radius[i] {
                        wp.push(i as u32);
                        ww.push(w as u32);
                    }
                }
            }
            let hist0 = random_histories(&mut rng, wp.len());
            let dt = 2.7e-5;
            let mut tables = PropTables::default();
            for (damping, model) in test_models() {
                tables.refresh(
                    &mats[..nmat],
                    &pairs,
                    model.damping.contact_dashpot().map(|d| d.beta),
                );
                let hist0 = with_rolls(&hist0, &model);
                let (want, want_hist, want_acc) = reference_pass(wp.len(), &hist0, |k, h, acc| {
                    let (i, w) = (wp[k] as usize, ww[k] as usize);
                    wall_force_reference(&model, &tables, &ps, &walls, i, w, h, dt, acc)
                });
                // Each path with and without the hints for the spheres' lines ahead.
                assert!(
                    wp.len() > PREFETCH_WALL_PAIRS + 8,
                    "a list the hints reach into: {}",
                    wp.len()
                );
                let runs = SimdPath::all_supported()
                    .into_iter()
                    .flat_map(|p| [(p, false), (p, true)]);
                for (path, hints) in runs {
                    let mut hist = hist0.clone();
                    let mut out = ForceColumns::default();
                    let mut scratch = WallColumns::default();
                    let mut partials = Vec::new();
                    Team::new(1).scope(|crew| {
                        wall_pass(
                            crew,
                            path,
                            &model,
                            &tables,
                            &ps,
                            &walls,
                            &wp,
                            &ww,
                            &mut hist,
                            &mut out,
                            &mut scratch,
                            &mut partials,
                            dt,
                            hints,
                        )
                    });
                    let bits = |c: &ContactForce| {
                        let v = |a: Vec3| [a.x.to_bits(), a.y.to_bits(), a.z.to_bits()];
                        (
                            v(c.force),
                            v(c.torque[0]),
                            v(c.torque[1]),
                            c.stiffness.to_bits(),
                            c.damping.to_bits(),
                        )
                    };
                    for (k, w) in want.iter().enumerate() {
                        assert!(
                            bits(&out.get(k)) == bits(w),
                            "{nmat} materials, rigid wall {rigid_wall}, {damping}, {path:?}, entry {k}: {:?} vs {w:?}",
                            out.get(k)
                        );
                    }
                    assert!(
                        hist == want_hist,
                        "{nmat} materials, rigid wall {rigid_wall}, {damping}, {path:?}: histories differ"
                    );
                    assert!(
                        partials == want_acc,
                        "{nmat} materials, rigid wall {rigid_wall}, {damping}, {path:?}: energies differ"
                    );
                }
            }
        }
    }
}
