//! The run folder's outputs, one small monitor per kind of file, and a list that combines them:
//!
//! | monitor | writes |
//! |---|---|
//! | [`series::SeriesCsv`] | `series.csv`, the drop's time series |
//! | [`vtk::VtkSnapshots`] | `vtk/particles_NNNN_LABEL.vtp`, `vtk/walls_NNNN_LABEL.vtp` and their indexes `vtk/particles.pvd`, `vtk/walls.pvd` |
//! | [`first_contact::FirstContact`] | `first_contact.csv` and `vtk/first_contact.vtp` |
//! | [`summary::Summary`] | `summary.json` (the [`summary::DropSummary`] of the drop) |
//! | `plots::Plots` (feature `plots`) | `energies`, `coordination`, `profile` (.png, .svg) |
//! | [`checkpoints::Checkpoints`] | `checkpoint.bin`, wrapping the others |
//!
//! A new output is one more monitor: implement [`crate::protocol::Monitor`] for the protocol
//! whose reports it writes, and [`Output`] (its `save` only if it has to come back after a
//! resume), then add it to the [`Monitors`] list of the command.

pub mod checkpoints;
pub mod first_contact;
#[cfg(feature = "plots")]
pub mod plots;
pub mod series;
pub mod summary;
pub mod vtk;

use crate::error::{Error, Result};
use crate::io::checkpoint::OutputState;
use crate::protocol::{Monitor, PhaseReport, Progress, Protocol, ResumePoint};
use crate::sim::Simulation;

/// A monitor of the run folder. Its `save` puts what it has written so far into a checkpoint's
/// [`OutputState`], from which its constructor continues after a resume (default: nothing to
/// keep). Write errors are kept and returned from the next `checkpoint` or `finished`.
pub trait Output<P: Protocol>: Monitor<P> {
    /// Adds this output's progress to `out`.
    fn save(&self, _out: &mut OutputState) {}
    /// Asked at every point the protocol can be resumed from, with the simulation's step
    /// counter: whether this output wants to look at the state there (for a snapshot at a
    /// given time, say) without a checkpoint being written. Keep it cheap: it may be asked
    /// every step. Default: never.
    fn wants_state(&mut self, _steps: u64) -> bool {
        false
    }
    /// The state at a resumable point where some output said [`Output::wants_state`]
    /// (every output is shown it, so each checks for itself whether it is due), before a
    /// checkpoint at the same point saves the outputs' state. An error stops the protocol.
    fn look(&mut self, _point: ResumePoint<P>) -> Result<()> {
        Ok(())
    }
}

/// Several outputs as one monitor: every report goes to each, in order. A checkpoint is due
/// when any of them asks; `checkpoint` and `finished` stop at the first error.
pub struct Monitors<'a, P: Protocol> {
    list: Vec<Box<dyn Output<P> + 'a>>,
}

impl<'a, P: Protocol> Default for Monitors<'a, P> {
    fn default() -> Self {
        Monitors { list: Vec::new() }
    }
}

impl<'a, P: Protocol> Monitors<'a, P> {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// The list with `m` added at its end.
    pub fn with(mut self, m: impl Output<P> + 'a) -> Self {
        self.list.push(Box::new(m));
        self
    }

    /// Adds `m` at the end.
    pub fn push(&mut self, m: impl Output<P> + 'a) {
        self.list.push(Box::new(m));
    }
}

impl<P: Protocol> Monitor<P> for Monitors<'_, P> {
    fn progress(&mut self, p: &Progress, sim: &Simulation) {
        self.list.iter_mut().for_each(|m| m.progress(p, sim));
    }
    fn phase_done(&mut self, report: &PhaseReport) {
        self.list.iter_mut().for_each(|m| m.phase_done(report));
    }
    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        self.list.iter_mut().for_each(|m| m.snapshot(label, sim));
    }
    fn series_row(&mut self, row: &P::Row) {
        self.list.iter_mut().for_each(|m| m.series_row(row));
    }
    fn checkpoint_due(&mut self, steps: u64) -> bool {
        // Every member is asked (a policy may count its calls), so no short circuit.
        let mut due = false;
        for m in self.list.iter_mut() {
            due |= m.checkpoint_due(steps);
        }
        due
    }
    fn checkpoint(&mut self, point: ResumePoint<P>) -> Result<()> {
        self.list.iter_mut().try_for_each(|m| m.checkpoint(point))
    }
    fn finished(&mut self, sim: &Simulation, result: &P::Result) -> Result<()> {
        self.list
            .iter_mut()
            .try_for_each(|m| m.finished(sim, result))
    }
}

