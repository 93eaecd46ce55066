//! The stepping pipeline: one velocity-Verlet step over the particle store, walls and contacts.
//!
//! The pipeline owns only scratch space (per-contact force buffers, the particle-to-contact
//! index, the cell grid); it can be dropped and rebuilt at any time. A step is:
//!
//! 1. half kick and drift: v += F/m dt/2, omega += T/I dt/2, x += v dt;
//! 2. walls move by their velocity;
//! 3. the Verlet list is rebuilt if two spheres may have approached each other by the skin
//!    or a wall moved by half of it; the sphere–wall list alone if a sphere moved by half
//!    the skin (a sample falling as a whole keeps its pair list);
//! 4. contact forces, in parallel, one entry per contact (half list): no two threads write the
//!    same place, so there are no atomics or locks;
//! 5. each sphere gathers its contacts' forces in a fixed order, adds gravity and damping, and
//!    gets its second half kick; in a run of steps that nothing reads between
//!    (`Simulation::run`, `run_until`), it goes on with the next step's stage 1 while the
//!    sphere is in cache, which gives the same bits one pass and one barrier sooner. On one
//!    thread, stages 4 and 5 interleave by chunks: a chunk of spheres is gathered as soon as
//!    the kernel has passed the pairs of its last sphere (the half list is sorted by i); on a
//!    team, each thread does so in a share of the list and of the spheres of its own, as soon
//!    as the pairs of the others that read its spheres are done (see `schedule::Shares`).
//!
//! Every sum is taken in an order fixed by the data, never by the threads, so the state after
//! a step is bit-identical for any number of threads. Velocity-dependent forces (damping,
//! tangential increments) use the half-step velocity, as LAMMPS' `fix nve/sphere` does.

mod chunk_times;
mod forces;
mod gather;
mod integrate;
mod rebuild;
mod schedule;
mod simd;

pub use chunk_times::{ChunkClock, ChunkTime, ChunkTimes, ThreadTimes};
pub use forces::pair_force_reference;
pub use simd::{Pipelining, SimdPath};

use crate::contact::{ContactModel, ContactSet};
use crate::material::{Material, PairOverride, PairProps};
use crate::math::Vec3;
use crate::neighbor::CellGrid;
use crate::particles::ParticleSet;
use crate::team::{Crew, Parts};
use crate::walls::{WallMaterial, WallSet};
use serde::{Deserialize, Serialize};

/// Spheres per parallel task in per-particle loops (fixed: partial sums depend on it).
pub const PARTICLE_CHUNK: usize = 256;
/// Contacts per parallel task in per-contact loops (fixed: partial sums depend on it); also
/// the chunks within which the contact set may order its pairs its own way
/// ([`crate::contact::history::LIST_CHUNK`]).
pub const CONTACT_CHUNK: usize = crate::contact::history::LIST_CHUNK;

/// Parameters of the stepping that are not state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StepParams {
    /// Time step, s.
    pub dt: f64,
    /// Gravitational acceleration, m/s^2.
    pub gravity: Vec3,
    /// Contact law.
    pub model: ContactModel,
    /// Verlet skin, m.
    pub skin: f64,
    /// Whether spheres are renumbered along a space-filling (Morton) curve at each neighbour
    /// rebuild, so neighbours sit close in memory. Slots change; `ParticleSet::id` does not.
    /// A speed setting, not state: it is not stored in sample files and is on after a load.
    #[serde(skip, default = "default_reorder")]
    pub reorder: bool,
    /// Overrides of the mixed properties of pairs of materials (a scenario's `[[pairs]]`;
    /// default none).
    #[serde(default, with = "crate::format::since_v3")]
    pub pairs: Vec<PairOverride>,
    /// Cundall's local damping of a preparation (None: off, as in every drop). A protocol
    /// setting, not state: it is not stored in sample or checkpoint files; the preparation sets
    /// it when it starts or resumes and clears it when it ends.
    #[serde(skip)]
    pub local_damping: Option<crate::contact::LocalDamping>,
}

fn default_reorder() -> bool {
    true
}

/// Energy bookkeeping accumulated by the steps (observers read it; it never feeds back).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Energy taken by damping (particle and contact dashpots), J.
    pub damping: f64,
    /// Energy taken by friction slip, J.
    pub friction: f64,
    /// Work done on the spheres by moving walls, J.
    pub wall_work: f64,
    /// Energy the tangential springs gained because their stiffness follows the contact
    /// radius (simplified Mindlin is not conservative), J; a source term of the balance.
    pub stiffening: f64,
    /// Energy taken by tangential dashpots, J.
    #[serde(default, with = "crate::format::since_v2")]
    pub tangential_damping: f64,
    /// Energy taken by rolling resistance, J.
    #[serde(default, with = "crate::format::since_v2")]
    pub rolling: f64,
}

/// Force of one contact, as computed in the per-contact pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactForce {
    /// Force on the first body (sphere i), N.
    pub force: Vec3,
    /// Torques on sphere i and on sphere j (j unused for walls), N m.
    pub torque: [Vec3; 2],
    /// Normal stiffness, N/m (0 when not touching).
    pub stiffness: f64,
    /// Normal force of a contact dashpot, N (0 without one).
    pub damping: f64,
}

/// Pair property tables: sphere pairs as columns (e_star, friction, kt_over_kn, 2 beta of the
/// contact dashpot; row a * n + b) for the batched kernel, and sphere–wall pairs. Rebuilt only
/// when the materials, the pair overrides or the dashpot's beta change.
#[derive(Clone, Debug, Default)]
pub(crate) struct PropTables {
    n: usize,
    materials: Vec<Material>,
    pairs: Vec<PairOverride>,
    beta: Option<f64>,
    e_star: Vec<f64>,
    friction: Vec<f64>,
    kt_over_kn: Vec<f64>,
    rolling_friction: Vec<f64>,
    two_beta: Vec<f64>,
    walls: Vec<Vec<PairProps>>,
    /// Sphere–wall pairs as columns for the batched kernel: row a * (2 + n) +
    /// [`PropTables::wall_row`].
    wall_e_star: Vec<f64>,
    wall_friction: Vec<f64>,
    wall_kt_over_kn: Vec<f64>,
    wall_rolling_friction: Vec<f64>,
    wall_two_beta: Vec<f64>,
}

impl PropTables {
    /// Rebuilds the tables for `materials`, the pair overrides `pairs` and the contact
    /// dashpot's beta (None without a dashpot), if any of them changed.
    fn refresh(&mut self, materials: &[Material], pairs: &[PairOverride], beta: Option<f64>) {
        if self.n == materials.len()
            && self.materials == materials
            && self.pairs == pairs
            && self.beta == beta
        {
            return;
        }
        self.n = materials.len();
        self.materials = materials.to_vec();
        self.pairs = pairs.to_vec();
        self.beta = beta;
        for c in [
            &mut self.e_star,
            &mut self.friction,
            &mut self.kt_over_kn,
            &mut self.rolling_friction,
            &mut self.two_beta,
            &mut self.wall_e_star,
            &mut self.wall_friction,
            &mut self.wall_kt_over_kn,
            &mut self.wall_rolling_friction,
            &mut self.wall_two_beta,
        ] {
            c.clear();
        }
        self.walls.clear();
        let overridden = |a: usize, b: usize, p: PairProps| {
            pairs
                .iter()
                .filter(|o| o.is_for(a as u16, b as u16))
                .fold(p, |p, o| o.apply(p))
        };
        // The dashpot's 2 beta as the kernel has always formed it (2.0 * beta), so that a
        // table without overrides gives the bits of the one-beta law.
        let two_beta = |p: &PairProps| match beta {
            Some(b) => 2.0 * p.beta.unwrap_or(b),
            None => 0.0,
        };
        for (ia, a) in materials.iter().enumerate() {
            for (ib, b) in materials.iter().enumerate() {
                let p = overridden(ia, ib, PairProps::between(a, b));
                self.e_star.push(p.e_star);
                self.friction.push(p.friction);
                self.kt_over_kn.push(p.kt_over_kn);
                self.rolling_friction.push(p.rolling_friction);
                self.two_beta.push(two_beta(&p));
            }
            let mut w = vec![
                PairProps::between(a, a),
                PairProps::against_rigid(a, a.friction),
            ];
            for (ib, b) in materials.iter().enumerate() {
                w.push(overridden(ia, ib, PairProps::between(a, b)));
            }
            for p in &w {
                self.wall_e_star.push(p.e_star);
                self.wall_friction.push(p.friction);
                self.wall_kt_over_kn.push(p.kt_over_kn);
                self.wall_rolling_friction.push(p.rolling_friction);
                self.wall_two_beta.push(two_beta(p));
            }
            self.walls.push(w);
        }
    }
    /// Row of a wall material in each material's wall rows (of which there are 2 + n).
    #[inline(always)]
    fn wall_row(m: WallMaterial) -> usize {
        match m {
            WallMaterial::SameAsParticle => 0,
            WallMaterial::Rigid => 1,
            WallMaterial::Material(k) => 2 + k as usize,
        }
    }
    /// Wall rows per sphere material: the sphere's own, rigid, then each material's.
    #[inline(always)]
    fn wall_stride(&self) -> usize {
        2 + self.n
    }
    #[cfg(test)]
    fn wall(&self, a: u16, m: WallMaterial) -> &PairProps {
        &self.walls[a as usize][Self::wall_row(m)]
    }
}

