//! `summary.json`: what a drop measured, as one serde type ([`DropSummary`]) that writes the
//! file and reads it back (`io::results::ResultRow::from_summary`, sweeps, figures).

use super::{Kept, Output};
use crate::error::{Error, Result};
use crate::io::sample::write_atomic;
use crate::observe::state_hash;
use crate::protocol::drop::{DropResult, DropTest};
use crate::protocol::nullable;
use crate::protocol::prepare::PreparationReport;
use crate::protocol::Monitor;
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The contents of a drop's `summary.json`. Numbers that are NaN or infinite are written as
/// `null` and read back as NaN. Files of older versions without the later keys read with
/// their defaults.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DropSummary {
    /// Test name.
    pub test: String,
    /// Material name.
    pub material: String,
    /// Damping model keyword.
    pub damping: String,
    /// Damping ratio of the drop.
    #[serde(deserialize_with = "nullable::f64")]
    pub beta: f64,
    /// Drop height, mm.
    #[serde(deserialize_with = "nullable::f64")]
    pub h0_mm: f64,
    /// Sphere friction coefficient of the drop (its first material's; a mixture's others are
    /// in its scenario). None in files of versions that did not record it.
    #[serde(default)]
    pub friction: Option<f64>,
    /// Rolling friction coefficient of the drop (its first material's; it acts only with a
    /// rolling resistance model). None in files of versions that did not record it.
    #[serde(default)]
    pub rolling_friction: Option<f64>,
    /// Number of spheres.
    pub particles: usize,
    /// Final height by the column rule, mm.
    #[serde(deserialize_with = "nullable::f64")]
    pub h_f_mm: f64,
    /// Final height by the (highest + lowest)/2 rule, mm.
    #[serde(deserialize_with = "nullable::f64")]
    pub h_f_surface_mm: f64,
    /// Solid fraction over A h_f.
    #[serde(deserialize_with = "nullable::f64")]
    pub packing_fraction: f64,
    /// Solid fraction of the interior region (None: too small a sample).
    pub packing_fraction_interior: Option<f64>,
    /// Steps of the drop.
    pub steps: u64,
    /// Time step, s.
    #[serde(default, deserialize_with = "nullable::f64")]
    pub dt_s: f64,
    /// Time step over the Rayleigh time.
    #[serde(default, deserialize_with = "nullable::f64")]
    pub dt_over_rayleigh: f64,
    /// Whether the time step was adaptive.
    #[serde(default)]
    pub adaptive_dt: bool,
    /// Smallest and largest time step used, s.
    #[serde(default)]
    pub dt_range_s: [Option<f64>; 2],
    /// Simulated time of the drop, s.
    #[serde(default, deserialize_with = "nullable::f64")]
    pub sim_time_s: f64,
    /// Real-equivalent time of the drop, s.
    #[serde(default, deserialize_with = "nullable::f64")]
    pub real_time_s: f64,
    /// Simulated time of the first floor contact, s.
    #[serde(default)]
    pub first_floor_contact_s: Option<f64>,
    /// Real-equivalent time of the first floor contact, s.
    pub first_floor_contact_real_s: Option<f64>,
    /// Largest kinetic energy during the drop, J.
    #[serde(deserialize_with = "nullable::f64")]
    pub max_kinetic_j: f64,
    /// Potential energy at the first floor contact, J.
    pub potential_at_first_contact_j: Option<f64>,
    /// Kinetic energy at the first floor contact, J.
    pub kinetic_at_first_contact_j: Option<f64>,
    /// Unbalanced force ratio at the end.
    #[serde(default, deserialize_with = "nullable::f64")]
    pub final_ratio: f64,
    /// Whether the ratio target was reached.
    pub reached_target: bool,
    /// Seed of the sample's random placement (None in files that lack it).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Whether the safety time limit was hit.
    #[serde(default)]
    pub hit_max_time: bool,
    /// Wall-clock time of the drop, s.
    #[serde(deserialize_with = "nullable::f64")]
    pub wall_clock_s: f64,
    /// Hash of the final state (hex), equal for runs that ended bit-identical.
    #[serde(default)]
    pub state_hash: String,
    /// The sample's preparation report.
    #[serde(default)]
    pub preparation: PreparationReport,
    /// Version of grainfall that wrote the file.
    #[serde(default)]
    pub grainfall_version: String,
    /// A polydisperse or mixed sample's grading (drawn against requested), column rule and
    /// segregation (absent for one size and one material).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<crate::protocol::drop::SampleReport>,
}

