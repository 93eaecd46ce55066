//! VTK snapshots: `vtk/particles_NNNN_LABEL.vtp` (the spheres) and `vtk/walls_NNNN_LABEL.vtp`
//! (the walls, each plane clipped to the container as one polygon) at every snapshot a protocol
//! asks for and at given real-equivalent times (`LABEL` `time`), and the ParaView indexes
//! `vtk/particles.pvd` and `vtk/walls.pvd` (rewritten at every checkpoint and at the end).
//! Open both in ParaView to see the spheres in their box.

use super::{Kept, Output};
use crate::error::{Error, Result};
use crate::io::checkpoint::OutputState;
use crate::io::vtk::{write_vtp, write_walls_vtp, PvdIndex};
use crate::protocol::{Monitor, Progress, Protocol, ResumePoint};
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

/// Writes the snapshots of a run into `DIR/vtk/` and their index. Times in the index are
/// real-equivalent seconds since the `start` snapshot (the drop's release), as in
/// `series.csv`.
///
/// With [`VtkSnapshots::at_real_times`] it also writes a snapshot (`LABEL` `time`) at each of
/// the given times: at the first resumable point of the protocol (the drop stops there for
/// its outputs and checks, at least every `checks.every_steps` steps) whose time is no more
/// than half a step before it, unless another snapshot (start, interval, first contact) comes
/// first at such a time, which then serves it. Resumable points are seen through
/// [`Output::wants_state`] and [`Output::look`], which change nothing in the run.
pub struct VtkSnapshots {
    dir: PathBuf,
    pvd: PvdIndex,
    snapshots: u32,
    t0_s: f64,
    root_l: f64,
    error: Kept,
    /// The times still to write, real-equivalent s since the release, latest first.
    pending: Vec<f64>,
    /// The last state seen: its step counter, real-equivalent time since the release (s) and
    /// step (real-equivalent s), to tell when the next time is near (None after a resume
    /// until a state is seen).
    seen: Option<(u64, f64, f64)>,
}

impl VtkSnapshots {
    /// Snapshots into `dir/vtk` (created), continuing the index of `restored`; `root_l` is the
    /// square root of the mass-scaling factor (real-equivalent time = t / root_l).
    pub fn create(dir: &Path, restored: &OutputState, root_l: f64) -> Result<VtkSnapshots> {
        let dir = dir.join("vtk");
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::Other(format!("cannot create {}: {e}", dir.display())))?;
        Ok(VtkSnapshots {
            dir,
            pvd: restored.pvd.clone(),
            snapshots: restored.snapshots,
            t0_s: restored.t0_s,
            root_l,
            error: Kept::default(),
            pending: Vec::new(),
            seen: None,
        })
    }

    /// Also writes a snapshot at each of `times_real_s` (real-equivalent s since the release;
    /// any order, repeats ignored). After a resume, the times the restored index already
    /// reached count as written.
    pub fn at_real_times(mut self, times_real_s: &[f64]) -> VtkSnapshots {
        let mut t: Vec<f64> = times_real_s
            .iter()
            .copied()
            .filter(|t| t.is_finite())
            .collect();
        t.sort_by(|a, b| b.total_cmp(a));
        t.dedup();
        self.pending = t;
        if let Some(last) = self.pvd.entries().iter().map(|e| e.0).reduce(f64::max) {
            // Exactly reached ones go now; those within half a step once the step is known.
            self.pending.retain(|&t| t > last);
        }
        self
    }

    /// The real-equivalent time since the release of `sim`, s.
    fn real_time(&self, sim: &Simulation) -> f64 {
        (sim.time - self.t0_s) / self.root_l
    }

    /// Remembers `sim` as the last state seen, and drops the pending times that a snapshot
    /// of it, if `written`, serves.
    fn see(&mut self, sim: &Simulation, written: bool) {
        let t = self.real_time(sim);
        let half_step = 0.5 * sim.params.dt / self.root_l;
        let resumed = self.seen.is_none();
        self.seen = Some((sim.steps, t, sim.params.dt / self.root_l));
        if written {
            while self.pending.last().is_some_and(|&p| p <= t + half_step) {
                self.pending.pop();
            }
        } else if resumed {
            // The first state after a resume: a restored snapshot within half a step of a
            // time served it.
            let last = self.pvd.entries().iter().map(|e| e.0).reduce(f64::max);
            if let Some(last) = last {
                while self.pending.last().is_some_and(|&p| p <= last + half_step) {
                    self.pending.pop();
                }
            }
        }
    }

    fn write(&mut self, label: &str, sim: &Simulation) {
        let name = format!("particles_{:04}_{label}.vtp", self.snapshots);
        self.snapshots += 1;
        let r = write_vtp(&self.dir.join(&name), sim)
            .and_then(|()| write_walls_vtp(&self.dir.join(walls_file(&name)), sim));
        self.pvd.push(self.real_time(sim), name);
        self.error.keep(r);
    }

    /// The index so far.
    pub fn index(&self) -> &PvdIndex {
        &self.pvd
    }

    /// The walls' index: the spheres' entries with `walls_` for `particles_` (the two series
    /// share numbers, labels and times, so a checkpoint keeps only the spheres' index).
    pub fn walls_index(&self) -> PvdIndex {
        let mut walls = PvdIndex::new();
        for (t, name) in self.pvd.entries() {
            walls.push(*t, walls_file(name));
        }
        walls
    }

    fn write_index(&mut self) -> Result<()> {
        self.error.take()?;
        self.pvd.write(&self.dir.join("particles.pvd"))?;
        self.walls_index().write(&self.dir.join("walls.pvd"))
    }
}