impl Serialize for ForceColumns {
    /// As a list of [`ContactForce`], the layout checkpoint files have always had.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.len()))?;
        for cf in self.iter() {
            seq.serialize_element(&cf)?;
        }
        seq.end()
    }
}

/// One contact's results as one of its bodies sees them, laid out for the gather (one
/// aligned 64-byte load): force on the body (x, y, z), N; torque on it (x, y, z), N m; the
/// normal stiffness, N/m (0 when not touching); and 1 where the stiffness is above 0, else 0
/// (summed, it counts a sphere's touching contacts exactly).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub(super) struct Record(pub [f64; 8]);

/// The f64s of a [`Record`]: the per-sphere index names records by their first f64.
const REC_F64: usize = std::mem::size_of::<Record>() / std::mem::size_of::<f64>();

/// The most sphere–sphere pairs a contact list may hold (268,435,455): the per-sphere index
/// names each pair's two records by their first f64 in a u32 (see [`Pipeline`]'s `adj`), so
/// `2 REC_F64` entries per pair must stay below `u32::MAX`. At about 3.4 listed pairs per
/// sphere of a dense pile that is some 79 million spheres, about 100 GB of state.
pub const MAX_PAIRS: usize = (u32::MAX as usize - 1) / (2 * REC_F64);
const _: () = assert!(2 * MAX_PAIRS * REC_F64 < u32::MAX as usize);
const _: () = assert!(2 * (MAX_PAIRS + 1) * REC_F64 >= u32::MAX as usize);

/// The most sphere–wall pairs a contact list may hold: the index names them in a u32.
pub const MAX_WALL_PAIRS: usize = u32::MAX as usize - 1;

/// Per-contact results of the last evaluation, in list order. [`ForceColumns::get`] gives
/// one contact's [`ContactForce`].
///
/// Each contact has two records (`Record`): first as sphere i sees it (force on i, torque on i),
/// then, `n` records on, as sphere j sees it (force on j, which is the negated force on i;
/// torque on j), so that the gather sums both roles through one index with one loop.
/// Negation is exact, and f + (-F) is f - F bit for bit. (A wall, the second body of its
/// pairs, has no second record written: its are left zero.)
///
/// Where every sphere has the same radius (`folded`), both bodies' lever arms are the same
/// bits, so the second record would be the first with its force negated: the kernel then
/// writes only the first, and the gather negates the force of a second body's entry as it
/// adds it. That halves the records written and read per step.
#[derive(Clone, Debug, Default)]
pub struct ForceColumns {
    /// 2 n records: as the first body sees each contact, then as the second does (the second
    /// n unused while `folded`).
    rec: Vec<Record>,
    /// Whether the second records are left unwritten, the second body's result being the
    /// first's with the force negated.
    folded: bool,
    /// Normal force of a contact dashpot, N (n entries).
    damping: Vec<f64>,
    /// Whether every dashpot force is known to be zero (a law without a dashpot then leaves
    /// the column as it is instead of writing its zeros each step).
    damping_zero: bool,
    /// 1 where every output of the contact at that position is known to be
    /// zero (written so by the kernel): a block of pairs that stays apart then writes nothing.
    /// Cleared whenever anything else writes the results.
    zero: Vec<u8>,
    /// Force of the tangential dashpot on the first body (x, y, z), N, then its torque arms on
    /// the two bodies, l_i n x f and l_j n x f (x, y, z each), N m: n each, or empty without a
    /// tangential dashpot. Its work is taken with the end-of-step velocities from these (the
    /// kernel knows the arms; the end-of-step pass then needs no geometry).
    tdamp: [Vec<f64>; 9],
    /// Rolling resistance torque on the first body (x, y, z; n each, or empty), N m.
    roll: [Vec<f64>; 3],
    /// Unit normal of each sphere pair from the first sphere to the second (x, y, z; n
    /// each), where a contact dashpot acts, else empty (and always for the walls): the
    /// kernel's, whose positions are those at the end of the step, so the dashpots' power
    /// needs neither the positions nor a square root.
    dnorm: [Vec<f64>; 3],
    /// Where each contact's records are: contact k's first at `slot[k]`, its second at
    /// `n + slot[k]`; empty where they are at k and n + k. The other columns are at k. (The
    /// kernel runs the list in the contact set's order, which within each chunk of the list
    /// puts the pairs that touched at the last build first; the records stay in (i, j) order,
    /// where the gather reads each sphere's as one run. See `ContactSet::pair_ranks`.)
    slot: Vec<u32>,
    /// The gather's working copy of the records, on one thread (see [`RecordRing`]).
    ring: RingRecords,
    /// Whether the last evaluation left the records themselves as they were, the gather
    /// having read the ring (see `ContactJob::leave_records`): only in a step that the next
    /// one follows straight away, which writes them again, so no reader sees them so.
    left: bool,
}

/// Whether the kernel, on one thread, also writes the sphere pairs' records into a ring that
/// the gather reads, the records themselves then being stored past the caches by the last step
/// of a run only (the others leave them: see `ContactJob::leave_records`). In a large pile
/// the records (64 bytes a pair) are written and read back each step from a region larger
/// than the caches near the core; the ring reuses a few hundred kilobytes of slots instead,
/// each sphere's records read back while still there (a pair whose second sphere is gathered
/// long after its first gets a slot of its own). The same bits either way: only where the
/// gather reads changes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RecordRing {
    /// The ring where the list has at least [`RING_MIN_PAIRS`] pairs.
    #[default]
    Auto,
    /// The ring for any list.
    On,
    /// Never the ring.
    Off,
}

/// Whether the sphere-pair kernel asks for the list's lines ahead of it (`_mm_prefetch` of the
/// history columns', the pair list's and one second sphere's lines: see `forces::prefetch_list`),
/// and the sphere–wall kernel for its spheres' lines (`forces::PREFETCH_WALL_PAIRS`). Hints
/// only: the same bits either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ListHints {
    /// The hints where the list has at least [`RING_MIN_PAIRS`] pairs (a list whose streams
    /// outgrow the caches near the core; a shorter one's stay in them from step to step, and
    /// the hints only add instructions: about 20 per particle-step on the 6000 pile, 3.8%,
    /// under callgrind).
    #[default]
    Auto,
    /// The hints on any list.
    On,
    /// Never the hints.
    Off,
}

impl ListHints {
    /// Whether a list of `pairs` pairs takes the hints.
    pub(super) fn wants(self, pairs: usize) -> bool {
        match self {
            ListHints::Auto => pairs >= RING_MIN_PAIRS,
            ListHints::On => true,
            ListHints::Off => false,
        }
    }
}

/// The shortest pair list for which [`RecordRing::Auto`] takes the ring: 4 MiB of records.
pub const RING_MIN_PAIRS: usize = 1 << 16;

/// The ring's slots reused in turn, 512 KiB of records (see `Pipeline::build_ring`).
const RING_SLOTS: usize = 1 << 13;

impl RecordRing {
    /// Whether a list of `pairs` pairs takes the ring.
    fn wants(self, pairs: usize) -> bool {
        match self {
            RecordRing::Auto => pairs >= RING_MIN_PAIRS,
            RecordRing::On => pairs > 0,
            RecordRing::Off => false,
        }
    }
}

/// The records' ring (see [`RecordRing`]): where each list position's records go in it, and
/// its slots.
#[derive(Clone, Debug, Default)]
struct RingRecords {
    /// Ring slot of each list position (see `Pipeline::build_ring`); empty where none is built.
    slot: Vec<u32>,
    /// 2 `len` records: as the first body sees each contact, then as the second does (only
    /// the first `len` while folded).
    rec: Vec<Record>,
    /// Number of slots.
    len: usize,
    /// Whether the kernel writes the ring in this pass.
    on: bool,
}

/// Where the kernels write (see [`ForceColumns::outputs_mut`]); a null pointer for a column
/// the law does not have.
#[derive(Clone, Copy)]
pub(crate) struct Outputs {
    rec: *mut f64,
    /// The records' slots (see [`ForceColumns`]); null where contact k's are at k.
    slot: *const u32,
    /// The ring, its slot per list position, and its number of slots (see `RingRecords`);
    /// null where the kernel writes no ring.
    ring: *mut f64,
    ring_slot: *const u32,
    ring_len: usize,
    damping: *mut f64,
    tdamp: [*mut f64; 9],
    roll: [*mut f64; 3],
    dnorm: [*mut f64; 3],
}

