//! The stepping pipeline: one velocity-Verlet step over the particle store, walls and contacts.
//!
//! The pipeline owns only scratch space (per-contact force buffers, the particle-to-contact
//! index, the cell grid); it can be dropped and rebuilt at any time. A step is:
//!
//! 1. half kick and drift: v += F/m dt/2, omega += T/I dt/2, x += v dt;
//! 2. walls move by their velocity;
//! 3. the Verlet list is rebuilt if a sphere or a wall moved more than half the skin;
//! 4. contact forces, in parallel, one entry per contact (half list): no two threads write the
//!    same place, so there are no atomics or locks;
//! 5. each sphere gathers its contacts' forces in a fixed order, adds gravity and damping, and
//!    gets its second half kick.
//!
//! Every sum is taken in an order fixed by the data, never by the threads, so the state after
//! a step is bit-identical for any number of threads. Velocity-dependent forces (damping,
//! tangential increments) use the half-step velocity, as LAMMPS' `fix nve/sphere` does.

use crate::contact::{ContactInput, ContactModel, ContactSet, DampingModel, History};
use crate::material::{Material, PairProps};
use crate::math::Vec3;
use crate::neighbor::{build_wall_pairs, CellGrid};
use crate::particles::ParticleSet;
use crate::team::{Crew, Parts};
use crate::walls::{WallMaterial, WallSet};
use serde::{Deserialize, Serialize};

/// Spheres per parallel task in per-particle loops (fixed: partial sums depend on it).
pub const PARTICLE_CHUNK: usize = 256;
/// Contacts per parallel task in per-contact loops (fixed: partial sums depend on it).
pub const CONTACT_CHUNK: usize = 512;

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

/// Pair property tables, rebuilt each step from the materials (a handful of entries).
#[derive(Clone, Debug, Default)]
struct PropTables {
    n: usize,
    pairs: Vec<PairProps>,
    walls: Vec<[PairProps; 2]>,
}

impl PropTables {
    fn refresh(&mut self, materials: &[Material]) {
        let n = materials.len();
        self.n = n;
        self.pairs.clear();
        self.walls.clear();
        for a in materials {
            for b in materials {
                self.pairs.push(PairProps::between(a, b));
            }
            self.walls.push([
                PairProps::between(a, a),
                PairProps::against_rigid(a, a.friction),
            ]);
        }
    }
    #[inline(always)]
    fn pair(&self, a: u16, b: u16) -> &PairProps {
        &self.pairs[a as usize * self.n + b as usize]
    }
    #[inline(always)]
    fn wall(&self, a: u16, m: WallMaterial) -> &PairProps {
        &self.walls[a as usize][match m {
            WallMaterial::SameAsParticle => 0,
            WallMaterial::Rigid => 1,
        }]
    }
}

/// Scratch space of the stepping; holds no state that is not derivable from the sets.
#[derive(Clone, Debug, Default)]
pub struct Pipeline {
    grid: CellGrid,
    tables: PropTables,
    /// Per-contact forces of the last evaluation (same order as the contact set's pairs).
    pub pair_forces: Vec<ContactForce>,
    /// Per particle–wall contact forces of the last evaluation.
    pub wall_forces: Vec<ContactForce>,
    /// For each sphere, the range into `adj` of its contacts.
    adj_start: Vec<u32>,
    /// Contact indices per sphere; the top bit marks "this sphere is j of the pair".
    adj: Vec<u32>,
    /// For each sphere, the range of its particle–wall pairs (they are sorted by sphere).
    wall_start: Vec<u32>,
    /// Resultant of contact, wall and gravity forces per sphere (no damping), N.
    pub resultant: Vec<Vec3>,
    /// Particle–particle contacts per sphere in the last evaluation.
    pub contacts_pp: Vec<u16>,
    /// Particle–wall contacts per sphere in the last evaluation.
    pub contacts_pw: Vec<u16>,
    adj_valid: bool,
    /// Whether the gather records [`Pipeline::dt_stats`] (for an adaptive time step).
    pub track_dt: bool,
    partial_dt: Vec<[f64; 2]>,
    partial_a: Vec<[f64; 2]>,
    partial_b: Vec<[f64; 2]>,
    partial_p: Vec<f64>,
    tmp_a: Vec<u32>,
    tmp_b: Vec<u32>,
    tmp_xi: Vec<History>,
}

