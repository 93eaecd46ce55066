//! The state at the first floor contact: `first_contact.csv` (id, position and radius of each
//! sphere, m) and `vtk/first_contact.vtp`.

use super::{Kept, Output};
use crate::error::Result;
use crate::io::sample::write_atomic;
use crate::io::table;
use crate::io::vtk::write_vtp;
use crate::protocol::{Monitor, Protocol, ResumePoint};
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One line of `first_contact.csv`: a sphere's id, position and radius (its fields are the
/// columns).
#[derive(Serialize, Deserialize)]
struct SphereLine {
    id: u32,
    #[serde(with = "table::sci9")]
    x_m: f64,
    #[serde(with = "table::sci9")]
    y_m: f64,
    #[serde(with = "table::sci9")]
    z_m: f64,
    #[serde(with = "table::sci9")]
    radius_m: f64,
}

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
    let p = &sim.particles;
    let rows: Vec<SphereLine> = (0..p.len())
        .map(|i| {
            let q = p.pos(i);
            SphereLine {
                id: p.id[i],
                x_m: q.x,
                y_m: q.y,
                z_m: q.z,
                radius_m: p.radius[i],
            }
        })
        .collect();
    table::to_string(&rows)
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
        assert_eq!(lines[0], "id,x_m,y_m,z_m,radius_m");
        assert_eq!(lines.len(), 1 + sim.particles.len());
        // The text the hand-written writer gave: `{:.9e}` numbers.
        let q = sim.particles.pos(0);
        assert_eq!(
            lines[1],
            format!(
                "{},{:.9e},{:.9e},{:.9e},{:.9e}",
                sim.particles.id[0], q.x, q.y, q.z, sim.particles.radius[0]
            )
        );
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