impl PartialEq for ForceColumns {
    /// The same results (the kernel's scratch is not compared).
    fn eq(&self, o: &Self) -> bool {
        self.len() == o.len() && self.iter().eq(o.iter())
    }
}

impl ForceColumns {
    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.damping.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.damping.is_empty()
    }
    /// Whether the last evaluation folded the results (see the type's comment).
    pub fn folded(&self) -> bool {
        self.folded
    }
    /// Where contact `k`'s first record is (see `slot`).
    #[inline]
    fn at(&self, k: usize) -> usize {
        debug_assert!(
            !self.left,
            "the records were left by a step that another followed"
        );
        self.at_unread(k)
    }
    /// [`ForceColumns::at`] for the engine's own writes and moves of the records, which may
    /// have been left.
    #[inline]
    fn at_unread(&self, k: usize) -> usize {
        if self.slot.is_empty() {
            k
        } else {
            self.slot[k] as usize
        }
    }
    /// Contact `k`'s normal stiffness, N/m (0 when not touching).
    #[inline]
    pub fn stiffness(&self, k: usize) -> f64 {
        self.rec[self.at(k)].0[6]
    }
    /// Contact `k`'s dashpot force, N (0 without one).
    #[inline]
    pub fn damping(&self, k: usize) -> f64 {
        self.damping[k]
    }
    /// Contact `k`'s unit normal, from its first sphere to its second, as the kernel found it
    /// for the contact dashpot (zero without a dashpot, for a pair apart, and for the walls).
    #[inline]
    pub fn dashpot_normal(&self, k: usize) -> Vec3 {
        match &self.dnorm {
            [x, y, z] if x.len() == self.len() => Vec3::new(x[k], y[k], z[k]),
            _ => Vec3::ZERO,
        }
    }
    /// Contact `k`'s tangential dashpot force on its first body, N (zero without one).
    #[inline]
    pub fn tangential_damping(&self, k: usize) -> Vec3 {
        match &self.tdamp {
            [x, y, z, ..] if x.len() == self.len() => Vec3::new(x[k], y[k], z[k]),
            _ => Vec3::ZERO,
        }
    }
    /// Contact `k`'s tangential dashpot torques on its first and on its second body, N m
    /// (zero without one).
    #[inline]
    pub fn tangential_damping_torques(&self, k: usize) -> [Vec3; 2] {
        match &self.tdamp {
            [_, _, _, ax, ay, az, bx, by, bz] if ax.len() == self.len() => [
                Vec3::new(ax[k], ay[k], az[k]),
                Vec3::new(bx[k], by[k], bz[k]),
            ],
            _ => [Vec3::ZERO; 2],
        }
    }
    /// Contact `k`'s rolling resistance torque on its first body, N m (zero without one).
    #[inline]
    pub fn rolling_torque(&self, k: usize) -> Vec3 {
        match &self.roll {
            [x, y, z] if x.len() == self.len() => Vec3::new(x[k], y[k], z[k]),
            _ => Vec3::ZERO,
        }
    }
    /// The force of contact `k` on its first body, N.
    #[inline]
    pub fn force(&self, k: usize) -> Vec3 {
        let r = &self.rec[self.at(k)].0;
        Vec3::new(r[0], r[1], r[2])
    }
    /// Contact `k`'s result.
    #[inline]
    pub fn get(&self, k: usize) -> ContactForce {
        let t = |r: &Record| Vec3::new(r.0[3], r.0[4], r.0[5]);
        let a = self.at(k);
        ContactForce {
            force: self.force(k),
            torque: [
                t(&self.rec[a]),
                t(&self.rec[if self.folded { a } else { self.len() + a }]),
            ],
            stiffness: self.stiffness(k),
            damping: self.damping[k],
        }
    }
    /// Every contact's result, in list order.
    pub fn iter(&self) -> impl Iterator<Item = ContactForce> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }
    /// The results as a list (the layout of checkpoint files).
    pub fn to_vec(&self) -> Vec<ContactForce> {
        self.iter().collect()
    }
    /// Replaces the results by `v`.
    pub fn set_from(&mut self, v: &[ContactForce]) {
        self.resize(0);
        self.resize(v.len());
        self.folded = false;
        self.damping_zero = false;
        let n = v.len();
        if self.slot.len() != n {
            self.slot.clear();
        }
        self.ring.slot.clear();
        for (k, cf) in v.iter().enumerate() {
            let touching = if cf.stiffness > 0.0 { 1.0 } else { 0.0 };
            let (f, [ti, tj]) = (cf.force, cf.torque);
            let a = self.at_unread(k);
            self.rec[a] = Record([f.x, f.y, f.z, ti.x, ti.y, ti.z, cf.stiffness, touching]);
            self.rec[n + a] = Record([-f.x, -f.y, -f.z, tj.x, tj.y, tj.z, cf.stiffness, touching]);
            self.damping[k] = cf.damping;
        }
        self.left = false;
    }
    /// Puts contact k's records at `slot[k]` (empty: at k) from now on, moving those there
    /// are (the results stay the same; see the type's `slot`).
    fn set_layout(&mut self, slot: &[u32]) {
        if slot == &self.slot[..] {
            return;
        }
        // The kernel writes through the slots unchecked, each chunk of the list its own
        // records only.
        assert!(slot
            .iter()
            .enumerate()
            .all(|(k, &s)| s as usize / CONTACT_CHUNK == k / CONTACT_CHUNK
                && (s as usize) < slot.len()));
        let n = self.len();
        // Left records are written again by the next step before anyone reads them: there is
        // nothing to move.
        if self.rec.len() == 2 * n && (slot.is_empty() || slot.len() == n) && !self.left {
            let old = std::mem::take(&mut self.rec);
            self.rec.resize(2 * n, Record::default());
            for k in 0..n {
                let (from, to) = (
                    self.at_unread(k),
                    if slot.is_empty() { k } else { slot[k] as usize },
                );
                self.rec[to] = old[from];
                self.rec[n + to] = old[n + from];
            }
        }
        self.slot.clear();
        self.slot.extend_from_slice(slot);
        // The ring's slots were found from the old layout.
        self.ring.slot.clear();
        // The kernel's skipped blocks rely on their records being zero where it writes them.
        self.zero.fill(0);
    }
    fn resize(&mut self, n: usize) {
        if n == self.len() && self.zero.len() == n {
            return;
        }
        // Refilled, not kept: the second halves moved, and a wall's are never written.
        self.ring.slot.clear();
        self.rec.clear();
        self.rec.resize(2 * n, Record::default());
        self.damping.resize(n, 0.0);
        for c in self
            .tdamp
            .iter_mut()
            .chain(&mut self.roll)
            .chain(&mut self.dnorm)
        {
            c.clear();
        }
        // Nothing is known to be zero any more.
        self.zero.clear();
        self.zero.resize(n, 0);
    }
    /// Whether the kernel about to write the results leaves the second records unwritten
    /// (see the type's comment).
    fn fold(&mut self, folded: bool) {
        if self.folded && !folded {
            // The second records are stale: no block may be skipped as known to be zero.
            self.zero.fill(0);
        }
        self.folded = folded;
    }
    /// Where the kernels write for `model`: the records (2 n) as f64s, the dashpot forces (n),
    /// and the tangential dashpot forces and rolling torques (3 n each) where the law has them.
    /// Without a dashpot the dashpot forces are zero: they are set so once, and the pointer to
    /// them is null (the kernel writes none). The tangential and rolling columns exist only
    /// while the law has them (made anew, with nothing known to be zero, when it gets them).
    fn outputs_mut(&mut self, model: &ContactModel, pairs: bool) -> Outputs {
        let dashpot = model.damping.contact_dashpot().is_some();
        let damping = if dashpot {
            self.damping_zero = false;
            self.damping.as_mut_ptr()
        } else {
            if !self.damping_zero {
                self.damping.fill(0.0);
                self.damping_zero = true;
            }
            std::ptr::null_mut()
        };
        let n = self.len();
        fn columns<const C: usize>(
            cols: &mut [Vec<f64>; C],
            on: bool,
            zero: &mut [u8],
            n: usize,
        ) -> [*mut f64; C] {
            if !on {
                cols.iter_mut().for_each(Vec::clear);
                return [std::ptr::null_mut(); C];
            }
            if cols[0].len() != n {
                cols.iter_mut().for_each(|c| {
                    c.clear();
                    c.resize(n, 0.0);
                });
                zero.fill(0);
            }
            std::array::from_fn(|a| cols[a].as_mut_ptr())
        }
        let tdamp = columns(
            &mut self.tdamp,
            model.tangential_damping.is_some() && model.tangential.history().is_some(),
            &mut self.zero,
            n,
        );
        let roll = columns(
            &mut self.roll,
            model.rolling != crate::contact::RollingModel::None,
            &mut self.zero,
            n,
        );
        let dnorm = columns(&mut self.dnorm, dashpot && pairs, &mut self.zero, n);
        assert!(self.slot.is_empty() || self.slot.len() == n);
        let ring = &mut self.ring;
        // The kernel writes through the ring's slots unchecked: each below `len` (see
        // `Pipeline::build_ring`, which checks it), one per list position; `len` records, or
        // 2 `len` where the second records are written.
        let need = if self.folded { ring.len } else { 2 * ring.len };
        let ring_on = ring.on && ring.slot.len() == n;
        if ring_on && ring.rec.len() < need {
            ring.rec.resize(need, Record::default());
        }
        Outputs {
            rec: self.rec.as_mut_ptr() as *mut f64,
            slot: if self.slot.is_empty() {
                std::ptr::null()
            } else {
                self.slot.as_ptr()
            },
            ring: if ring_on {
                ring.rec.as_mut_ptr() as *mut f64
            } else {
                std::ptr::null_mut()
            },
            ring_slot: ring.slot.as_ptr(),
            ring_len: ring.len,
            damping,
            tdamp,
            roll,
            dnorm,
        }
    }
}

