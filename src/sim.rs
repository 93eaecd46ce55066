//! [`Simulation`]: the sets (materials, particles, walls, contacts), the step parameters and the
//! pipeline, behind one handle that protocols drive through its public API.

use crate::contact::{ContactModel, ContactSet};
use crate::error::{Error, Result};
use crate::material::Material;
use crate::math::Vec3;
use crate::particles::ParticleSet;
use crate::pipeline::{EnergyLedger, Pipeline, Sets, StepParams};
use crate::team::{Crew, Team};
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};

/// Default time step as a fraction of the Rayleigh time.
pub const DEFAULT_DT_FRACTION: f64 = 0.2;
/// Default Verlet skin as a fraction of the largest radius.
pub const DEFAULT_SKIN_FRACTION: f64 = 0.1;

/// A DEM simulation: state plus the machinery that steps it.
///
/// The public fields are the state. After editing particles or walls by hand between steps,
/// call [`Simulation::invalidate`] so that forces (and, for geometry changes, the neighbour
/// list) are recomputed before the next step.
#[derive(Serialize, Deserialize)]
pub struct Simulation {
    /// Material table; particles refer to it by index.
    pub materials: Vec<Material>,
    /// The spheres.
    pub particles: ParticleSet,
    /// The walls.
    pub walls: WallSet,
    /// Contact list with tangential history and neighbour-list state.
    pub contacts: ContactSet,
    /// Time step, gravity, contact law, skin.
    pub params: StepParams,
    /// Dissipated energy and wall work accumulated so far.
    pub ledger: EnergyLedger,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    forces_stale: bool,
    /// Adaptive time step, when on (a run setting, not state: not stored in sample files).
    #[serde(skip)]
    pub adaptive: Option<crate::timestep::AdaptiveDt>,
    /// Smallest and largest dt used since the adaptive step was switched on, s.
    #[serde(skip)]
    pub dt_range: Option<(f64, f64)>,
    #[serde(skip)]
    pipeline: Pipeline,
    #[serde(skip)]
    team: Team,
}

impl Clone for Simulation {
    fn clone(&self) -> Self {
        Simulation {
            materials: self.materials.clone(),
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            contacts: self.contacts.clone(),
            params: self.params.clone(),
            ledger: self.ledger.clone(),
            time: self.time,
            steps: self.steps,
            forces_stale: self.forces_stale,
            adaptive: self.adaptive,
            dt_range: self.dt_range,
            pipeline: self.pipeline.clone(),
            team: self.team.clone(),
        }
    }
}

impl Simulation {
    /// An empty simulation with the given contact law, gravity (m/s^2) and no time step yet
    /// (set one with [`Simulation::set_dt_fraction`] or `params.dt` once particles exist).
    pub fn new(model: ContactModel, gravity: Vec3) -> Simulation {
        Simulation {
            materials: Vec::new(),
            particles: ParticleSet::new(),
            walls: WallSet::new(),
            contacts: ContactSet::default(),
            params: StepParams {
                dt: 0.0,
                gravity,
                model,
                skin: 0.0,
                reorder: true,
                pairs: Vec::new(),
                local_damping: None,
            },
            ledger: EnergyLedger::default(),
            time: 0.0,
            steps: 0,
            forces_stale: true,
            adaptive: None,
            dt_range: None,
            pipeline: Pipeline::default(),
            team: Team::default(),
        }
    }

    /// Adds a material (validated), returning its index.
    pub fn add_material(&mut self, m: Material) -> Result<u16> {
        m.validate()?;
        if self.materials.len() >= u16::MAX as usize {
            return Err(Error::Other("too many materials".into()));
        }
        self.materials.push(m);
        Ok((self.materials.len() - 1) as u16)
    }

    /// Adds a sphere of material `material` (an index from [`Simulation::add_material`]).
    pub fn add_sphere(&mut self, pos: Vec3, radius: f64, material: u16) -> Result<usize> {
        let m = self
            .materials
            .get(material as usize)
            .ok_or_else(|| Error::param("material", material, "an index of an added material"))?
            .clone();
        let slot = self.particles.add_sphere(pos, radius, &m, material)?;
        self.invalidate();
        Ok(slot)
    }