impl DropSummary {
    /// The summary of drop `result`, ending in state `sim`, of a sample placed with `seed` and
    /// prepared as `preparation`.
    pub fn new(
        result: &DropResult,
        sim: &Simulation,
        seed: u64,
        preparation: &PreparationReport,
    ) -> DropSummary {
        let r = result.clone();
        DropSummary {
            test: r.test,
            material: r.material,
            damping: r.damping,
            beta: r.beta,
            h0_mm: r.h0_mm,
            friction: sim.materials.first().map(|m| m.friction),
            rolling_friction: sim.materials.first().map(|m| m.rolling_friction),
            particles: r.particles,
            h_f_mm: r.h_f_mm,
            h_f_surface_mm: r.h_f_surface_mm,
            packing_fraction: r.packing_fraction,
            packing_fraction_interior: r.packing_fraction_interior,
            steps: r.steps,
            dt_s: r.dt_s,
            dt_over_rayleigh: r.dt_over_rayleigh,
            adaptive_dt: r.adaptive_dt,
            dt_range_s: [Some(r.dt_min_s), Some(r.dt_max_s)],
            sim_time_s: r.sim_time_s,
            real_time_s: r.real_time_s,
            first_floor_contact_s: r.first_floor_contact_s,
            first_floor_contact_real_s: r.first_floor_contact_real_s,
            max_kinetic_j: r.max_kinetic_j,
            potential_at_first_contact_j: r.potential_at_first_contact_j,
            kinetic_at_first_contact_j: r.kinetic_at_first_contact_j,
            final_ratio: r.final_ratio,
            reached_target: r.reached_target,
            seed: Some(seed),
            hit_max_time: r.hit_max_time,
            wall_clock_s: r.wall_clock_s,
            state_hash: format!("{:016x}", state_hash(sim)),
            preparation: preparation.clone(),
            grainfall_version: env!("CARGO_PKG_VERSION").into(),
            sample: r.sample,
        }
    }

    /// The file's text: pretty JSON, keys as serde_json orders a map.
    pub fn to_json(&self) -> Result<String> {
        // Through a JSON value, so keys and non-finite numbers come out as they always have.
        serde_json::to_value(self)
            .and_then(|v| serde_json::to_string_pretty(&v))
            .map_err(|e| Error::Other(format!("cannot encode summary.json: {e}")))
    }

    /// Reads a summary from its JSON value; `source` names the file in errors.
    pub fn from_value(v: &serde_json::Value, source: &str) -> Result<DropSummary> {
        DropSummary::deserialize(v).map_err(|e| Error::Other(format!("{source}: {e}")))
    }
}

/// Writes `summary.json` when the drop has finished.
pub struct Summary {
    path: PathBuf,
    seed: u64,
    preparation: PreparationReport,
    error: Kept,
}

impl Summary {
    /// Writes `dir/summary.json` at the end, for a sample placed with `seed` and prepared as
    /// `preparation`.
    pub fn new(dir: &Path, seed: u64, preparation: PreparationReport) -> Summary {
        Summary {
            path: dir.join("summary.json"),
            seed,
            preparation,
            error: Kept::default(),
        }
    }
}

impl Monitor<DropTest> for Summary {
    fn finished(&mut self, sim: &Simulation, result: &DropResult) -> Result<()> {
        self.error.take()?;
        let s = DropSummary::new(result, sim, self.seed, &self.preparation);
        write_atomic(&self.path, s.to_json()?.as_bytes())
    }
}