/// Scratch space of the stepping; holds no state that is not derivable from the sets.
#[derive(Clone, Debug, Default)]
pub struct Pipeline {
    grid: CellGrid,
    tables: PropTables,
    /// Per-contact forces of the last evaluation (same order as the contact set's pairs).
    pub pair_forces: ForceColumns,
    /// Per particle–wall contact forces of the last evaluation (the wall is the second body;
    /// its torque entry is zero).
    pub wall_forces: ForceColumns,
    /// For each sphere, the range of its entries in `adj`.
    adj_start: Vec<u32>,
    /// Each sphere's pairs in the order its sums take them: first those where it is j, as
    /// record `np + r` (r the pair's rank in (i, j) order, where its record is; the second
    /// record of the pair's, see [`ForceColumns`]), then those where it is i, as record `r`,
    /// each in (i, j) order (in which a sphere's pairs as j all come before its pairs as i).
    /// An entry is the record's number times [`REC_F64`]: its first f64.
    adj: Vec<u32>,
    /// `adj` with each entry naming the pair's slot in the records' ring instead (`s`, or
    /// `len + s` for the second record, `len` the ring's slots; see `build_ring`), times
    /// [`REC_F64`] as there.
    ring_adj: Vec<u32>,
    /// Whether `ring_adj` and the ring's slots are those of the present index.
    ring_valid: bool,
    /// The ring's number of slots, as `ring_adj` names them.
    ring_slots: usize,
    /// Whether the kernel, on one thread, also writes a ring of the records for the gather
    /// (see [`RecordRing`]; the same bits either way).
    pub record_ring: RecordRing,
    /// Whether the pair kernel asks for the list's lines ahead (see [`ListHints`]; the same
    /// bits either way).
    pub list_hints: ListHints,
    /// The ring's slots reused in turn; 0: 8192 (512 KiB). Fewer give more pairs slots of
    /// their own: for tests of the ring.
    pub ring_reuse: usize,
    /// Whether the last evaluation's gather read the ring.
    ring_read: bool,
    /// Of the ring's slots, those reused in turn (the others are pairs' own), as last built.
    ring_reused: usize,
    /// For each sphere, where its entries as i start in `adj` (those from `adj_start` up to
    /// here are its entries as j, each at least `np` records).
    adj_mid: Vec<u32>,
    /// Length of the pair list the index was built for.
    adj_pairs: usize,
    /// Whether nothing outside the engine can have changed the spheres' radii, masses and
    /// materials since the last evaluation (set by `Simulation`'s run loops between their
    /// steps; the next evaluation takes it back to false): it may then keep what it found of
    /// them.
    pub spheres_unchanged: bool,
    /// What the last evaluation found of the spheres' radii and masses (see `spheres_unchanged`).
    alike_memo: Option<forces::AlikeMemo>,
    /// With several materials, each listed pair's row of the property tables
    /// (material of i × materials + material of j), in list order.
    pair_rows: Vec<u32>,
    /// Whether `pair_rows` are those of the present list (the index's rebuild and
    /// `invalidate` take it back to false; so does a step that `spheres_unchanged` does not
    /// vouch for, since a sphere's material may have changed).
    pair_rows_ok: bool,
    /// For each chunk of spheres, the chunks of the list that the one-thread schedule runs
    /// before gathering it (see `schedule::gather_points`), for the present index.
    gather_points: Vec<u32>,
    /// For each chunk of spheres, the first chunk of the pair list that holds a pair of one
    /// of its spheres (as i or as j), and 1 + the last; (u32::MAX, 0) where none does.
    readers: Vec<(u32, u32)>,
    /// The first spheres of the pairs in (i, j) order (the list the index was built for,
    /// whose order the kernel's may differ from within chunks): the schedule's cuts.
    sorted_i: Vec<u32>,
    /// The team's shares' state, kept between steps (see `schedule::ShareBuffers`).
    share_bufs: schedule::ShareBuffers,
    /// Where the passes' chunks are timed (`bench --chunk-times`); none by default.
    pub(crate) chunk_clock: Option<Box<ChunkClock>>,
    /// For each sphere, the range of its particle–wall pairs (they are sorted by sphere).
    wall_start: Vec<u32>,
    /// Resultant of contact, wall and gravity forces per sphere (no damping), N.
    pub resultant: Vec<Vec3>,
    /// Particle–particle contacts per sphere in the last evaluation.
    pub contacts_pp: Vec<u16>,
    /// Particle–wall contacts per sphere in the last evaluation.
    pub contacts_pw: Vec<u16>,
    adj_valid: bool,
    /// Whether the index's list has i < j in every pair and is sorted by i: then a sphere's
    /// pairs all come before those of any later sphere as i (see `Pipeline::evaluate`).
    half_ordered: bool,
    /// Whether the gather records [`Pipeline::dt_stats`] (for an adaptive time step).
    pub track_dt: bool,
    partial_dt: Vec<[f64; 2]>,
    partial_a: Vec<[f64; 2]>,
    partial_b: Vec<[f64; 2]>,
    partial_p: Vec<f64>,
    /// Each chunk of the list's dashpot power in the last step, W (scratch of `dashpot_work`).
    dashpot_terms: Vec<f64>,
    /// The chunks' sums of [`Pipeline::tangential_rolling_work`], reused between steps.
    tr_terms: Vec<[f64; 2]>,
    /// Each sphere's velocity and spin at the end of the last step (x, y, z of each), m/s
    /// and rad/s, where the gather's fused drift went on past them (see `KickCtx::end`).
    end_vel: [Vec<f64>; 6],
    tmp_a: Vec<u32>,
    tmp_b: Vec<u32>,
    tmp_xi: crate::contact::HistoryColumns,
    tmp_pos: Vec<Vec3>,
    partial_drift: Vec<integrate::DriftStats>,
    /// The drift the last step's gather did for the step after it, if it did.
    pre_drift: Option<PreDrift>,
    /// Sphere positions at the last build of the sphere–wall list alone, m (read only with
    /// `wall_ref_valid` and not `wall_ref_same`; scratch: after a load the wall list is simply rebuilt once, which
    /// does not change the state, since a listed pair that does not touch adds nothing).
    wall_ref: crate::columns::Vec3Column,
    wall_ref_valid: bool,
    /// Whether `wall_ref` is the positions at the last full build (`pos_at_build`), bit for
    /// bit: both were taken at that build and the sphere–wall list has not been rebuilt alone
    /// since. The drift then reads those once, not a second column of the same values.
    wall_ref_same: bool,
    /// Spheres of touching pairs, marked by the pair kernel while `use_marks`.
    touched: forces::Marks,
    use_marks: bool,
    /// Touching sphere–sphere pairs in the last evaluation.
    touching_entries: usize,
    /// Builds of the sphere–wall list alone so far.
    pub wall_builds: u64,
    wall_scratch: forces::WallColumns,
    /// Instruction set of the batched kernels.
    pub simd: SimdPath,
    /// Whether the sphere-pair kernel is software-pipelined (same bits either way); None: as
    /// [`Pipelining::best_for`] the step's law.
    pub pipelining: Option<Pipelining>,
    /// Never let the touch marks skip work (they change only the work, never the bits: a
    /// test compares runs with and without them).
    pub no_touch_marks: bool,
    /// Never fold the sphere pairs' results (see [`ForceColumns`]): folding changes only the
    /// work, never the bits, and a test compares runs with and without it.
    pub no_folding: bool,
    /// Never reorder the pairs within the list's chunks at a rebuild (see `Pipeline::rebuild`):
    /// the order changes only the work, never the bits, and a test compares runs with and
    /// without it.
    pub no_partition: bool,
    /// Search neighbours on one grid sized by the largest sphere, never by size classes (the
    /// classes change only the work, never the list: a test compares runs with and without).
    pub one_grid: bool,
    /// The most sphere–sphere pairs a step accepts; 0: [`MAX_PAIRS`]. Lower only for tests of
    /// the error a longer list gives.
    pub pair_limit: usize,
}

