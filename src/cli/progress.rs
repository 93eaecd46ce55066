//! The long commands' progress on stderr: a progress bar on a terminal (a status line every
//! 30 s otherwise) and one line per finished phase.

use grainfall::io::monitors::Output;
use grainfall::protocol::prepare::PreparationReport;
use grainfall::protocol::{Monitor, PhaseReport, Progress, Protocol};
use grainfall::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use std::time::{Duration, Instant};

/// Progress bar and phase log.
pub struct ProgressLog {
    bar: ProgressBar,
    phase: String,
    root_l: f64,
    /// Off a terminal the bar is silent; a status line goes to the log every 30 s instead.
    log_every: Option<Duration>,
    last_log: Instant,
}

impl ProgressLog {
    /// A bar for a run whose real-equivalent time is t / `root_l`.
    pub fn new(root_l: f64) -> ProgressLog {
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>20} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        ProgressLog {
            bar,
            phase: String::new(),
            root_l,
            log_every: log_every(),
            last_log: Instant::now(),
        }
    }
}

/// Seconds between status lines off a terminal: $GRAINFALL_LOG_EVERY_S when set (0: one line at
/// every equilibrium check, to follow a phase's unbalanced force ratio), else 30; on a terminal
/// the bar, unless the variable is set.
fn log_every() -> Option<Duration> {
    let set = std::env::var("GRAINFALL_LOG_EVERY_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0);
    match set {
        Some(s) => Some(Duration::from_secs_f64(s)),
        None => {
            (!std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| Duration::from_secs(30))
        }
    }
}

impl<P: Protocol> Monitor<P> for ProgressLog {
    fn progress(&mut self, p: &Progress, sim: &Simulation) {
        if p.phase != self.phase {
            self.phase = p.phase.to_string();
            self.bar.reset();
            self.bar.set_prefix(p.phase.to_string());
        }
        self.bar.set_length(p.max_steps);
        self.bar.set_position(p.steps);
        let rate = self.bar.per_sec();
        let msg = format!(
            "{rate:.0} steps/s, t = {:.3} s (real {:.4} s), ratio {:.3e}",
            sim.time,
            sim.time / self.root_l,
            p.ratio
        );
        if let Some(every) = self.log_every {
            if self.last_log.elapsed() >= every {
                self.last_log = Instant::now();
                eprintln!(
                    "  {}: {} of at most {} steps, {msg}",
                    p.phase, p.steps, p.max_steps
                );
            }
        }
        self.bar.set_message(msg);
    }

    fn phase_done(&mut self, r: &PhaseReport) {
        let stress = |s: Option<f64>| s.map(kpa).unwrap_or_else(|| "-".into());
        self.bar.suspend(|| {
            eprintln!(
                "phase {:<20} {:>8} steps {:>8.1} s wall  ratio {:.2e}{}  top {}  floor {} ({})  packing {:.3}  coordination {:.2}",
                r.name,
                r.steps,
                r.wall_clock_s,
                r.ratio,
                if r.reached { "" } else { " (step limit hit)" },
                stress(r.top_stress_kpa),
                stress(r.floor_stress_kpa),
                if r.weight_stress_kpa.abs() < 5e-4 {
                    "no gravity yet".to_string()
                } else {
                    format!("weight {}", kpa(r.weight_stress_kpa))
                },
                r.packing_fraction,
                r.coordination
            )
        });
    }

    fn finished(&mut self, _sim: &Simulation, _result: &P::Result) -> grainfall::Result<()> {
        self.bar.finish_and_clear();
        Ok(())
    }
}

impl<P: Protocol> Output<P> for ProgressLog {}

/// A stress in kPa with three decimals, never `-0.000`.
pub fn kpa(v: f64) -> String {
    let v = if v.abs() < 5e-4 { 0.0 } else { v };
    format!("{v:.3} kPa")
}

/// Prints the preparation's figures against the paper's (`material`: the scenario's base;
/// `top_stress_kpa`: its phase-1 target, None for a fixed top wall).
pub fn print_preparation(rep: &PreparationReport, material: &str, top_stress_kpa: Option<f64>) {
    let (p1, p2) = match material {
        "steel" => (0.625, 0.447),
        _ => (0.302, 0.215),
    };
    eprintln!(
        "prepared in {:.0} s: height {:.1} mm, packing {:.3}; floor {} against the weight {} ({:.1}%)",
        rep.wall_clock_s,
        rep.height_mm,
        rep.packing_fraction,
        kpa(rep.floor_stress_kpa),
        kpa(rep.weight_stress_kpa),
        100.0 * rep.floor_stress_kpa / rep.weight_stress_kpa
    );
    let how = match top_stress_kpa {
        Some(t) => format!(
            "the top wall pressed to {t} kPa and held it, then the packing relaxed under the stopped wall; the paper reports {p1} and {p2} kPa, which these samples are not expected to keep (README: where the preparation departs from the paper)"
        ),
        None => format!(
            "the top wall stayed at the prism height; the paper reports {p1} and {p2} kPa"
        ),
    };
    eprintln!(
        "  top-wall stress after phase 1 {}, after phase 2 {}: {how}",
        kpa(rep.top_stress_phase1_kpa),
        kpa(rep.top_stress_phase2_kpa)
    );
}