impl<P: Protocol> Output<P> for Monitors<'_, P> {
    fn save(&self, out: &mut OutputState) {
        self.list.iter().for_each(|m| m.save(out));
    }
    fn wants_state(&mut self, steps: u64) -> bool {
        // Every member is asked, as in `checkpoint_due`.
        let mut wants = false;
        for m in self.list.iter_mut() {
            wants |= m.wants_state(steps);
        }
        wants
    }
    fn look(&mut self, point: ResumePoint<P>) -> Result<()> {
        self.list.iter_mut().try_for_each(|m| m.look(point))
    }
}

/// The first write error of an output, kept until it can be returned.
#[derive(Debug, Default)]
pub struct Kept(Option<Error>);

impl Kept {
    /// Keeps the error of `r`, if it is the first.
    pub fn keep(&mut self, r: Result<()>) {
        if let Err(e) = r {
            self.0.get_or_insert(e);
        }
    }

    /// The kept error, if any (it is returned once).
    pub fn take(&mut self) -> Result<()> {
        self.0.take().map_or(Ok(()), Err)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::protocol::drop::{DropTest, SeriesRow};

    /// A folder under the system's temporary folder, fresh for each test.
    pub fn temp_dir(name: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("grainfall-monitors-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A few spheres resting on a floor, their forces evaluated.
    pub fn small_sim() -> Simulation {
        use crate::math::Vec3;
        let mut sim = Simulation::new(Default::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim
            .add_material(crate::material::Material::paper_aluminium())
            .unwrap();
        sim.walls
            .add(crate::walls::Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
        for k in 0..3 {
            sim.add_sphere(Vec3::new(0.01 * k as f64, 0.0, 0.004), 0.004, m)
                .unwrap();
        }
        sim.set_dt_fraction(0.2).unwrap();
        sim.run(2).unwrap();
        sim
    }

    /// A series row at time `t` (s), its energies 1 J, 2 J, ...
    pub fn row(t: f64) -> SeriesRow {
        SeriesRow {
            t_s: t,
            t_real_s: t / 1000f64.sqrt(),
            potential_j: 1.0,
            kinetic_j: 2.0,
            rotational_j: 3.0,
            total_j: 6.0,
            elastic_j: 4.0,
            damping_j: 5.0,
            friction_j: 6.0,
            coordination: 7.0,
            wall_coordination: 8.0,
            unbalanced_ratio: f64::INFINITY,
        }
    }

    /// Counts what it is told.
    #[derive(Default)]
    struct Count {
        rows: usize,
        snapshots: usize,
        asked: usize,
    }
    impl Monitor<DropTest> for &mut Count {
        fn series_row(&mut self, _: &SeriesRow) {
            self.rows += 1;
        }
        fn snapshot(&mut self, _: &str, _: &Simulation) {
            self.snapshots += 1;
        }
        fn checkpoint_due(&mut self, _: u64) -> bool {
            self.asked += 1;
            self.asked == 1
        }
    }
    impl Output<DropTest> for &mut Count {}

    #[test]
    fn a_list_hands_every_report_to_each_member() {
        let (mut a, mut b) = (Count::default(), Count::default());
        let sim = small_sim();
        {
            let mut list = Monitors::<DropTest>::new().with(&mut a).with(&mut b);
            let row = row(0.0);
            list.series_row(&row);
            list.series_row(&row);
            list.snapshot("start", &sim);
            // Due when one asks; the second is asked too.
            assert!(list.checkpoint_due(0));
            assert!(!list.checkpoint_due(1));
        }
        for c in [&a, &b] {
            assert_eq!((c.rows, c.snapshots, c.asked), (2, 1, 2));
        }
    }
}