/// A first half kick and drift done at the end of a step's gather for the step after it (the
/// caller takes that step straight away): what the drift measured, whether it had the
/// sphere–wall references, and its dt, s.
#[derive(Clone, Copy, Debug)]
struct PreDrift {
    stats: integrate::DriftStats,
    wall_ref_ok: bool,
    dt: f64,
}

/// What the observers read from the last force evaluation (contact forces, resultants and
/// contact counts): saved in checkpoints, because it cannot be re-evaluated bit-identically
/// (velocity-dependent forces were taken at the half-step velocities).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObservedForces {
    /// See [`Pipeline::pair_forces`].
    pub pair_forces: Vec<ContactForce>,
    /// See [`Pipeline::wall_forces`].
    pub wall_forces: Vec<ContactForce>,
    /// See [`Pipeline::resultant`].
    pub resultant: Vec<Vec3>,
    /// See [`Pipeline::contacts_pp`].
    pub contacts_pp: Vec<u16>,
    /// See [`Pipeline::contacts_pw`].
    pub contacts_pw: Vec<u16>,
}

/// The sets a step reads and advances (rapier-style: the data, apart from the pipeline that
/// steps it): the parameters and materials it reads, the spheres, walls, contacts and energy
/// ledger it advances.
pub struct Sets<'a> {
    /// Time step, gravity, contact law and skin.
    pub params: &'a StepParams,
    /// The materials, by index.
    pub materials: &'a [Material],
    /// The spheres.
    pub particles: &'a mut ParticleSet,
    /// The walls.
    pub walls: &'a mut WallSet,
    /// The contact lists and their histories.
    pub contacts: &'a mut ContactSet,
    /// The energy bookkeeping.
    pub ledger: &'a mut EnergyLedger,
}

impl Sets<'_> {
    /// The same sets, borrowed for a shorter while.
    pub fn reborrow(&mut self) -> Sets<'_> {
        Sets {
            params: self.params,
            materials: self.materials,
            particles: self.particles,
            walls: self.walls,
            contacts: self.contacts,
            ledger: self.ledger,
        }
    }
}