const J_FLAG: u32 = 1 << 31;

/// The per-sphere columns the contact laws read, all cut to the same length so that one
/// bounds check on an index covers every column.
struct Kin<'a> {
    n: usize,
    pos: &'a [Vec3],
    vel: &'a [Vec3],
    omega: &'a [Vec3],
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [u16],
}

impl<'a> Kin<'a> {
    fn new(ps: &'a ParticleSet) -> Kin<'a> {
        let n = ps.len();
        Kin {
            n,
            pos: &ps.pos[..n],
            vel: &ps.vel[..n],
            omega: &ps.omega[..n],
            radius: &ps.radius[..n],
            mass: &ps.mass[..n],
            material: &ps.material[..n],
        }
    }

    /// Sphere `i`'s columns, with one bounds check for all of them.
    #[inline(always)]
    fn at(&self, i: usize) -> Sph {
        assert!(i < self.n);
        // SAFETY: every column has length `n` (see `new`) and `i < n` was just checked.
        unsafe {
            Sph {
                pos: *self.pos.get_unchecked(i),
                vel: *self.vel.get_unchecked(i),
                omega: *self.omega.get_unchecked(i),
                radius: *self.radius.get_unchecked(i),
                mass: *self.mass.get_unchecked(i),
                material: *self.material.get_unchecked(i),
            }
        }
    }
}

/// One sphere's columns, as read by the contact laws.
#[derive(Clone, Copy)]
struct Sph {
    pos: Vec3,
    vel: Vec3,
    omega: Vec3,
    radius: f64,
    mass: f64,
    material: u16,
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

impl Pipeline {
    /// Largest (contact stiffness / sphere mass), 1/s², and largest squared sphere speed
    /// (half-step velocities), m²/s², of the last evaluation; zeros unless `track_dt` is set.
    pub fn dt_stats(&self) -> (f64, f64) {
        self.partial_dt
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a.max(p[0]), b.max(p[1])))
    }

    /// Marks the derived per-sphere index stale (after a load or a reordering).
    pub fn invalidate(&mut self) {
        self.adj_valid = false;
    }

    /// A copy of what the observers read (see [`ObservedForces`]).
    pub fn observed(&self) -> ObservedForces {
        ObservedForces {
            pair_forces: self.pair_forces.clone(),
            wall_forces: self.wall_forces.clone(),
            resultant: self.resultant.clone(),
            contacts_pp: self.contacts_pp.clone(),
            contacts_pw: self.contacts_pw.clone(),
        }
    }

    /// Puts back what the observers read, as saved by [`Pipeline::observed`].
    pub fn restore_observed(&mut self, o: ObservedForces) {
        self.pair_forces = o.pair_forces;
        self.wall_forces = o.wall_forces;
        self.resultant = o.resultant;
        self.contacts_pp = o.contacts_pp;
        self.contacts_pw = o.contacts_pw;
    }

