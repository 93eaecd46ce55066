//! The run folder's plots (feature `plots`): `energies`, `coordination` and `profile`, each as
//! .png and .svg, drawn when the drop has finished.

use super::Output;
use crate::error::Result;
use crate::io::checkpoint::OutputState;
use crate::io::plot::{self, Plot, RefLine, Series, Style};
use crate::observe::measure_height;
use crate::protocol::drop::{DropResult, DropSettings, DropTest, SeriesRow};
use crate::protocol::Monitor;
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

/// Keeps the series rows and draws the plots into the run folder at the end.
pub struct Plots {
    dir: PathBuf,
    settings: DropSettings,
    rows: Vec<SeriesRow>,
}

impl Plots {
    /// Plots of the drop with `settings` into `dir`, continuing from the rows of `restored`.
    pub fn new(dir: &Path, settings: &DropSettings, restored: &OutputState) -> Plots {
        Plots {
            dir: dir.to_path_buf(),
            settings: settings.clone(),
            rows: restored.series_rows.clone(),
        }
    }
}

impl Monitor<DropTest> for Plots {
    fn series_row(&mut self, row: &SeriesRow) {
        self.rows.push(*row);
    }
    fn finished(&mut self, sim: &Simulation, result: &DropResult) -> Result<()> {
        draw_plots(sim, &self.settings, result, &self.rows, &self.dir)
    }
}

impl Output<DropTest> for Plots {}

/// Draws `plot` to `stem` (.png and .svg).
fn save_plot(plot: &Plot, stem: &Path) -> Result<()> {
    plot::save(plot, stem)?;
    Ok(())
}

/// The run folder's plots: `energies` (every energy term of series.csv, the first floor
/// contact marked), `coordination` (from the prepared state at the release) and `profile` (the
/// top layer with h_f by both rules).
pub fn draw_plots(
    sim: &Simulation,
    s: &DropSettings,
    result: &DropResult,
    rows: &[SeriesRow],
    out: &Path,
) -> Result<()> {
    let col = |f: fn(&SeriesRow) -> f64, label: &str| Series {
        label: label.into(),
        points: rows.iter().map(|r| (r.t_real_s, f(r))).collect(),
    };
    let time = "real-equivalent time since release (s)";
    let contact: Vec<RefLine> = result
        .first_floor_contact_real_s
        .map(|t| RefLine {
            label: format!("first floor contact, t = {t:.4} s"),
            vertical: true,
            at: t,
        })
        .into_iter()
        .collect();
    let energies = [
        col(|r| r.potential_j, "potential"),
        col(|r| r.kinetic_j, "kinetic (translation)"),
        col(|r| r.rotational_j, "kinetic (rotation)"),
        col(|r| r.total_j, "total = potential + kinetic"),
        col(|r| r.elastic_j, "elastic (contact springs)"),
        col(|r| r.damping_j, "dissipated by damping"),
        col(|r| r.friction_j, "dissipated by friction"),
    ];
    // The paper's damping acts on the absolute velocity of every sphere that touches another,
    // so a sample falling as a packed body loses energy before it meets the floor.
    let mut note = String::new();
    if let (Some(t), Some(first)) = (result.first_floor_contact_real_s, rows.first()) {
        let before = rows.iter().take_while(|r| r.t_real_s <= t).last();
        if let Some(b) = before.filter(|_| first.total_j > 0.0) {
            let loss = (first.total_j - b.total_j) / first.total_j;
            if loss > 1e-3 {
                let why = if s.damping_name.starts_with("paper")
                    || s.damping_name.starts_with("mass")
                {
                    "the paper's damping acts on the absolute velocity of every sphere that touches another, and in free fall the spheres still touch one another"
                } else {
                    "damping and friction act in the contacts the falling spheres still have"
                };
                note = format!(
                    "Free fall (release to first floor contact): the total energy loses {:.1}% of its value at the release before any impact, {:.1} points of it to damping: {why}.",
                    100.0 * loss,
                    100.0 * b.damping_j / first.total_j
                );
            }
        }
    }
    save_plot(
        &Plot {
            title: &format!(
                "{}: energies after the release ({} damping, beta {}, h0 {} mm)",
                s.name, s.damping_name, s.beta, s.h0_mm
            ),
            x_label: time,
            y_label: "energy (J)",
            series: &energies,
            style: Style::Line,
            lines: &contact,
            note: &note,
            ..Default::default()
        },
        &out.join("energies"),
    )?;
    let coord = [
        col(|r| r.coordination, "sphere-sphere contacts"),
        col(|r| r.wall_coordination, "sphere-wall contacts"),
    ];
    let note = match rows.first() {
        Some(r) if r.t_real_s == 0.0 => format!(
            "t = 0 is the prepared sample at its release: {:.2} sphere-sphere contacts per sphere (the support no longer counts among the walls).",
            r.coordination
        ),
        _ => String::new(),
    };
    save_plot(
        &Plot {
            title: &format!("{}: coordination number after the release", s.name),
            x_label: time,
            y_label: "contacts per sphere",
            series: &coord,
            style: Style::Line,
            lines: &contact,
            note: &note,
            ..Default::default()
        },
        &out.join("coordination"),
    )?;
    let diameter = s.diameter;
    let hr = measure_height(sim, s.prism.floor(), 0.0, diameter);
    let top = [Series {
        label: format!(
            "top of the highest sphere of each column ({})",
            hr.top_layer.len()
        ),
        points: hr
            .top_layer
            .iter()
            .map(|t| (t.0 * 1e3, t.2 * 1e3))
            .collect(),
    }];
    let heights = [
        RefLine {
            label: format!("h_f, column rule: {:.2} mm", hr.h_f * 1e3),
            vertical: false,
            at: hr.h_f * 1e3,
        },
        RefLine {
            label: format!("h_f, surface rule: {:.2} mm", hr.h_f_surface * 1e3),
            vertical: false,
            at: hr.h_f_surface * 1e3,
        },
    ];
    let note = format!(
        "Column rule: the {:.0} x {:.0} mm floor is divided into square columns one sphere diameter ({:.1} mm) wide; the sphere with the highest top in each column is in the top layer (dots), and h_f is the mean height of their tops above the floor. Surface rule: (highest + lowest top-layer top) / 2, as the experiments measured. Spheres of all depths y are drawn against x.",
        s.prism.width * 1e3,
        s.prism.depth * 1e3,
        diameter * 1e3
    );
    save_plot(
        &Plot {
            title: &format!(
                "{}: top layer after the drop, and h_f by both rules",
                s.name
            ),
            x_label: "x (mm)",
            y_label: "height of the sphere top above the floor, z + r (mm)",
            series: &top,
            style: Style::Points,
            lines: &heights,
            note: &note,
            ..Default::default()
        },
        &out.join("profile"),
    )?;
    if let Some(g) = s.grading.as_ref().filter(|g| !g.components.is_empty()) {
        draw_grading(sim, g, &s.name, out)?;
    }
    Ok(())
}

