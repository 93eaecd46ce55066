//! The state at the first floor contact: `first_contact.csv` (id, position and radius of each
//! sphere, m) and `vtk/first_contact.vtp`.

use super::{Kept, Output};
use crate::error::Result;
use crate::io::sample::write_atomic;
use crate::io::vtk::write_vtp;
use crate::protocol::{Monitor, Protocol, ResumePoint};
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

/// Header of `first_contact.csv`.
pub const HEADER: &str = "id,x_m,y_m,z_m,radius_m";

/// Writes the two files at the `first_contact` snapshot (nothing at the others).
pub struct FirstContact {
    dir: PathBuf,
    error: Kept,
}

impl FirstContact {
    /// Files into `dir` (the VTK file into `dir/vtk`, which must exist).
    pub fn new(dir: &Path) -> FirstContact {
        FirstContact {
            dir: dir.to_path_buf(),
            error: Kept::default(),
        }
    }
}

/// The spheres of `sim` as CSV: the header, then one line per sphere in slot order.
pub fn spheres_csv(sim: &Simulation) -> String {
    let mut s = format!("{HEADER}\n");
    let p = &sim.particles;
    for i in 0..p.len() {
        let q = p.pos(i);
        s += &format!(
            "{},{:.9e},{:.9e},{:.9e},{:.9e}\n",
            p.id[i], q.x, q.y, q.z, p.radius[i]
        );
    }
    s
}

impl<P: Protocol> Monitor<P> for FirstContact {
    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        if label != "first_contact" {
            return;
        }
        let r = write_vtp(&self.dir.join("vtk").join("first_contact.vtp"), sim);
        self.error.keep(r);
        let r = write_atomic(
            &self.dir.join("first_contact.csv"),
            spheres_csv(sim).as_bytes(),
        );
        self.error.keep(r);
    }
    fn checkpoint(&mut self, _point: ResumePoint<P>) -> Result<()> {
        self.error.take()
    }
    fn finished(&mut self, _sim: &Simulation, _result: &P::Result) -> Result<()> {
        self.error.take()
    }
}

impl<P: Protocol> Output<P> for FirstContact {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::monitors::tests::{small_sim, temp_dir};
    use crate::protocol::drop::DropTest;

    #[test]
    fn the_first_contact_state_is_written_once_asked() {
        let dir = temp_dir("first-contact");
        std::fs::create_dir_all(dir.join("vtk")).unwrap();
        let sim = small_sim();
        let mut m = FirstContact::new(&dir);
        Monitor::<DropTest>::snapshot(&mut m, "interval", &sim);
        assert!(!dir.join("first_contact.csv").exists());
        Monitor::<DropTest>::snapshot(&mut m, "first_contact", &sim);
        let text = std::fs::read_to_string(dir.join("first_contact.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], HEADER);
        assert_eq!(lines.len(), 1 + sim.particles.len());
        // Each line reads back as the sphere's values to the 10 digits written.
        for (i, line) in lines[1..].iter().enumerate() {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            let q = sim.particles.pos(i);
            assert_eq!(v[0], sim.particles.id[i] as f64);
            for (a, b) in [
                (v[1], q.x),
                (v[2], q.y),
                (v[3], q.z),
                (v[4], sim.particles.radius[i]),
            ] {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-3), "{a} vs {b}");
            }
        }
        assert!(dir.join("vtk/first_contact.vtp").is_file());
        Monitor::<DropTest>::finished(&mut m, &sim, &dummy_result()).unwrap();
    }

    fn dummy_result() -> crate::protocol::drop::DropResult {
        crate::io::monitors::summary::tests::result()
    }
}