impl Pipeline {
    /// Largest (contact stiffness / sphere mass), 1/s², and largest squared sphere speed
    /// (half-step velocities), m²/s², of the last evaluation; zeros unless `track_dt` is set.
    pub fn dt_stats(&self) -> (f64, f64) {
        self.partial_dt
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a.max(p[0]), b.max(p[1])))
    }

    /// Where the last evaluation's gather read the ring of the records (see [`RecordRing`]):
    /// its number of slots reused in turn, and of slots of their own (the pairs whose second
    /// sphere is gathered long after their first); `None` where it read the records.
    pub fn record_ring_slots(&self) -> Option<(usize, usize)> {
        self.ring_read
            .then_some((self.ring_reused, self.ring_slots - self.ring_reused))
    }

    /// Marks the derived per-sphere index stale (after a load or a reordering).
    pub fn invalidate(&mut self) {
        self.adj_valid = false;
        self.ring_valid = false;
        self.pair_rows_ok = false;
    }

    /// A copy of what the observers read (see [`ObservedForces`]).
    pub fn observed(&self) -> ObservedForces {
        ObservedForces {
            pair_forces: self.pair_forces.to_vec(),
            wall_forces: self.wall_forces.to_vec(),
            resultant: self.resultant.clone(),
            contacts_pp: self.contacts_pp.clone(),
            contacts_pw: self.contacts_pw.clone(),
        }
    }

    /// Puts back what the observers read, as saved by [`Pipeline::observed`].
    pub fn restore_observed(&mut self, o: ObservedForces) {
        self.pair_forces.set_from(&o.pair_forces);
        self.wall_forces.set_from(&o.wall_forces);
        self.resultant = o.resultant;
        self.contacts_pp = o.contacts_pp;
        self.contacts_pw = o.contacts_pw;
    }

    /// Advances the state by one step. `forces_stale` asks for a force evaluation at the
    /// current state first (after the state was set or edited by hand).
    ///
    /// `go_on` says, from the walls' forces of this step, whether the caller takes the next
    /// step straight away with nothing read or changed in between (same dt included). The
    /// gather may then do that step's first half kick and drift while its spheres are in
    /// cache, which leaves the same bits one pass and one barrier sooner, but leaves the
    /// spheres' positions and velocities half a step ahead until the next `step` call. A
    /// caller that answers true must call `step` next.
    ///
    /// Fails where the contact list outgrows what the engine can index ([`MAX_PAIRS`]); the
    /// state is then left partway through the step (the spheres drifted, no forces) and is
    /// to be dropped: a run goes on from its last checkpoint with fewer spheres or a smaller
    /// skin.
    pub fn step(
        &mut self,
        crew: &Crew,
        mut sets: Sets<'_>,
        forces_stale: &mut bool,
        go_on: &dyn Fn(&WallSet) -> bool,
    ) -> crate::error::Result<()> {
        let pre = self.pre_drift.take();
        // Only an explicit request re-evaluates: a state read back from a file carries the
        // forces of its last step, and re-evaluating them would not be bit-identical.
        if *forces_stale {
            assert!(
                pre.is_none(),
                "the state changed between two steps taken as one run"
            );
            self.evaluate(crew, sets.reborrow(), 0.0, false, &|_| false)?;
            *forces_stale = false;
        }
        let Sets {
            params,
            particles,
            walls,
            contacts,
            ..
        } = sets.reborrow();
        let dt = params.dt;
        // 1. half kick and drift, tracking the largest displacement since the last build
        // (done by the last step's gather if it could).
        let n = particles.len();
        let path = self.path();
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        let (stats, wall_ref_ok) = if let Some(p) = pre {
            assert!(p.dt == dt, "dt changed between two steps taken as one run");
            (p.stats, p.wall_ref_ok)
        } else {
            let refs = self.drift_refs(n, &contacts.pos_at_build);
            let cols = integrate::Cols::of(particles);
            let (cols, refs) = (&cols, &refs);
            self.partial_drift.clear();
            self.partial_drift
                .resize(nchunks, integrate::DriftStats::EMPTY);
            let partial = Parts::new(&mut self.partial_drift);
            crew.for_each(nchunks, &|c| {
                let lo = c * PARTICLE_CHUNK;
                let hi = (lo + PARTICLE_CHUNK).min(n);
                // SAFETY: `c` is this job's own chunk of spheres; every column has n entries;
                // the path was checked against the CPU.
                unsafe {
                    partial.chunk(c, 1)[0] = integrate::drift(path, cols, refs, lo, hi, dt);
                }
            });
            (self.drift_total(), refs.walls.is_some())
        };
        // 2. walls move.
        for w in walls.walls.iter_mut() {
            w.point += w.velocity * dt;
        }
        // 3. rebuild if needed. The pair list stays valid while no two spheres moved towards
        // each other by more than the skin less twice the radius growth: bounded either by
        // twice the largest displacement or by the diagonal of the box of all displacements.
        // The second is what lets a sample falling as a whole keep its list; the sphere–wall
        // list, which sees absolute motion, is then rebuilt alone (a pass over the spheres).
        let half_skin = 0.5 * contacts.skin;
        let growth = contacts.radius_growth;
        let half_skin2 = half_skin * half_skin;
        let wall_moved = contacts.wall_at_build.len() != walls.len()
            || walls
                .walls
                .iter()
                .zip(&contacts.wall_at_build)
                .any(|(w, p)| (w.point - *p).norm2() > half_skin2);
        let pairs_valid = stats.max_d2.sqrt() + growth <= half_skin
            || 0.5 * stats.relative() + growth <= half_skin;
        if contacts.needs_rebuild
            || contacts.pos_at_build.len() != n
            || contacts.skin != params.skin
            || !pairs_valid
            || wall_moved
        {
            self.rebuild(Some(crew), params, particles, walls, contacts);
        } else if !wall_ref_ok || stats.max_wall_d2.sqrt() + growth > half_skin {
            self.rebuild_walls(particles, walls, contacts);
        }
        // 4-5. forces, gather, second half kick.
        self.evaluate(crew, sets, dt, true, go_on)
    }

    /// The positions the drift measures displacements from: those of the last full build,
    /// and of the last sphere–wall build where they are kept.
    fn drift_refs(&self, n: usize, pos_at_build: &crate::columns::Vec3Column) -> integrate::Refs {
        let col = |c: &crate::columns::Vec3Column| {
            (c.len() == n && c.is_consistent())
                .then(|| integrate::Build([c.x.as_ptr(), c.y.as_ptr(), c.z.as_ptr()]))
        };
        integrate::Refs {
            pairs: col(pos_at_build),
            walls: match (self.wall_ref_valid, self.wall_ref_same) {
                (true, true) => col(pos_at_build),
                (true, false) => col(&self.wall_ref),
                (false, _) => None,
            },
        }
    }

    /// The sphere–wall results summed into the walls' forces, in wall-pair order; then
    /// whether this step's gather also does the next step's drift (`go_on`, the caller's
    /// answer, and no adaptive dt, which changes after the step): its references if so. (The
    /// end-of-step velocities that a contact dashpot's, tangential dashpot's or rolling
    /// torque's work is taken with are then kept in columns of their own.)
    fn wall_totals(
        &self,
        walls: &mut WallSet,
        wall_w: &[u32],
        pos_at_build: &crate::columns::Vec3Column,
        n: usize,
        go_on: bool,
    ) -> Option<integrate::Refs> {
        for w in walls.walls.iter_mut() {
            w.force = Vec3::ZERO;
        }
        // Each wall's sum in list order, kept in registers through a run of pairs with the
        // same wall (in a drop nearly all are the floor's) rather than stored and loaded back
        // for every pair: the same additions in the same order.
        let mut run: Option<(u32, Vec3)> = None;
        for (k, &w) in wall_w.iter().enumerate() {
            let f = self.wall_forces.force(k);
            run = Some(match run {
                Some((last, sum)) if last == w => (w, sum - f),
                Some((last, sum)) => {
                    walls.walls[last as usize].force = sum;
                    (w, walls.walls[w as usize].force - f)
                }
                None => (w, walls.walls[w as usize].force - f),
            });
        }
        if let Some((last, sum)) = run {
            walls.walls[last as usize].force = sum;
        }
        let drift_next = go_on && !self.track_dt;
        drift_next.then(|| self.drift_refs(n, pos_at_build))
    }

    /// The drift's measurements over all chunks.
    fn drift_total(&self) -> integrate::DriftStats {
        self.partial_drift
            .iter()
            .fold(integrate::DriftStats::EMPTY, |a, &b| a.merge(b))
    }

    /// The neighbour grid, with its counts of candidates checked and pairs listed.
    pub fn neighbor_grid(&self) -> &CellGrid {
        &self.grid
    }

    /// Evaluates forces at the current state without advancing time or contact history.
    /// Fails as [`Pipeline::step`] does, leaving the state as it was.
    pub fn step_evaluate_only(&mut self, crew: &Crew, sets: Sets<'_>) -> crate::error::Result<()> {
        if sets.contacts.needs_rebuild {
            self.rebuild(
                Some(crew),
                sets.params,
                sets.particles,
                sets.walls,
                sets.contacts,
            );
        }
        self.evaluate(crew, sets, 0.0, false, &|_| false)
    }

    /// The error of a contact list longer than the engine can index, if `contacts` is one.
    fn check_list_length(&self, contacts: &ContactSet) -> crate::error::Result<()> {
        let limit = match self.pair_limit {
            0 => MAX_PAIRS,
            l => l.min(MAX_PAIRS),
        };
        let (np, nw) = (contacts.pair_i.len(), contacts.wall_p.len());
        let hint = format!(
            "the per-sphere index names records in u32 entries; use fewer spheres, or a smaller \
             Verlet skin than {:.3e} m, which lists fewer pairs",
            contacts.skin
        );
        if np > limit {
            return Err(crate::error::Error::param(
                "sphere–sphere pairs in the contact list",
                np,
                &format!("at most {limit}: {hint}"),
            ));
        }
        if nw > MAX_WALL_PAIRS {
            return Err(crate::error::Error::param(
                "sphere–wall pairs in the contact list",
                nw,
                &format!("at most {MAX_WALL_PAIRS}: {hint}"),
            ));
        }
        Ok(())
    }

    /// Computes all forces at the current positions with the current (half-step) velocities;
    /// advances contact history by `dt_hist` (0: evaluate only). With `kick`, finishes the step
    /// with the second half kick and accounts the step's dissipation in the ledger; then, where
    /// `go_on` says so (see [`Pipeline::step`]), does the next step's drift.
    fn evaluate(
        &mut self,
        crew: &Crew,
        sets: Sets<'_>,
        dt_hist: f64,
        kick: bool,
        go_on: &dyn Fn(&WallSet) -> bool,
    ) -> crate::error::Result<()> {
        let Sets {
            params,
            materials,
            particles,
            walls,
            contacts,
            ledger,
        } = sets;
        let n = particles.len();
        if contacts.pos_at_build.len() != n || contacts.wall_at_build.len() != walls.len() {
            self.rebuild(Some(crew), params, particles, walls, contacts);
        }
        // Before anything is built on the list or any force written.
        self.check_list_length(contacts)?;
        if !self.adj_valid {
            self.build_adjacency(n, contacts);
        }
        // The kernels read through the lists' entries unchecked. Each column proves its
        // entries in range with one scan after it changes (a rebuild, a renumbering, an edit)
        // and keeps the bound, so the passes between rebuilds compare two numbers.
        assert!(
            contacts.indices_in_range(n, walls.len()),
            "a contact list entry out of range"
        );
        self.tables.refresh(
            materials,
            &params.pairs,
            params.model.damping.contact_dashpot().map(|d| d.beta),
        );
        let model = &params.model;
        let path = self.path();
        // In a dilute state most listed pairs are apart; the kernel then marks the spheres
        // that touch another, so the gather can skip the pair lists of the others (whose
        // forces from them are zero). The marks do not change the bits, only the work.
        self.use_marks = !self.no_touch_marks && 2 * self.touching_entries < contacts.pair_i.len();
        if self.use_marks {
            self.touched.0.resize_with(n, Default::default);
            self.touched.0.iter_mut().for_each(|t| *t.get_mut() = 0);
        }
        let unchanged = std::mem::take(&mut self.spheres_unchanged);
        let nmat = self.tables.n;
        // With several materials each pair's row of the property tables is kept between the
        // steps of a run (the list changes only at a rebuild; a material only by hand, between
        // runs), rather than looked up lane by lane every step.
        if nmat > 1
            && !(unchanged && self.pair_rows_ok && self.pair_rows.len() == contacts.pair_i.len())
        {
            let m = &particles.material;
            self.pair_rows.clear();
            self.pair_rows.extend(
                contacts
                    .pair_i
                    .iter()
                    .zip(&contacts.pair_j)
                    .map(|(&i, &j)| {
                        (m[i as usize] as usize * nmat + m[j as usize] as usize) as u32
                    }),
            );
            self.pair_rows_ok = true;
        }
        let serial = self.half_ordered && crew.is_serial();
        // On one thread, in a dense state, the gather may read a ring of the records (see
        // `RecordRing`); in a dilute one the kernel writes few records at all, and on a team
        // the order in which the chunks run is not known beforehand.
        let ring = serial && !self.use_marks && self.record_ring.wants(contacts.pair_i.len());
        if ring && !(self.ring_valid && self.pair_forces.ring.slot.len() == contacts.pair_i.len()) {
            self.build_ring(n, contacts);
        }
        self.pair_forces.ring.on = ring;
        self.ring_read = false;
        // What the pair job borrows moves out for the pass (the gather job borrows the rest
        // of the pipeline); it comes back below.
        let mut pair_forces = std::mem::take(&mut self.pair_forces);
        let mut records_left = false;
        let mut partial_a = std::mem::take(&mut self.partial_a);
        let tables = std::mem::take(&mut self.tables);
        let touched = std::mem::take(&mut self.touched);
        let pair_rows = std::mem::take(&mut self.pair_rows);
        let marks = self.use_marks.then_some(&touched.0[..]);
        forces::check_spheres(particles, &tables);
        let cols = integrate::Cols::of(particles);
        let pair_i = &contacts.pair_i;
        // SAFETY: `cols` are the columns of `particles`, checked above, and the pairs are in
        // range (asserted above); nothing else touches the columns until both jobs are done; the gather writes only spheres of chunks whose
        // pairs are all done, and no later pair reads them (see `interleave`).
        let mut pair_job = unsafe {
            forces::pair_job_on(
                path,
                model,
                &tables,
                forces::SphereCols::of_cols(&cols, n),
                pair_i,
                &contacts.pair_j,
                &mut contacts.pair_hist,
                &mut pair_forces,
                &mut partial_a,
                dt_hist,
                marks,
                !self.no_folding,
                self.pipelining
                    .unwrap_or_else(|| Pipelining::best_for(model)),
                self.list_hints
                    .wants(contacts.pair_i.len())
                    .then_some(if crew.is_serial() {
                        forces::PREFETCH_PAIRS_ALONE
                    } else {
                        forces::PREFETCH_PAIRS_TEAM
                    }),
                &mut self.alike_memo,
                unchanged,
                &pair_rows,
            )
        };
        let pairs = gather::Results::of_records(pair_job.records());
        let np_chunks = pair_job.chunks();
        // With a half list sorted by i, the gather of a chunk of spheres can follow the kernel
        // as soon as it has passed the pairs of the chunk's last sphere (their results are then
        // still in cache), and the pairs of later spheres never read it. Alone, the calling
        // thread runs the sphere–wall pairs, then interleaves the pairs and the gather of all
        // the spheres (`interleave`). A team splits the list and the spheres into one share
        // per thread, each interleaving its own pairs and gathers (see `schedule::Shares`; the calling
        // thread's also has the sphere–wall pairs first), all in one phase. Without the
        // order, or on a team in a dilute state (where the sphere–wall pairs are a larger part
        // of the work), the pairs and sphere–wall pairs go in one phase, the gather in
        // another. The same chunks do the same work either way.
        let split = self.half_ordered && !crew.is_serial() && !self.use_marks;
        // The sphere–wall kernel asks for its spheres' lines where the pair kernel asks for
        // the list's (see `forces::PREFETCH_WALL_PAIRS`).
        let wall_hints = self.list_hints.wants(contacts.pair_i.len());
        // The sphere–wall job, and the wall totals with the drift decision, for the pipeline
        // `$me` (the pipeline itself, or the leader's borrow of it).
        // SAFETY (of each expansion): the sphere–wall pairs are in range (asserted above).
        macro_rules! wall_job {
            ($me:expr) => {
                unsafe {
                    forces::wall_job(
                        path,
                        model,
                        &tables,
                        particles,
                        walls,
                        &contacts.wall_p,
                        &contacts.wall_w,
                        &mut contacts.wall_hist,
                        &mut $me.wall_forces,
                        &mut $me.wall_scratch,
                        &mut $me.partial_b,
                        dt_hist,
                        wall_hints,
                    )
                }
            };
        }
        macro_rules! wall_totals {
            ($me:expr) => {
                $me.wall_totals(
                    walls,
                    &contacts.wall_w,
                    &contacts.pos_at_build,
                    n,
                    kick && go_on(walls),
                )
            };
        }
        // The schedule cuts the list where (i, j) order would (the same chunks: see
        // `build_adjacency`).
        let sorted_i = std::mem::take(&mut self.sorted_i);
        let points = std::mem::take(&mut self.gather_points);
        // The clock, where the chunks are timed, moves out for the pass as well.
        let clock = self.chunk_clock.take().map(|mut k| {
            k.fit(crew.threads(), np_chunks, n.div_ceil(PARTICLE_CHUNK));
            k
        });
        let clock_ref = clock.as_deref();
        let refs = if serial {
            let t0 = clock_ref.map(|k| k.now());
            {
                let wall_job = wall_job!(self);
                (0..wall_job.chunks()).for_each(|c| wall_job.run(c));
            }
            let refs = wall_totals!(self);
            // Where the next step follows straight away, the records of this one are read
            // from the ring and written again by it before anyone could read them: only the
            // ring is written, which keeps a large pile's step within fewer bytes.
            if refs.is_some() {
                records_left = pair_job.leave_records();
            }
            let gather = self.gather_job(params, cols, n, dt_hist, kick, refs, pairs, marks);
            if let (Some(k), Some(t0)) = (clock_ref, t0) {
                k.walls(0, t0);
            }
            schedule::interleave(
                &pair_job,
                &gather,
                &points,
                sorted_i.len().div_ceil(CONTACT_CHUNK),
                clock_ref,
            );
            if let (Some(k), Some(t0)) = (clock_ref, t0) {
                k.pass(t0);
            }
            self.ring_read = pairs.ring;
            if pairs.ring {
                // The records themselves went past the caches, in stores that later loads on
                // other threads see only after a fence.
                #[cfg(target_arch = "x86_64")]
                // SAFETY: SSE is part of x86_64.
                unsafe {
                    std::arch::x86_64::_mm_sfence()
                };
            }
            refs
        } else if split {
            let readers = std::mem::take(&mut self.readers);
            let mut bufs = std::mem::take(&mut self.share_bufs);
            let mut slot = None;
            {
                let shares = schedule::Shares::new(
                    &mut bufs,
                    crew.threads(),
                    &sorted_i,
                    np_chunks,
                    n,
                    &readers,
                    clock_ref,
                );
                let me = &mut *self;
                crew.for_each_led(
                    crew.threads() - 1,
                    || {
                        shares.lead(&pair_job, || {
                            let wall_job = wall_job!(me);
                            (0..wall_job.chunks()).for_each(|c| wall_job.run(c));
                            let refs = wall_totals!(me);
                            slot = Some(refs);
                            me.gather_job(params, cols, n, dt_hist, kick, refs, pairs, marks)
                        })
                    },
                    &|c| shares.take::<gather::GatherJob<'_>>(c + 1, &pair_job),
                );
            }
            self.share_bufs = bufs;
            self.readers = readers;
            slot.expect("the leader ran")
        } else {
            let wall_job = wall_job!(self);
            crew.for_each(np_chunks + wall_job.chunks(), &|c| {
                if c < np_chunks {
                    pair_job.run(c)
                } else {
                    wall_job.run(c - np_chunks)
                }
            });
            let refs = wall_totals!(self);
            let gather = self.gather_job(params, cols, n, dt_hist, kick, refs, pairs, marks);
            crew.for_each(gather.chunks(), &|c| gather.run(c));
            refs
        };
        self.sorted_i = sorted_i;
        self.gather_points = points;
        self.chunk_clock = clock;
        self.pair_forces = pair_forces;
        self.pair_forces.left = records_left;
        self.partial_a = partial_a;
        self.tables = tables;
        self.touched = touched;
        self.pair_rows = pair_rows;
        if let Some(r) = refs {
            self.pre_drift = Some(PreDrift {
                stats: self.drift_total(),
                wall_ref_ok: r.walls.is_some(),
                dt: dt_hist,
            });
        }
        // Summed as u64 lanes, which vectorise (AVX2 where the path allows).
        self.touching_entries = simd::sum_u16(path, &self.contacts_pp) as usize / 2;
        if kick {
            let dt = dt_hist;
            let mut damp = 0.0;
            let mut fric = 0.0;
            let mut stiff = 0.0;
            for p in self.partial_a.iter().chain(&self.partial_b) {
                fric += p[0];
                stiff += p[1];
            }
            ledger.stiffening += stiff;
            if model.damping.contact_dashpot().is_some() {
                damp += self.dashpot_work(crew, particles, walls, contacts);
            }
            if model.tangential_damping.is_some()
                || model.rolling != crate::contact::RollingModel::None
            {
                let [t, r] = self.tangential_rolling_work(crew, particles, walls, contacts);
                ledger.tangential_damping += t * dt;
                ledger.rolling += r * dt;
            }
            for p in &self.partial_p {
                damp += p;
            }
            damp *= dt;
            ledger.damping += damp;
            ledger.friction += fric;
            for w in &walls.walls {
                ledger.wall_work -= w.force.dot(w.velocity) * dt;
            }
        }
        Ok(())
    }
}

