//! VTK snapshots: `vtk/particles_NNNN_LABEL.vtp` (the spheres) and `vtk/walls_NNNN_LABEL.vtp`
//! (the walls, each plane clipped to the container as one polygon) at every snapshot a protocol
//! asks for, and the ParaView indexes `vtk/particles.pvd` and `vtk/walls.pvd` (rewritten at
//! every checkpoint and at the end). Open both in ParaView to see the spheres in their box.

use super::{Kept, Output};
use crate::error::{Error, Result};
use crate::io::checkpoint::OutputState;
use crate::io::vtk::{write_vtp, write_walls_vtp, PvdIndex};
use crate::protocol::{Monitor, Protocol, ResumePoint};
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

/// Writes the snapshots of a run into `DIR/vtk/` and their index. Times in the index are
/// real-equivalent seconds since the `start` snapshot (the drop's release), as in
/// `series.csv`.
pub struct VtkSnapshots {
    dir: PathBuf,
    pvd: PvdIndex,
    snapshots: u32,
    t0_s: f64,
    root_l: f64,
    error: Kept,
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
        })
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
    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        if label == "start" {
            self.t0_s = sim.time;
        }
        let name = format!("particles_{:04}_{label}.vtp", self.snapshots);
        self.snapshots += 1;
        let r = write_vtp(&self.dir.join(&name), sim)
            .and_then(|()| write_walls_vtp(&self.dir.join(walls_file(&name)), sim));
        self.pvd.push((sim.time - self.t0_s) / self.root_l, name);
        self.error.keep(r);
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
}