/// `grading`: the sample's grading curve, the mass fraction passing each diameter, drawn
/// (from the spheres) against requested (from the scenario's distribution).
fn draw_grading(
    sim: &Simulation,
    g: &crate::protocol::drop::GradingSettings,
    name: &str,
    out: &Path,
) -> Result<()> {
    let mut d: Vec<f64> = sim.particles.radius.iter().map(|r| 2.0 * r).collect();
    d.sort_by(f64::total_cmp);
    let total: f64 = d.iter().map(|x| x * x * x).sum();
    let mut acc = 0.0;
    let mut drawn = Vec::with_capacity(d.len());
    for &x in &d {
        acc += x * x * x;
        drawn.push((x * 1e3, 100.0 * acc / total));
    }
    let (lo, hi) = g
        .components
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), c| {
            let (a, b) = c.law.limits();
            (l.min(a), h.max(b))
        });
    let at: Vec<f64> = (0..=200)
        .map(|k| lo + (hi - lo) * k as f64 / 200.0)
        .collect();
    let requested: Vec<(f64, f64)> = at
        .iter()
        .zip(crate::psd::requested_mass_passing(&g.components, &at))
        .map(|(x, f)| (x * 1e3, 100.0 * f))
        .collect();
    let series = [
        Series {
            label: "requested (the scenario's distribution)".into(),
            points: requested,
        },
        Series {
            label: format!("drawn ({} spheres)", d.len()),
            points: drawn,
        },
    ];
    let note = format!(
        "Mass fraction of the sample in spheres of at most each diameter (a lab's grading curve: fractions by mass). h_f: {}.",
        g.column_rule
    );
    save_plot(
        &Plot {
            title: &format!("{name}: grading curve, drawn against requested"),
            x_label: "sphere diameter (mm)",
            y_label: "mass passing (%)",
            series: &series,
            style: Style::Line,
            note: &note,
            ..Default::default()
        },
        &out.join("grading"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::monitors::summary::tests::result;
    use crate::io::monitors::tests::{row, small_sim, temp_dir};

    #[test]
    fn the_three_plots_are_drawn_at_the_end() {
        let dir = temp_dir("plots");
        let sim = small_sim();
        let settings = crate::io::scenario::Scenario::default()
            .drop_settings()
            .unwrap();
        let mut p = Plots::new(&dir, &settings, &OutputState::default());
        for k in 0..5 {
            p.series_row(&row(k as f64 * 0.01));
        }
        p.finished(&sim, &result()).unwrap();
        for stem in ["energies", "coordination", "profile"] {
            for ext in ["png", "svg"] {
                let f = dir.join(format!("{stem}.{ext}"));
                let n = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
                assert!(n > 1000, "{} has {n} bytes", f.display());
            }
        }
    }
}