/// `terms` set to `job(0), ..., job(count - 1)`, each found by one thread of the team (or in
/// turn on one): a pass's sums by chunks, which the caller adds in order.
fn by_chunks<T: Copy + Default + Send>(
    crew: &Crew,
    terms: &mut Vec<T>,
    count: usize,
    job: &(dyn Fn(usize) -> T + Sync),
) {
    terms.clear();
    if crew.is_serial() {
        terms.extend((0..count).map(job));
    } else {
        terms.resize(count, T::default());
        let out = Parts::new(terms);
        crew.for_each(count, &|ch| {
            // SAFETY: slot `ch` of the chunks' sums is this job's own.
            unsafe { out.chunk(ch, 1)[0] = job(ch) };
        });
    }
}

impl Pipeline {
    /// The instruction set to run: the chosen one where the CPU has it (a state moved to
    /// another machine falls back to scalar code, which gives the same bits).
    fn path(&self) -> SimdPath {
        if self.simd.supported() {
            self.simd
        } else {
            SimdPath::Scalar
        }
    }

    /// The spheres' velocities and spins at the end of the step just finished (x, y, z of
    /// each): the columns of their own where this step's gather went on to the next step's
    /// drift, else the spheres' own.
    fn end_velocities<'a>(&'a self, ps: &'a ParticleSet) -> [&'a [f64]; 6] {
        if self.pre_drift.is_some() && self.end_vel.iter().all(|c| c.len() == ps.len()) {
            self.end_vel.each_ref().map(|c| &c[..])
        } else {
            [
                &ps.vel.x,
                &ps.vel.y,
                &ps.vel.z,
                &ps.omega.x,
                &ps.omega.y,
                &ps.omega.z,
            ]
            .map(|c| &c[..])
        }
    }

    /// Energy taken by contact dashpots in the step just finished, J / dt: each dashpot force
    /// times the end-of-step relative normal velocity (exact under velocity Verlet, as for the
    /// particle damping; the normal is the kernel's, found at the end-of-step positions), summed by chunks of [`CONTACT_CHUNK`] pairs (each in list order, the
    /// chunks' sums in order), less the sphere-wall list's sums by chunks the same way.
    fn dashpot_work(
        &mut self,
        crew: &Crew,
        ps: &ParticleSet,
        walls: &WallSet,
        c: &ContactSet,
    ) -> f64 {
        // Each pair's power is found and summed by chunks of CONTACT_CHUNK list positions, on
        // the team (its square root and division and the random reads of both spheres were
        // most of a step with a dashpot, on one thread alone), each chunk in list order from
        // +0 and the chunks' sums in chunk order, as the kernel's energies are: the chunks do
        // not depend on the team, so neither do the ledger's bits, and no thread adds the
        // whole list's terms one after another while the others wait.
        let damping = &self.pair_forces.damping[..];
        let n = damping.len();
        let mut terms = std::mem::take(&mut self.dashpot_terms);
        // The pass reads through the list's entries unchecked: `evaluate`, its only caller,
        // proved them in range before this step's kernel, and nothing has changed the list or
        // the spheres' count since.
        let normal = &self.pair_forces.dnorm;
        assert!(
            c.pair_i.len() >= n
                && c.pair_j.len() >= n
                && ps.is_consistent()
                && (n == 0 || normal.iter().all(|v| v.len() == n)),
            "the dashpots' pairs out of range"
        );
        let end = self.end_velocities(ps);
        let cols = forces::PowerCols {
            normal: normal.each_ref().map(|v| v.as_ptr()),
            vel: [end[0].as_ptr(), end[1].as_ptr(), end[2].as_ptr()],
            pi: c.pair_i.as_ptr(),
            pj: c.pair_j.as_ptr(),
            damping: damping.as_ptr(),
            n: ps.len(),
        };
        let path = self.path();
        let chunks = n.div_ceil(CONTACT_CHUNK);
        let chunk_sum = |ch: usize| {
            let lo = ch * CONTACT_CHUNK;
            // SAFETY: the pairs were checked above, the forces have n entries, and the path
            // runs here.
            unsafe { forces::dashpot_powers(path, &cols, lo, (lo + CONTACT_CHUNK).min(n)) }
        };
        // The walls' powers (the force on the sphere against its velocity relative to the
        // wall) by chunks of the sphere-wall list the same way, subtracted after the pairs'.
        let wall_damping = &self.wall_forces.damping[..];
        let nw = wall_damping.len();
        let wall_chunks = nw.div_ceil(CONTACT_CHUNK);
        let wall_sum = |ch: usize| {
            let lo = ch * CONTACT_CHUNK;
            let mut sum = 0.0;
            let hi = (lo + CONTACT_CHUNK).min(nw);
            for (k, &damping) in (lo..hi).zip(&wall_damping[lo..hi]) {
                if damping != 0.0 {
                    let (i, w) = (c.wall_p[k] as usize, &walls.walls[c.wall_w[k] as usize]);
                    let v = Vec3::new(end[0][i], end[1][i], end[2][i]);
                    sum += damping * (v - w.velocity).dot(w.normal);
                }
            }
            sum
        };
        by_chunks(crew, &mut terms, chunks + wall_chunks, &|ch| {
            if ch < chunks {
                chunk_sum(ch)
            } else {
                wall_sum(ch - chunks)
            }
        });
        let mut sum = 0.0;
        for &t in &terms[..chunks] {
            sum += t;
        }
        for &t in &terms[chunks..] {
            sum -= t;
        }
        self.dashpot_terms = terms;
        sum
    }

    /// Energy taken by tangential dashpots and by rolling resistance in the step just
    /// finished, J / dt each: each dashpot force against the end-of-step relative velocity of
    /// the contact points, each rolling torque against the end-of-step relative spin (exact
    /// under velocity Verlet, as for the normal dashpot); summed by chunks of
    /// [`CONTACT_CHUNK`] pairs as [`Pipeline::dashpot_work`] sums, the sphere-wall list's
    /// chunks after the pairs'.
    fn tangential_rolling_work(
        &mut self,
        crew: &Crew,
        ps: &ParticleSet,
        walls: &WallSet,
        c: &ContactSet,
    ) -> [f64; 2] {
        // On the team by chunks, each chunk's sums from +0 in list order and the chunks' sums
        // in chunk order, so the ledger's bits depend on neither the team nor the path (one
        // thread walking the whole list, as before, took a fifth of a step with both laws).
        let mut terms = std::mem::take(&mut self.tr_terms);
        let end = self.end_velocities(ps);
        let col = |o: usize| [end[o].as_ptr(), end[o + 1].as_ptr(), end[o + 2].as_ptr()];
        // A law's columns where this step's kernel wrote them (one entry per listed pair).
        fn cols<const K: usize>(v: &[Vec<f64>; K], n: usize) -> Option<[&[f64]; K]> {
            (n > 0 && v.iter().all(|c| c.len() == n)).then(|| v.each_ref().map(|c| &c[..]))
        }
        fn ptrs<const K: usize>(v: Option<[&[f64]; K]>) -> [*const f64; K] {
            v.map_or([std::ptr::null(); K], |v| v.map(|c| c.as_ptr()))
        }
        let fc = &self.pair_forces;
        let n = fc.len();
        let pair_cols = forces::TrPowerCols {
            vel: col(0),
            omega: col(3),
            pi: c.pair_i.as_ptr(),
            pj: c.pair_j.as_ptr(),
            tdamp: ptrs(cols(&fc.tdamp, n)),
            roll: ptrs(cols(&fc.roll, n)),
            n: ps.len(),
        };
        // The pass reads through the list's entries unchecked: `evaluate`, its only caller,
        // proved them in range before this step's kernel, and nothing has changed the list or
        // the spheres' count since.
        assert!(
            (c.pair_i.len() >= n && c.pair_j.len() >= n && ps.is_consistent()) || n == 0,
            "the tangential dashpots' pairs out of range"
        );
        let path = self.path();
        let chunks = n.div_ceil(CONTACT_CHUNK);
        let chunk_sum = |ch: usize| {
            let lo = ch * CONTACT_CHUNK;
            // SAFETY: the pairs were checked above, the columns that are not null have n
            // entries, and the path runs here.
            unsafe {
                forces::tangential_rolling_powers(path, &pair_cols, lo, (lo + CONTACT_CHUNK).min(n))
            }
        };
        // A sphere-wall contact's dashpot power is f.(v_i - v_wall) + a.w_i (a wall has no
        // spin), its rolling torque's m.w_i: by chunks of the sphere-wall list the same way.
        let wf = &self.wall_forces;
        let nw = wf.len();
        let (wt, wr) = (cols(&wf.tdamp, nw), cols(&wf.roll, nw));
        let wall_chunks = nw.div_ceil(CONTACT_CHUNK);
        let at = |o: usize, i: usize| Vec3::new(end[o][i], end[o + 1][i], end[o + 2][i]);
        let wall_sum = |ch: usize| {
            let lo = ch * CONTACT_CHUNK;
            let hi = (lo + CONTACT_CHUNK).min(nw);
            let (mut t, mut r) = (0.0, 0.0);
            // The chunk's slices, so that only the spheres' and the walls' rows are looked up.
            let (wp, ww) = (&c.wall_p[lo..hi], &c.wall_w[lo..hi]);
            fn of(cols: [&[f64]; 3], lo: usize, hi: usize) -> [&[f64]; 3] {
                cols.map(|col| &col[lo..hi])
            }
            if let Some(d) = wt {
                let [f, a] = [0, 3].map(|o| of([d[o], d[o + 1], d[o + 2]], lo, hi));
                for (k, (&i, &w)) in wp.iter().zip(ww).enumerate() {
                    let f = Vec3::new(f[0][k], f[1][k], f[2][k]);
                    if f != Vec3::ZERO {
                        let (i, v) = (i as usize, walls.walls[w as usize].velocity);
                        let a = Vec3::new(a[0][k], a[1][k], a[2][k]);
                        t -= f.dot(at(0, i)) + a.dot(at(3, i)) + -f.dot(v);
                    }
                }
            }
            if let Some(m) = wr {
                let m = of(m, lo, hi);
                for (k, &i) in wp.iter().enumerate() {
                    let m = Vec3::new(m[0][k], m[1][k], m[2][k]);
                    if m != Vec3::ZERO {
                        r -= m.dot(at(3, i as usize));
                    }
                }
            }
            [t, r]
        };
        by_chunks(crew, &mut terms, chunks + wall_chunks, &|ch| {
            if ch < chunks {
                chunk_sum(ch)
            } else {
                wall_sum(ch - chunks)
            }
        });
        let mut sum = [0.0; 2];
        for t in &terms {
            sum[0] += t[0];
            sum[1] += t[1];
        }
        self.tr_terms = terms;
        sum
    }
}