/// The walls' snapshot beside a spheres' snapshot `particles_NNNN_LABEL.vtp`.
fn walls_file(particles: &str) -> String {
    match particles.strip_prefix("particles_") {
        Some(rest) => format!("walls_{rest}"),
        None => format!("walls_{particles}"),
    }
}

impl<P: Protocol> Monitor<P> for VtkSnapshots {
    fn progress(&mut self, _p: &Progress, sim: &Simulation) {
        if !self.pending.is_empty() {
            self.see(sim, false);
        }
    }
    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        if label == "start" {
            self.t0_s = sim.time;
        }
        self.write(label, sim);
        self.see(sim, true);
    }
    fn checkpoint(&mut self, _point: ResumePoint<P>) -> Result<()> {
        self.write_index()
    }
    fn finished(&mut self, _sim: &Simulation, _result: &P::Result) -> Result<()> {
        self.write_index()
    }
}

impl<P: Protocol> Output<P> for VtkSnapshots {
    fn save(&self, out: &mut OutputState) {
        out.pvd = self.pvd.clone();
        out.snapshots = self.snapshots;
        out.t0_s = self.t0_s;
    }
    fn wants_state(&mut self, steps: u64) -> bool {
        let Some(&next) = self.pending.last() else {
            return false;
        };
        match self.seen {
            // After a resume: look once to learn the time.
            None => true,
            // The step is the one of the last state seen: exact for a fixed step, and an
            // adaptive one is checked in `look`.
            Some((s0, t0, dt)) => t0 + steps.saturating_sub(s0) as f64 * dt >= next - 0.5 * dt,
        }
    }
    fn look(&mut self, point: ResumePoint<P>) -> Result<()> {
        let sim = point.sim;
        // First the state is seen (after a resume this drops the times already served) ...
        self.see(sim, false);
        let t = self.real_time(sim);
        let half_step = 0.5 * sim.params.dt / self.root_l;
        // ... then it is written if the next time has come.
        if self.pending.last().is_some_and(|&p| t >= p - half_step) {
            self.write("time", sim);
            self.see(sim, true);
        }
        self.error.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::monitors::tests::{small_sim, temp_dir};
    use crate::protocol::drop::DropTest;

    #[test]
    fn snapshots_are_numbered_and_indexed_from_the_release() {
        let dir = temp_dir("vtk");
        let mut sim = small_sim();
        let mut v = VtkSnapshots::create(&dir, &OutputState::default(), 10.0).unwrap();
        let t0 = sim.time;
        Monitor::<DropTest>::snapshot(&mut v, "start", &sim);
        sim.run(3).unwrap();
        Monitor::<DropTest>::snapshot(&mut v, "final", &sim);
        v.write_index().unwrap();
        let names: Vec<&str> = v.index().entries().iter().map(|e| e.1.as_str()).collect();
        assert_eq!(
            names,
            ["particles_0000_start.vtp", "particles_0001_final.vtp"]
        );
        assert_eq!(v.index().entries()[0].0, 0.0);
        assert_eq!(v.index().entries()[1].0, (sim.time - t0) / 10.0);
        for n in names {
            let text = std::fs::read_to_string(dir.join("vtk").join(n)).unwrap();
            assert!(text.contains("NumberOfPoints=\"3\""), "{n}");
        }
        let pvd = std::fs::read_to_string(dir.join("vtk/particles.pvd")).unwrap();
        assert!(pvd.contains("particles_0001_final.vtp"), "{pvd}");
        // The walls beside them: the same numbers, labels and times.
        let walls = std::fs::read_to_string(dir.join("vtk/walls.pvd")).unwrap();
        assert!(walls.contains(r#"file="walls_0000_start.vtp""#), "{walls}");
        assert!(walls.contains(r#"file="walls_0001_final.vtp""#), "{walls}");
        assert_eq!(
            walls.replace("walls_", "particles_"),
            pvd,
            "the two indexes differ only in their file names"
        );
        let floor = std::fs::read_to_string(dir.join("vtk/walls_0001_final.vtp")).unwrap();
        assert!(floor.contains(r#"NumberOfPolys="1""#), "{floor}");
        // Resumed: the numbering and the release time go on.
        let mut out = OutputState::default();
        Output::<DropTest>::save(&v, &mut out);
        let mut w = VtkSnapshots::create(&dir, &out, 10.0).unwrap();
        Monitor::<DropTest>::snapshot(&mut w, "interval", &sim);
        assert_eq!(w.index().entries()[2].1, "particles_0002_interval.vtp");
        assert_eq!(w.index().entries()[2].0, (sim.time - t0) / 10.0);
    }

    fn state() -> crate::protocol::drop::DropState {
        crate::protocol::drop::DropState {
            steps: 0,
            max_steps: 0,
            first_contact: None,
            max_kinetic_j: 0.0,
            ratio: 0.0,
            reached: false,
            ledger0: Default::default(),
            t_start_s: 0.0,
            wall_clock_s: 0.0,
            guard: crate::guard::Guard::new(Default::default()),
            adaptive_max_fraction: None,
            dt_range_s: (0.0, 0.0),
            dt_start_s: 0.0,
            heights_before: Vec::new(),
        }
    }

    /// Steps `sim` by 2 to `until` steps after the release (`s0`), showing `v` every
    /// resumable point that it wants.
    fn step_to(v: &mut VtkSnapshots, sim: &mut Simulation, s0: u64, until: u64) {
        let st = state();
        while sim.steps < s0 + until {
            sim.run(2).unwrap();
            if Output::<DropTest>::wants_state(v, sim.steps) {
                let point = ResumePoint {
                    sim: &*sim,
                    state: &st,
                };
                Output::<DropTest>::look(v, point).unwrap();
            }
        }
    }

    #[test]
    fn snapshots_at_given_times_come_at_the_first_point_after_and_resume() {
        let dir = temp_dir("vtk-times");
        let mut sim = small_sim();
        let root_l = 10.0;
        let dt = sim.params.dt / root_l;
        // 0 is served by the start; 5.2 steps (twice) at step 6, the first resumable point
        // no more than half a step before it; 11.6 steps at 12; 1000 s never comes.
        let times = [5.2 * dt, 0.0, 11.6 * dt, 5.2 * dt, 1e3];
        let mut v = VtkSnapshots::create(&dir, &OutputState::default(), root_l)
            .unwrap()
            .at_real_times(&times);
        let s0 = sim.steps;
        Monitor::<DropTest>::snapshot(&mut v, "start", &sim);
        step_to(&mut v, &mut sim, s0, 12);
        let names: Vec<&str> = v.index().entries().iter().map(|e| e.1.as_str()).collect();
        assert_eq!(
            names,
            [
                "particles_0000_start.vtp",
                "particles_0001_time.vtp",
                "particles_0002_time.vtp"
            ]
        );
        let t: Vec<f64> = v.index().entries().iter().map(|e| e.0).collect();
        for (got, steps) in t.iter().zip([0.0, 6.0, 12.0]) {
            assert!(
                (got - steps * dt).abs() < 1e-9 * dt.max(*got),
                "{got} vs {steps} steps"
            );
        }
        // Resumed from here: 12.3 steps was served by the snapshot at 12 (half a step);
        // 14 and 16.4 come at 14 and 16; nothing is written twice.
        let mut out = OutputState::default();
        Output::<DropTest>::save(&v, &mut out);
        let mut w = VtkSnapshots::create(&dir, &out, root_l)
            .unwrap()
            .at_real_times(&[0.0, 5.2 * dt, 11.6 * dt, 12.3 * dt, 14.0 * dt, 16.4 * dt]);
        step_to(&mut w, &mut sim, s0, 20);
        let names: Vec<&str> = w.index().entries().iter().map(|e| e.1.as_str()).collect();
        assert_eq!(names.len(), 5, "{names:?}");
        assert_eq!(
            names[3..],
            ["particles_0003_time.vtp", "particles_0004_time.vtp"]
        );
        let t: Vec<f64> = w.index().entries().iter().map(|e| e.0).collect();
        assert!(
            (t[3] - 14.0 * dt).abs() < 1e-9 && (t[4] - 16.0 * dt).abs() < 1e-9,
            "{t:?}"
        );
        for n in names {
            assert!(dir.join("vtk").join(n).is_file(), "{n}");
        }
    }
}