    /// Runs the stepping on `threads` threads (0: one per available core). The result is
    /// bit-identical for any choice.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let threads = if threads == 0 {
            crate::team::available_cores()
        } else {
            threads
        };
        if threads > 1024 {
            return Err(Error::param("threads", threads, "0 ..= 1024"));
        }
        self.team = Team::new(threads);
        Ok(())
    }

    /// Number of threads the stepping runs on.
    pub fn threads(&self) -> usize {
        self.team.threads()
    }

    /// Sets the radius of sphere `slot` to `radius` (m) at its material's density (mass and
    /// inertia follow). The neighbour list is kept: growth is charged against the skin.
    pub fn set_radius(&mut self, slot: usize, radius: f64) -> Result<()> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::param("radius", radius, "radius > 0 m"));
        }
        let rho = self.materials[self.particles.material[slot] as usize].density;
        self.particles.set_radius(slot, radius, rho);
        let at_build = self
            .contacts
            .radius_at_build
            .get(slot)
            .copied()
            .unwrap_or(0.0);
        let growth = (radius - at_build).max(0.0);
        if growth > self.contacts.radius_growth {
            self.contacts.radius_growth = growth;
        }
        if self.contacts.skin > 0.0 && growth > 0.25 * self.contacts.skin {
            self.contacts.needs_rebuild = true;
        }
        Ok(())
    }

    /// Shortest Rayleigh time over the spheres present, s (infinite when there are none).
    pub fn rayleigh_time(&self) -> f64 {
        let mut t = f64::INFINITY;
        for i in 0..self.particles.len() {
            let m = &self.materials[self.particles.material[i] as usize];
            t = t.min(m.rayleigh_time(self.particles.radius[i]));
        }
        t
    }

    /// Sets dt = `fraction` t_R (and the skin to 0.1 r_max if none is set yet). Rejects a
    /// fraction outside (0, 1] or a simulation without spheres.
    pub fn set_dt_fraction(&mut self, fraction: f64) -> Result<f64> {
        if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) {
            return Err(Error::param("dt_fraction", fraction, "0 < dt/t_R <= 1"));
        }
        let t_r = self.rayleigh_time();
        if !t_r.is_finite() {
            return Err(Error::Other("set_dt_fraction: no spheres yet".into()));
        }
        self.params.dt = fraction * t_r;
        if self.params.skin <= 0.0 {
            self.params.skin = DEFAULT_SKIN_FRACTION * self.particles.max_radius();
        }
        Ok(self.params.dt)
    }

    /// Sets dt = `fraction` t_R like [`Simulation::set_dt_fraction`], but accepts any finite
    /// fraction > 0: for stress tests of the instability detection (above about 0.3 t_R the
    /// integration is not trustworthy, above about 1 it blows up).
    pub fn set_dt_fraction_unchecked(&mut self, fraction: f64) -> Result<f64> {
        if !(fraction.is_finite() && fraction > 0.0) {
            return Err(Error::param("dt_fraction", fraction, "dt/t_R > 0"));
        }
        if fraction <= 1.0 {
            return self.set_dt_fraction(fraction);
        }
        self.set_dt_fraction(1.0)?;
        self.params.dt *= fraction;
        Ok(self.params.dt)
    }

    /// Checks that the state is self-consistent (every column as long as the particle count,
    /// indices in range, contact lists ordered, finite values): a state read from a file that
    /// passes cannot make the stepping index out of bounds. The error names what is wrong.
    pub fn validate_state(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Other(format!("inconsistent state: {m}")));
        let p = &self.particles;
        let n = p.len();
        if n > u32::MAX as usize / 2 {
            return bad(format!("{n} spheres"));
        }
        let lens = [
            ("pos", p.pos.len()),
            ("vel", p.vel.len()),
            ("omega", p.omega.len()),
            ("radius", p.radius.len()),
            ("mass", p.mass.len()),
            ("inertia", p.inertia.len()),
            ("material", p.material.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return bad(format!("particle column {name} has {len} entries, not {n}"));
            }
        }
        if !p.is_consistent() {
            return bad("the x, y and z columns of a particle vector differ in length".into());
        }
        let mut seen = vec![false; n];
        for i in 0..n {
            let id = p.id[i] as usize;
            if id >= n || seen[id] {
                return bad(format!("sphere ids are not a permutation of 0..{n}"));
            }
            seen[id] = true;
            if p.material[i] as usize >= self.materials.len() {
                return bad(format!("sphere {id} has material {}", p.material[i]));
            }
            let positive = [p.radius[i], p.mass[i], p.inertia[i]];
            if !positive.iter().all(|x| x.is_finite() && *x > 0.0) {
                return bad(format!(
                    "sphere {id} has a non-positive radius, mass or inertia"
                ));
            }
            if ![
                p.pos.get(i),
                p.vel.get(i),
                p.omega.get(i),
                p.force.get(i),
                p.torque.get(i),
            ]
            .iter()
            .all(|v| v.is_finite())
            {
                return bad(format!("sphere {id} has a non-finite value"));
            }
        }
        if !p.file_ids.is_empty() {
            if p.file_ids.len() != n {
                return bad(format!(
                    "{} packing-file ids for {n} spheres",
                    p.file_ids.len()
                ));
            }
            let mut ids = p.file_ids.clone();
            ids.sort_unstable();
            if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
                return bad(format!("packing-file id {} is given twice", w[0]));
            }
        }
        for m in &self.materials {
            m.validate()?;
        }
        for w in &self.walls.walls {
            if let crate::walls::WallMaterial::Material(k) = w.material {
                if k as usize >= self.materials.len() {
                    return bad(format!("wall {} has material {k}", w.name));
                }
            }
        }
        let nm = self.materials.len();
        if let Some(o) = self.params.pairs.iter().find(|o| {
            o.materials.iter().any(|&k| k as usize >= nm)
                || o.friction.is_some_and(|f| !(f.is_finite() && f >= 0.0))
                || o.beta
                    .is_some_and(|b| !(b.is_finite() && (0.0..=1.0).contains(&b)))
        }) {
            return bad(format!(
                "a pair override has materials {:?} (of {nm}), friction {:?}, beta {:?}",
                o.materials, o.friction, o.beta
            ));
        }
        let c = &self.contacts;
        let nw = self.walls.len();
        if c.pair_j.len() != c.pair_i.len()
            || c.pair_hist.len() != c.pair_i.len()
            || !c.pair_hist.is_consistent()
        {
            return bad("pair list columns differ in length".into());
        }
        if c.wall_w.len() != c.wall_p.len()
            || c.wall_hist.len() != c.wall_p.len()
            || !c.wall_hist.is_consistent()
        {
            return bad("wall pair list columns differ in length".into());
        }
        if c.pair_i.len() > crate::pipeline::MAX_PAIRS
            || c.wall_p.len() > crate::pipeline::MAX_WALL_PAIRS
        {
            return bad(format!(
                "{} sphere–sphere and {} sphere–wall pairs listed (at most {} and {})",
                c.pair_i.len(),
                c.wall_p.len(),
                crate::pipeline::MAX_PAIRS,
                crate::pipeline::MAX_WALL_PAIRS
            ));
        }
        if let Some(k) = (0..c.pair_i.len()).find(|&k| c.pair_j[k] as usize >= n) {
            let (i, j) = (c.pair_i[k], c.pair_j[k]);
            return bad(format!("pair {k} ({i}, {j}) is out of range"));
        }
        if let Err(crate::contact::history::OutOfOrder(k)) = c.pair_ranks() {
            let (i, j) = (c.pair_i[k], c.pair_j[k]);
            return bad(format!(
                "pair {k} ({i}, {j}) is out of order (i < j, sorted by (i, j) within each chunk of {} pairs, in at most two runs)",
                crate::contact::history::LIST_CHUNK
            ));
        }
        for k in 0..c.wall_p.len() {
            let (i, w) = (c.wall_p[k], c.wall_w[k]);
            if i as usize >= n
                || w as usize >= nw
                || (k > 0 && (c.wall_p[k - 1], c.wall_w[k - 1]) >= (i, w))
            {
                return bad(format!("wall pair {k} ({i}, {w}) is out of range or order"));
            }
        }
        if !(c.pos_at_build.is_empty() || c.pos_at_build.len() == n)
            || !(c.radius_at_build.is_empty() || c.radius_at_build.len() == n)
        {
            return bad("neighbour-list build positions do not match the spheres".into());
        }
        for w in &self.walls.walls {
            if !(w.point.is_finite() && w.normal.is_finite() && w.velocity.is_finite()) {
                return bad(format!("wall {} has a non-finite value", w.name));
            }
        }
        let pr = &self.params;
        if !(pr.dt.is_finite() && pr.dt >= 0.0 && pr.skin.is_finite() && pr.skin >= 0.0) {
            return bad("non-finite time step or skin".into());
        }
        if !(pr.gravity.is_finite() && self.time.is_finite() && c.skin.is_finite()) {
            return bad("non-finite gravity, time or skin".into());
        }
        Ok(())
    }

    /// The time step over the Rayleigh time.
    pub fn dt_over_rayleigh(&self) -> f64 {
        self.params.dt / self.rayleigh_time()
    }

    /// Tells the engine that particles, walls, gravity or materials were changed by hand:
    /// forces are recomputed and the neighbour list rebuilt before the next step.
    pub fn invalidate(&mut self) {
        self.forces_stale = true;
        self.contacts.needs_rebuild = true;
        self.pipeline.invalidate();
    }

    /// Asks only for a force re-evaluation (velocities, gravity or friction changed; no
    /// geometry change).
    pub fn invalidate_forces(&mut self) {
        self.forces_stale = true;
    }

    fn check_ready(&self) -> Result<()> {
        if !(self.params.dt.is_finite() && self.params.dt > 0.0) {
            return Err(Error::param("dt", self.params.dt, "dt > 0 s"));
        }
        if !(self.params.skin.is_finite() && self.params.skin > 0.0) {
            return Err(Error::param("skin", self.params.skin, "skin > 0 m"));
        }
        Ok(())
    }

    /// The pipeline and the sets it steps, borrowed apart.
    fn split(&mut self) -> (&mut Pipeline, Sets<'_>, &mut bool) {
        (
            &mut self.pipeline,
            Sets {
                params: &self.params,
                materials: &self.materials,
                particles: &mut self.particles,
                walls: &mut self.walls,
                contacts: &mut self.contacts,
                ledger: &mut self.ledger,
            },
            &mut self.forces_stale,
        )
    }

    /// One step; `go_on` and the error as for [`Pipeline::step`].
    fn step_inner(&mut self, crew: &Crew, go_on: &dyn Fn(&WallSet) -> bool) -> Result<()> {
        let (pipeline, sets, forces_stale) = self.split();
        pipeline.step(crew, sets, forces_stale, go_on)?;
        self.steps += 1;
        self.time += self.params.dt;
        if let Some(a) = self.adaptive {
            let (k_over_m, v2) = self.pipeline.dt_stats();
            let dt = a.next_dt(self.params.dt, k_over_m, v2);
            self.params.dt = dt;
            let (lo, hi) = self.dt_range.unwrap_or((dt, dt));
            self.dt_range = Some((lo.min(dt), hi.max(dt)));
        }
        Ok(())
    }

    /// Switches the adaptive time step on (dt bounded by `max_fraction` of the Rayleigh time)
    /// or, with None, off (dt stays where it is). Returns the settings. The next step takes
    /// the present dt (clamped to the bounds); each step then sets the one after it.
    pub fn set_adaptive_dt(
        &mut self,
        max_fraction: Option<f64>,
    ) -> Result<Option<crate::timestep::AdaptiveDt>> {
        self.adaptive = match max_fraction {
            Some(f) => Some(crate::timestep::AdaptiveDt::new(self, f)?),
            None => None,
        };
        self.pipeline.track_dt = self.adaptive.is_some();
        self.dt_range = None;
        if let Some(a) = self.adaptive {
            // Start from the bound of the fixed step's convention, then adapt.
            self.params.dt = self.params.dt.clamp(a.dt_min, a.dt_max);
            if self.params.skin <= 0.0 {
                self.params.skin = DEFAULT_SKIN_FRACTION * self.particles.max_radius();
            }
        }
        Ok(self.adaptive)
    }

    /// Runs `f` with the team's [`Crew`]; the team is taken out for the call so that `f` can
    /// borrow the rest of the simulation.
    fn with_crew<R>(&mut self, f: impl FnOnce(&mut Simulation, &Crew) -> R) -> R {
        let mut team = std::mem::take(&mut self.team);
        let r = team.scope(|crew| f(self, crew));
        self.team = team;
        r
    }

    /// Advances by one step.
    pub fn step(&mut self) -> Result<()> {
        self.run(1)
    }

    /// Advances by `n` steps. Nothing reads the state between them, so each step's gather
    /// may do the next one's drift (the same bits, one pass fewer).
    pub fn run(&mut self, n: u64) -> Result<()> {
        self.run_until(n, |_, _| false).map(|_| ())
    }

    /// Advances by up to `n` steps, stopping after the first step for which `stop` holds;
    /// `stop` is given the walls, with that step's wall forces, and the time after the step,
    /// s. Returns the number of steps taken. As in [`Simulation::run`], nothing reads the state
    /// between these steps. Fails, as every stepping call does, where a rebuild lists more
    /// pairs than the engine can index ([`crate::pipeline::MAX_PAIRS`]): the error names the
    /// count and the limit, and the state is left partway through that step (resume from the
    /// last checkpoint with fewer spheres or a smaller skin).
    pub fn run_until(&mut self, n: u64, stop: impl Fn(&WallSet, f64) -> bool) -> Result<u64> {
        self.check_ready()?;
        self.with_crew(|s, crew| {
            let mut k = 0;
            while k < n {
                k += 1;
                let time_after = s.time + s.params.dt;
                let last = k == n;
                let stopped = std::cell::Cell::new(false);
                // Between two of these steps nothing outside the engine touches the spheres.
                s.pipeline.spheres_unchanged = k > 1;
                s.step_inner(crew, &|w| {
                    let halt = stop(w, time_after);
                    stopped.set(halt);
                    !halt && !last
                })?;
                if stopped.get() {
                    break;
                }
            }
            Ok(k)
        })
    }

    /// Advances by `n` steps, calling `hook` before each (a protocol's per-step control, such as
    /// a servo); the threads are started once for all `n` steps.
    pub fn run_with<F: FnMut(&mut Simulation) + Send>(
        &mut self,
        n: u64,
        mut hook: F,
    ) -> Result<()> {
        self.check_ready()?;
        self.with_crew(|s, crew| {
            for _ in 0..n {
                hook(s);
                // The hook reads and changes the state before each step.
                s.step_inner(crew, &|_| false)?;
            }
            Ok(())
        })
    }

    /// Evaluates forces at the current state without stepping (so observers see the forces of
    /// the present configuration).
    pub fn refresh_forces(&mut self) -> Result<()> {
        self.check_ready()?;
        self.forces_stale = true;
        self.with_crew(|s, crew| {
            let (pipeline, sets, forces_stale) = s.split();
            pipeline.step_evaluate_only(crew, sets)?;
            *forces_stale = false;
            Ok(())
        })
    }

    /// Puts back what the observers read from the last force evaluation, as saved with the
    /// state (see [`crate::pipeline::ObservedForces`]); refused unless it matches the contact
    /// lists and spheres.
    pub fn restore_observed(&mut self, o: crate::pipeline::ObservedForces) -> Result<()> {
        let n = self.particles.len();
        let ok = (o.resultant.is_empty() && o.pair_forces.is_empty() && o.wall_forces.is_empty())
            || (o.resultant.len() == n
                && o.contacts_pp.len() == n
                && o.contacts_pw.len() == n
                && o.pair_forces.len() == self.contacts.pair_i.len()
                && o.wall_forces.len() == self.contacts.wall_p.len());
        if !ok {
            return Err(Error::Other(
                "inconsistent state: the saved contact forces do not match the contacts".into(),
            ));
        }
        self.pipeline.restore_observed(o);
        Ok(())
    }

    /// Chooses the instruction set of the batched contact kernels (all give the same bits);
    /// refused where this CPU lacks it. The default is the widest this CPU has.
    pub fn set_simd(&mut self, path: crate::pipeline::SimdPath) -> Result<()> {
        if !path.supported() {
            return Err(Error::param(
                "simd",
                path.name(),
                "a path this CPU supports (see SimdPath::all_supported)",
            ));
        }
        self.pipeline.simd = path;
        Ok(())
    }

    /// The instruction set the batched contact kernels use.
    pub fn simd(&self) -> crate::pipeline::SimdPath {
        self.pipeline.simd
    }

    /// Chooses whether the sphere-pair kernel is software-pipelined, whatever the law (see
    /// [`crate::pipeline::Pipelining`]: the same bits either way).
    pub fn set_pipelining(&mut self, p: crate::pipeline::Pipelining) {
        self.pipeline.pipelining = Some(p);
    }

    /// Leaves the pipelining to the default, which suits this CPU and the law
    /// ([`crate::pipeline::Pipelining::best_for`]).
    pub fn set_pipelining_auto(&mut self) {
        self.pipeline.pipelining = None;
    }

    /// Whether the sphere-pair kernel is software-pipelined with the current law.
    pub fn pipelining(&self) -> crate::pipeline::Pipelining {
        self.pipeline
            .pipelining
            .unwrap_or_else(|| crate::pipeline::Pipelining::best_for(&self.params.model))
    }

    /// Chooses whether the kernel, on one thread, also writes the sphere pairs' records into a
    /// ring that the gather reads (see [`crate::pipeline::RecordRing`]: the same bits either
    /// way; the default takes it for long lists).
    pub fn set_record_ring(&mut self, r: crate::pipeline::RecordRing) {
        self.pipeline.record_ring = r;
    }

    /// Whether the kernel writes a ring of the records for the gather.
    pub fn record_ring(&self) -> crate::pipeline::RecordRing {
        self.pipeline.record_ring
    }

    /// Chooses whether the sphere-pair kernel asks for the list's lines ahead of it (see
    /// [`crate::pipeline::ListHints`]: the same bits either way; the default takes them for
    /// long lists).
    pub fn set_list_hints(&mut self, h: crate::pipeline::ListHints) {
        self.pipeline.list_hints = h;
    }

    /// Starts timing every chunk of the steps' passes afresh (`on`), or stops (see
    /// [`crate::pipeline::ChunkClock`]): the same bits either way.
    pub fn set_chunk_times(&mut self, on: bool) {
        self.pipeline.chunk_clock = on.then(Default::default);
    }

    /// The chunks' times since [`Simulation::set_chunk_times`] turned the clock on; none while
    /// it is off.
    pub fn chunk_times(&self) -> Option<crate::pipeline::ChunkTimes> {
        self.pipeline.chunk_clock.as_ref().map(|k| k.report())
    }

    /// Whether the pair kernel asks for the list's lines ahead.
    pub fn list_hints(&self) -> crate::pipeline::ListHints {
        self.pipeline.list_hints
    }

    /// The records' ring's slots reused in turn (0: the default, 8192). Fewer give more pairs
    /// slots of their own; the bits are the same whatever the number (for tests of the ring).
    pub fn set_record_ring_reuse(&mut self, slots: usize) {
        self.pipeline.ring_reuse = slots;
        self.pipeline.invalidate();
    }

    /// Sets the most sphere–sphere pairs a step accepts (0: the engine's own limit,
    /// [`crate::pipeline::MAX_PAIRS`]; a value above it counts as it). For tests of the error
    /// that a longer list gives, which otherwise takes some 100 GB of spheres to reach.
    pub fn set_pair_limit(&mut self, pairs: usize) {
        self.pipeline.pair_limit = pairs;
    }

    /// Lets the touch marks skip work in dilute states (on by default). They change only the
    /// work, never the bits; off is for tests and benchmarks that check this.
    pub fn set_touch_marks(&mut self, on: bool) {
        self.pipeline.no_touch_marks = !on;
    }

    /// Lets the kernel fold the sphere pairs' results where every sphere has one radius (on
    /// by default: it writes and reads one record per contact instead of two). It changes
    /// only the work, never the bits; off is for tests and benchmarks that check this.
    pub fn set_folding(&mut self, on: bool) {
        self.pipeline.no_folding = !on;
    }

    /// Lets a rebuild put, within each chunk of the pair list, the pairs that touch first (on
    /// by default: the kernel then skips the others in whole blocks). It changes only the work
    /// and the list's order, never the bits of the state; off keeps the list sorted by (i, j),
    /// for tests and benchmarks that check this.
    pub fn set_pair_partition(&mut self, on: bool) {
        self.pipeline.no_partition = !on;
    }

    /// Lets the neighbour search split the spheres into size classes where radii differ by
    /// more than a factor 2 (on by default). It changes only the work, never the list or the
    /// bits; off (one grid sized by the largest sphere) is for tests and benchmarks.
    pub fn set_size_classes(&mut self, on: bool) {
        self.pipeline.one_grid = !on;
    }

    /// Read access to the pipeline's per-step buffers (contact forces, resultants, counts).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// Whether the pipeline's buffers describe the current state.
    pub fn forces_current(&self) -> bool {
        !self.forces_stale && self.pipeline.resultant.len() == self.particles.len()
    }
}