impl Output<DropTest> for Summary {}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::io::monitors::tests::{small_sim, temp_dir};

    /// A drop result with every kind of value: finite, None, infinite.
    pub fn result() -> DropResult {
        DropResult {
            test: "T".into(),
            material: "aluminium".into(),
            contact: String::new(),
            damping: "paper".into(),
            beta: 0.002,
            h0_mm: 425.0,
            particles: 3,
            h_f_mm: 12.5,
            h_f_surface_mm: 12.75,
            packing_fraction: 0.6,
            packing_fraction_interior: None,
            steps: 1000,
            dt_s: 1e-5,
            dt_over_rayleigh: 0.2,
            adaptive_dt: false,
            dt_min_s: 1e-5,
            dt_max_s: 1e-5,
            sim_time_s: 0.01,
            real_time_s: 0.01 / 1000f64.sqrt(),
            first_floor_contact_s: Some(0.005),
            first_floor_contact_real_s: Some(0.005 / 1000f64.sqrt()),
            max_kinetic_j: 1.5e-3,
            potential_at_first_contact_j: Some(2e-3),
            kinetic_at_first_contact_j: None,
            final_ratio: f64::INFINITY,
            reached_target: false,
            hit_max_time: true,
            wall_clock_s: 0.25,
            sample: None,
        }
    }

    /// The 30 keys of summary.json, as the drop has written them since the file existed.
    const KEYS: [&str; 32] = [
        "test",
        "material",
        "damping",
        "beta",
        "h0_mm",
        "friction",
        "rolling_friction",
        "particles",
        "h_f_mm",
        "h_f_surface_mm",
        "packing_fraction",
        "packing_fraction_interior",
        "steps",
        "dt_s",
        "dt_over_rayleigh",
        "adaptive_dt",
        "dt_range_s",
        "sim_time_s",
        "real_time_s",
        "first_floor_contact_s",
        "first_floor_contact_real_s",
        "max_kinetic_j",
        "potential_at_first_contact_j",
        "kinetic_at_first_contact_j",
        "final_ratio",
        "reached_target",
        "seed",
        "hit_max_time",
        "wall_clock_s",
        "state_hash",
        "preparation",
        "grainfall_version",
    ];

    #[test]
    fn the_summary_has_its_keys_and_reads_back() {
        let dir = temp_dir("summary");
        let sim = small_sim();
        let prep = PreparationReport {
            prism_height_phase1_mm: f64::NAN,
            ..Default::default()
        };
        let mut m = Summary::new(&dir, 7, prep);
        let r = result();
        m.finished(&sim, &r).unwrap();
        let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        let mut want: Vec<&str> = KEYS.to_vec();
        let mut got: Vec<&str> = keys.iter().map(|k| k.as_str()).collect();
        want.sort();
        got.sort();
        assert_eq!(got, want);
        assert_eq!(v["dt_range_s"], serde_json::json!([1e-5, 1e-5]));
        assert_eq!(v["final_ratio"], serde_json::Value::Null);
        assert_eq!(v["seed"], 7);
        assert_eq!(v["state_hash"], format!("{:016x}", state_hash(&sim)));
        assert_eq!(
            v["preparation"]["prism_height_phase1_mm"],
            serde_json::Value::Null
        );
        // Read back: the nulls come back as NaN, the rest as written.
        let s = DropSummary::from_value(&v, "summary.json").unwrap();
        assert!(s.final_ratio.is_nan() && s.preparation.prism_height_phase1_mm.is_nan());
        assert_eq!((s.h_f_mm, s.seed, s.steps), (12.5, Some(7), 1000));
        assert_eq!(s.kinetic_at_first_contact_j, None);
        // The results table reads the same file through this type.
        let row = crate::io::results::ResultRow::from_summary(&v, "summary.json").unwrap();
        assert_eq!((row.h_f_mm, row.steps, row.seed), (12.5, 1000, Some(7)));
        assert!(row.kinetic_at_first_contact_j.is_nan());
        assert_eq!(
            row.first_floor_contact_real_s,
            r.first_floor_contact_real_s.unwrap()
        );
        // The drop's friction is its first material's; files without it read as None.
        assert_eq!(v["friction"], sim.materials[0].friction);
        assert_eq!(row.friction, sim.materials[0].friction);
        let mut old = v.clone();
        old.as_object_mut().unwrap().remove("friction");
        let s = DropSummary::from_value(&old, "summary.json").unwrap();
        assert_eq!(s.friction, None);
        // A missing key the results need is named.
        let mut w = v.clone();
        w.as_object_mut().unwrap().remove("h_f_mm");
        let e = DropSummary::from_value(&w, "x/summary.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x/summary.json") && e.contains("h_f_mm"), "{e}");
    }
}