    /// Advances the state by one step. `forces_stale` asks for a force evaluation at the
    /// current state first (after the state was set or edited by hand).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        crew: &Crew,
        params: &StepParams,
        materials: &[Material],
        particles: &mut ParticleSet,
        walls: &mut WallSet,
        contacts: &mut ContactSet,
        ledger: &mut EnergyLedger,
        forces_stale: &mut bool,
    ) {
        let dt = params.dt;
        // Only an explicit request re-evaluates: a state read back from a file carries the
        // forces of its last step, and re-evaluating them would not be bit-identical.
        if *forces_stale {
            self.evaluate(
                crew, params, materials, particles, walls, contacts, ledger, 0.0, false,
            );
            *forces_stale = false;
        }
        // 1. half kick and drift, tracking the largest displacement since the last build.
        let n = particles.len();
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        self.partial_p.clear();
        self.partial_p.resize(nchunks, 0.0);
        {
            let half = 0.5 * dt;
            let (mass, inertia) = (&particles.mass, &particles.inertia);
            let (force, torque) = (&particles.force, &particles.torque);
            let at_build = &contacts.pos_at_build;
            let have_build = at_build.len() == n;
            let pos = Parts::new(&mut particles.pos);
            let vel = Parts::new(&mut particles.vel);
            let omega = Parts::new(&mut particles.omega);
            let partial = Parts::new(&mut self.partial_p);
            crew.for_each(nchunks, &|c| {
                // SAFETY: `c` is this job's own chunk.
                let (pos, vel, omega, maxd) = unsafe {
                    (
                        pos.chunk(c, PARTICLE_CHUNK),
                        vel.chunk(c, PARTICLE_CHUNK),
                        omega.chunk(c, PARTICLE_CHUNK),
                        &mut partial.chunk(c, 1)[0],
                    )
                };
                let base = c * PARTICLE_CHUNK;
                let mut m2 = 0.0f64;
                for k in 0..pos.len() {
                    let i = base + k;
                    // New values go through locals and are stored once: re-reading a vector
                    // just stored component by component stalls the load (store forwarding).
                    let v = vel[k] + force[i] * (half / mass[i]);
                    vel[k] = v;
                    omega[k] += torque[i] * (half / inertia[i]);
                    let x = pos[k] + v * dt;
                    pos[k] = x;
                    if have_build {
                        m2 = m2.max((x - at_build[i]).norm2());
                    }
                }
                *maxd = m2;
            });
        }
        let max_disp2 = self.partial_p.iter().cloned().fold(0.0, f64::max);
        // 2. walls move.
        for w in walls.walls.iter_mut() {
            w.point += w.velocity * dt;
        }
        // 3. rebuild if needed.
        let half_skin2 = 0.25 * contacts.skin * contacts.skin;
        let wall_moved = contacts.wall_at_build.len() != walls.len()
            || walls
                .walls
                .iter()
                .zip(&contacts.wall_at_build)
                .any(|(w, p)| (w.point - *p).norm2() > half_skin2);
        if contacts.needs_rebuild
            || contacts.pos_at_build.len() != n
            || contacts.skin != params.skin
            || max_disp2.sqrt() + contacts.radius_growth > 0.5 * contacts.skin
            || wall_moved
        {
            self.rebuild(params, particles, walls, contacts);
        }
        // 4-5. forces, gather, second half kick.
        self.evaluate(
            crew, params, materials, particles, walls, contacts, ledger, dt, true,
        );
    }

    /// Evaluates forces at the current state without advancing time or contact history.
    #[allow(clippy::too_many_arguments)]
    pub fn step_evaluate_only(
        &mut self,
        crew: &Crew,
        params: &StepParams,
        materials: &[Material],
        particles: &mut ParticleSet,
        walls: &mut WallSet,
        contacts: &mut ContactSet,
        ledger: &mut EnergyLedger,
    ) {
        if contacts.needs_rebuild {
            self.rebuild(params, particles, walls, contacts);
        }
        self.evaluate(
            crew, params, materials, particles, walls, contacts, ledger, 0.0, false,
        );
    }

    /// Rebuilds the Verlet list (pairs and wall pairs), carrying history over.
    pub fn rebuild(
        &mut self,
        params: &StepParams,
        particles: &mut ParticleSet,
        walls: &WallSet,
        contacts: &mut ContactSet,
    ) {
        contacts.skin = params.skin;
        if params.reorder {
            self.reorder(particles, contacts);
        }
        self.grid.build_pairs(
            &particles.pos,
            &particles.radius,
            params.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
        build_wall_pairs(
            &particles.pos,
            &particles.radius,
            walls,
            params.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_wall_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
        contacts.pos_at_build.clear();
        contacts.pos_at_build.extend_from_slice(&particles.pos);
        contacts.radius_at_build.clear();
        contacts
            .radius_at_build
            .extend_from_slice(&particles.radius);
        contacts.wall_at_build.clear();
        contacts
            .wall_at_build
            .extend(walls.walls.iter().map(|w| w.point));
        contacts.needs_rebuild = false;
        contacts.radius_growth = 0.0;
        contacts.builds += 1;
        self.adj_valid = false;
    }

    /// Renumbers the spheres in Morton order of their cells (ties by slot, so the order is a
    /// function of the state alone), carrying the contact list along.
    fn reorder(&mut self, particles: &mut ParticleSet, contacts: &mut ContactSet) {
        let n = particles.len();
        if n < 2 {
            return;
        }
        let mut lo = particles.pos[0];
        for p in &particles.pos {
            lo = lo.min(*p);
        }
        let cell = 2.0 * particles.max_radius();
        let spread = |v: f64| -> u64 {
            // 21 bits per axis, spread to every third bit.
            let mut x = (v.max(0.0) as u64).min((1 << 21) - 1);
            x = (x | (x << 32)) & 0x1f00000000ffff;
            x = (x | (x << 16)) & 0x1f0000ff0000ff;
            x = (x | (x << 8)) & 0x100f00f00f00f00f;
            x = (x | (x << 4)) & 0x10c30c30c30c30c3;
            (x | (x << 2)) & 0x1249249249249249
        };
        let mut keys: Vec<(u64, u32)> = (0..n)
            .map(|i| {
                let q = (particles.pos[i] - lo) * (1.0 / cell);
                (
                    spread(q.x) | (spread(q.y) << 1) | (spread(q.z) << 2),
                    i as u32,
                )
            })
            .collect();
        keys.sort_unstable();
        if keys.iter().enumerate().all(|(k, &(_, i))| k == i as usize) {
            return;
        }
        let order: Vec<usize> = keys.iter().map(|&(_, i)| i as usize).collect();
        let mut new_slot = vec![0u32; n];
        for (k, &old) in order.iter().enumerate() {
            new_slot[old] = k as u32;
        }
        particles.permute(&order);
        contacts.renumber(&new_slot);
        self.adj_valid = false;
    }

    /// Builds the per-sphere contact index from the contact set (serial, in a fixed order).
    fn build_adjacency(&mut self, n: usize, contacts: &ContactSet) {
        self.adj_start.clear();
        self.adj_start.resize(n + 1, 0);
        for k in 0..contacts.pair_i.len() {
            self.adj_start[contacts.pair_i[k] as usize + 1] += 1;
            self.adj_start[contacts.pair_j[k] as usize + 1] += 1;
        }
        for i in 0..n {
            self.adj_start[i + 1] += self.adj_start[i];
        }
        self.adj.clear();
        self.adj.resize(self.adj_start[n] as usize, 0);
        self.tmp_a.clear();
        self.tmp_a.extend_from_slice(&self.adj_start[..n]);
        for k in 0..contacts.pair_i.len() {
            let (i, j) = (contacts.pair_i[k] as usize, contacts.pair_j[k] as usize);
            self.adj[self.tmp_a[i] as usize] = k as u32;
            self.tmp_a[i] += 1;
            self.adj[self.tmp_a[j] as usize] = k as u32 | J_FLAG;
            self.tmp_a[j] += 1;
        }
        self.wall_start.clear();
        self.wall_start.resize(n + 1, 0);
        for &p in &contacts.wall_p {
            self.wall_start[p as usize + 1] += 1;
        }
        for i in 0..n {
            self.wall_start[i + 1] += self.wall_start[i];
        }
        self.adj_valid = true;
    }

    /// Computes all forces at the current positions with the current (half-step) velocities;
    /// advances contact history by `dt_hist` (0: evaluate only). With `kick`, finishes the step
    /// with the second half kick and accounts the step's dissipation in the ledger.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &mut self,
        crew: &Crew,
        params: &StepParams,
        materials: &[Material],
        particles: &mut ParticleSet,
        walls: &mut WallSet,
        contacts: &mut ContactSet,
        ledger: &mut EnergyLedger,
        dt_hist: f64,
        kick: bool,
    ) {
        let n = particles.len();
        if contacts.pos_at_build.len() != n || contacts.wall_at_build.len() != walls.len() {
            self.rebuild(params, particles, walls, contacts);
        }
        if !self.adj_valid {
            self.build_adjacency(n, contacts);
        }
        self.tables.refresh(materials);
        let model = &params.model;
        let tables = &self.tables;
        let ps = Kin::new(particles);
        let ps = &ps;

        // Particle–particle contacts.
        let (pi, pj) = (&contacts.pair_i, &contacts.pair_j);
        contact_pass(
            crew,
            &mut self.pair_forces,
            &mut contacts.pair_hist,
            &mut self.partial_a,
            |k, h, acc| {
                pair_force(
                    model,
                    tables,
                    ps,
                    pi[k] as usize,
                    pj[k] as usize,
                    h,
                    dt_hist,
                    acc,
                )
            },
        );
        // Particle–wall contacts.
        let (wp, ww) = (&contacts.wall_p, &contacts.wall_w);
        let wl = &*walls;
        contact_pass(
            crew,
            &mut self.wall_forces,
            &mut contacts.wall_hist,
            &mut self.partial_b,
            |k, h, acc| {
                wall_force(
                    model,
                    tables,
                    ps,
                    wl,
                    wp[k] as usize,
                    ww[k] as usize,
                    h,
                    dt_hist,
                    acc,
                )
            },
        );
        let nw = contacts.wall_p.len();
        // Wall totals, in wall-pair order.
        for w in walls.walls.iter_mut() {
            w.force = Vec3::ZERO;
        }
        for k in 0..nw {
            walls.walls[contacts.wall_w[k] as usize].force -= self.wall_forces[k].force;
        }

        // Gather, gravity, damping, second half kick.
        self.resultant.resize(n, Vec3::ZERO);
        self.contacts_pp.resize(n, 0);
        self.contacts_pw.resize(n, 0);
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        self.partial_p.clear();
        self.partial_p.resize(nchunks, 0.0);
        self.partial_dt.clear();
        self.partial_dt.resize(nchunks, [0.0; 2]);
        let track_dt = self.track_dt;
        let g = params.gravity;
        let half = 0.5 * dt_hist;
        let damping = model.damping;
        {
            let (adj_start, adj, wall_start) = (&self.adj_start, &self.adj, &self.wall_start);
            let (pf, wf) = (&self.pair_forces, &self.wall_forces);
            let (mass, inertia) = (&particles.mass, &particles.inertia);
            let force = Parts::new(&mut particles.force);
            let torque = Parts::new(&mut particles.torque);
            let vel = Parts::new(&mut particles.vel);
            let omega = Parts::new(&mut particles.omega);
            let res = Parts::new(&mut self.resultant);
            let cpp = Parts::new(&mut self.contacts_pp);
            let cpw = Parts::new(&mut self.contacts_pw);
            let dissip = Parts::new(&mut self.partial_p);
            let dts = Parts::new(&mut self.partial_dt);
            crew.for_each(nchunks, &|c| {
                const P: usize = PARTICLE_CHUNK;
                // SAFETY: `c` is this job's own chunk.
                let (force, torque, vel, omega, res, cpp, cpw, dissip, dts) = unsafe {
                    (
                        force.chunk(c, P),
                        torque.chunk(c, P),
                        vel.chunk(c, P),
                        omega.chunk(c, P),
                        res.chunk(c, P),
                        cpp.chunk(c, P),
                        cpw.chunk(c, P),
                        &mut dissip.chunk(c, 1)[0],
                        &mut dts.chunk(c, 1)[0],
                    )
                };
                let base = c * PARTICLE_CHUNK;
                let mut acc = 0.0;
                let (mut k_over_m, mut v2) = (0.0f64, 0.0f64);
                for k in 0..force.len() {
                    let i = base + k;
                    let mut f = Vec3::ZERO;
                    let mut t = Vec3::ZERO;
                    let mut kmax = 0.0f64;
                    let mut npp = 0u16;
                    // Branch-free: a pair that does not touch has zero force and torque,
                    // and a + (-1) x is exactly a - x, so this sums what the obvious loop sums.
                    for &e in &adj[adj_start[i] as usize..adj_start[i + 1] as usize] {
                        let role = (e >> 31) as usize;
                        let cf = &pf[(e & !J_FLAG) as usize];
                        npp += (cf.stiffness > 0.0) as u16;
                        kmax = kmax.max(cf.stiffness);
                        f += cf.force * (1.0 - 2.0 * role as f64);
                        t += cf.torque[role];
                    }
                    let mut npw = 0u16;
                    for cf in &wf[wall_start[i] as usize..wall_start[i + 1] as usize] {
                        npw += (cf.stiffness > 0.0) as u16;
                        kmax = kmax.max(cf.stiffness);
                        f += cf.force;
                        t += cf.torque[0];
                    }
                    let m = mass[i];
                    if track_dt {
                        k_over_m = k_over_m.max(kmax / m);
                        v2 = v2.max(vel[k].norm2());
                    }
                    f += g * m;
                    res[k] = f;
                    cpp[k] = npp;
                    cpw[k] = npw;
                    // The damping force F_d evaluated here acts in this step's second
                    // half kick and the next step's first; under velocity Verlet its work
                    // over both is exactly F_d . v(n+1) dt.
                    let mut fd = Vec3::ZERO;
                    let mut td = Vec3::ZERO;
                    if let DampingModel::Paper(d) = &damping {
                        let cd = d.coefficient(m, kmax);
                        if cd > 0.0 {
                            fd = vel[k] * (-cd);
                            if d.rotation {
                                td = omega[k] * (-cd * inertia[i] / m);
                            }
                        }
                    }
                    f += fd;
                    t += td;
                    force[k] = f;
                    torque[k] = t;
                    if kick {
                        // Through locals, stored once (see the drift).
                        let v = vel[k] + f * (half / m);
                        let w = omega[k] + t * (half / inertia[i]);
                        vel[k] = v;
                        omega[k] = w;
                        acc -= fd.dot(v) + td.dot(w);
                    }
                }
                *dissip = acc;
                *dts = [k_over_m, v2];
            });
        }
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
            if let DampingModel::Tsuji(_) = damping {
                damp += self.dashpot_work(particles, walls, contacts);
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
    }
}

/// Evaluates every contact of a list in parallel chunks of [`CONTACT_CHUNK`]: `f(k, history,
/// energy accumulator)` gives contact k's force; each chunk's accumulated energies land in
/// `partials` in chunk order, so their sum does not depend on the threads.
fn contact_pass<F>(
    crew: &Crew,
    out: &mut Vec<ContactForce>,
    hist: &mut [History],
    partials: &mut Vec<[f64; 2]>,
    f: F,
) where
    F: Fn(usize, &mut History, &mut [f64; 2]) -> ContactForce + Sync,
{
    let n = hist.len();
    out.resize(n, ContactForce::default());
    partials.clear();
    partials.resize(n.div_ceil(CONTACT_CHUNK), [0.0; 2]);
    let nchunks = partials.len();
    let out = Parts::new(out);
    let hist = Parts::new(hist);
    let partials = Parts::new(partials);
    crew.for_each(nchunks, &|c| {
        // SAFETY: `c` is this job's own chunk.
        let (out, hist, part) = unsafe {
            (
                out.chunk(c, CONTACT_CHUNK),
                hist.chunk(c, CONTACT_CHUNK),
                &mut partials.chunk(c, 1)[0],
            )
        };
        let base = c * CONTACT_CHUNK;
        let mut acc = [0.0; 2];
        for (k, (o, h)) in out.iter_mut().zip(hist.iter_mut()).enumerate() {
            *o = f(base + k, h, &mut acc);
        }
        *part = acc;
    });
}

impl Pipeline {
    /// Energy taken by contact dashpots in the step just finished, J / dt: each dashpot force
    /// times the end-of-step relative normal velocity (exact under velocity Verlet, as for the
    /// particle damping).
    fn dashpot_work(&self, ps: &ParticleSet, walls: &WallSet, c: &ContactSet) -> f64 {
        let mut sum = 0.0;
        for (k, cf) in self.pair_forces.iter().enumerate() {
            if cf.damping != 0.0 {
                let (i, j) = (c.pair_i[k] as usize, c.pair_j[k] as usize);
                let d = ps.pos[j] - ps.pos[i];
                sum += cf.damping * (ps.vel[i] - ps.vel[j]).dot(d) / d.norm();
            }
        }
        for (k, cf) in self.wall_forces.iter().enumerate() {
            if cf.damping != 0.0 {
                let (i, w) = (c.wall_p[k] as usize, &walls.walls[c.wall_w[k] as usize]);
                sum -= cf.damping * (ps.vel[i] - w.velocity).dot(w.normal);
            }
        }
        sum
    }
}

/// Force of the pair (i, j); adds (slip, dashpot) energies to `acc`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_force(
    model: &ContactModel,
    tables: &PropTables,
    ps: &Kin,
    i: usize,
    j: usize,
    xi: &mut History,
    dt: f64,
    acc: &mut [f64; 2],
) -> ContactForce {
    let (a, b) = (ps.at(i), ps.at(j));
    let d = b.pos - a.pos;
    let (ri, rj) = (a.radius, b.radius);
    let sum = ri + rj;
    let dist2 = d.norm2();
    if dist2 >= sum * sum {
        if xi.k_t != 0.0 {
            let n = d * (1.0 / dist2.sqrt());
            let rel = a.vel - b.vel + (a.omega * ri + b.omega * rj).cross(n);
            acc[1] += model.release(xi, n, rel, dt);
        }
        return ContactForce::default();
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let overlap = sum - dist;
    let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let rel = a.vel - b.vel + (a.omega * li + b.omega * lj).cross(n);
    let (mi, mj) = (a.mass, b.mass);
    let input = ContactInput {
        normal: n,
        overlap,
        rel_velocity: rel,
        r_eff: ri * rj / (ri + rj),
        m_eff: mi * mj / (mi + mj),
        m_particle: 0.5 * (mi + mj),
        props: *tables.pair(a.material, b.material),
    };
    let out = model.evaluate(&input, xi, dt);
    acc[0] += out.slip_energy;
    acc[1] += out.stiffening_energy;
    let w = n.cross(out.tangential);
    ContactForce {
        force: out.force,
        torque: [w * li, w * lj],
        stiffness: out.stiffness,
        damping: out.damping_force,
    }
}

/// Force of wall `w` on sphere `i`; adds (slip, dashpot) energies to `acc`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wall_force(
    model: &ContactModel,
    tables: &PropTables,
    ps: &Kin,
    walls: &WallSet,
    i: usize,
    w: usize,
    xi: &mut History,
    dt: f64,
    acc: &mut [f64; 2],
) -> ContactForce {
    let wall = &walls.walls[w];
    let a = ps.at(i);
    let ri = a.radius;
    let gap = wall.distance(a.pos);
    let n = -wall.normal;
    if !wall.active || gap >= ri {
        if xi.k_t != 0.0 {
            let rel = a.vel - wall.velocity + (a.omega * ri).cross(n);
            acc[1] += model.release(xi, n, rel, dt);
        }
        return ContactForce::default();
    }
    let overlap = ri - gap;
    let li = ri - overlap;
    let rel = a.vel - wall.velocity + (a.omega * li).cross(n);
    let m = a.mass;
    let input = ContactInput {
        normal: n,
        overlap,
        rel_velocity: rel,
        r_eff: ri,
        m_eff: m,
        m_particle: m,
        props: *tables.wall(a.material, wall.material),
    };
    let out = model.evaluate(&input, xi, dt);
    acc[0] += out.slip_energy;
    acc[1] += out.stiffening_energy;
    ContactForce {
        force: out.force,
        torque: [n.cross(out.tangential) * li, Vec3::ZERO],
        stiffness: out.stiffness,
        damping: out.damping_force,
    }
}
