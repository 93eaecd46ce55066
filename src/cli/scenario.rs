//! `grainfall scenario init` and `grainfall scenario check`: a complete, commented scenario file
//! to start from, and a check of a file with its resolved settings.
//!
//! The comments (each key's unit, default, range and meaning, each section's introduction)
//! come from the reference tables of docs/guide.md ("Scenario files"), compiled in, so they are
//! the guide's own words; `tests/docs_links.rs` keeps those tables in step with the code's keys
//! and defaults, and `tests/scenario_cli.rs` checks that every key is written and that the file
//! loads back to its preset.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use grainfall::io::scenario::{paper, Scenario};
use std::path::PathBuf;

/// The user guide, whose "Scenario files" tables document every key.
const GUIDE: &str = include_str!("../../docs/guide.md");

/// `grainfall scenario`.
#[derive(Args)]
pub struct ScenarioArgs {
    #[command(subcommand)]
    command: ScenarioCommand,
}

#[derive(Subcommand)]
enum ScenarioCommand {
    /// Write a complete scenario file: every section and key with its value, and as comments
    /// its meaning, unit, default and allowed range. It loads back to exactly the preset.
    Init(InitArgs),
    /// Check a scenario file (or paper:SA, paper:TA3b, ...) and print its resolved settings:
    /// the derived ones (Rayleigh time, time step in s, damping, contact options) and every
    /// key's value.
    Check(CheckArgs),
}

#[derive(Args)]
struct InitArgs {
    /// The scenario to write: paper:SA, paper:SS, a paper test (paper:TA3b), demo or default
    /// (the code's defaults, what an empty file gives).
    #[arg(long, default_value = "paper:SA")]
    preset: String,
    /// Write the file here (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace `--out` if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct CheckArgs {
    /// The scenario file (or paper:SA, paper:SS, paper:TA3b, ...).
    file: String,
    /// Print only the resolved scenario as TOML (every key, defaults filled in).
    #[arg(long)]
    toml: bool,
}

/// Runs `grainfall scenario ...`.
pub fn scenario_cmd(a: ScenarioArgs) -> Result<()> {
    match a.command {
        ScenarioCommand::Init(a) => init_cmd(a),
        ScenarioCommand::Check(a) => check_cmd(a),
    }
}

fn init_cmd(a: InitArgs) -> Result<()> {
    let sc = paper::preset(&a.preset).map_err(|e| anyhow::anyhow!(e))?;
    let text = annotated_toml(&sc, &a.preset)?;
    // What is written must read back as the preset: say so here rather than hand out a file
    // that does not.
    let back = Scenario::from_str_named(&text, "(scenario init output)")?;
    if let Some(d) = back.first_difference(&sc) {
        bail!("internal error: the written scenario reads back different at {d}");
    }
    match a.out {
        None => print!("{text}"),
        Some(path) => {
            if path.exists() && !a.force {
                bail!(
                    "{} exists (give --force to replace it, or another --out)",
                    path.display()
                );
            }
            std::fs::write(&path, &text)
                .with_context(|| format!("cannot write {}", path.display()))?;
            eprintln!(
                "wrote {} (preset {}); check it with `grainfall scenario check {}`, run it with `grainfall run {}`",
                path.display(),
                a.preset,
                path.display(),
                path.display()
            );
        }
    }
    Ok(())
}

fn check_cmd(a: CheckArgs) -> Result<()> {
    let sc = super::study::load_scenario(&a.file)?;
    // The ranges that only a protocol's settings check (materials, contact options).
    sc.preparation_settings()?;
    sc.drop_settings()?;
    let resolved = toml::to_string(&sc).context("cannot write the resolved scenario")?;
    if a.toml {
        print!("{resolved}");
        return Ok(());
    }
    println!("{}: a valid scenario, '{}'", a.file, sc.name);
    println!();
    print!("{}", summary(&sc)?);
    println!();
    println!("# The resolved scenario: every key, defaults filled in (unset options left out).");
    print!("{resolved}");
    Ok(())
}

/// A number in a short form: 4 significant digits, in exponent form when very large or small.
fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{x:.3e}");
        // 2.600e10 -> 2.6e10
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// The derived settings of a valid scenario, one per line.
fn summary(sc: &Scenario) -> Result<String> {
    let m = sc.material()?;
    let drop = sc.drop_settings()?;
    let p = &sc.particles;
    let ph = &sc.physics;
    let table = sc.extended_table()?;
    let smallest = p.radius_mm * (1.0 - p.radius_spread) * 1e-3;
    let smallest_initial = p.initial_radius_mm * (1.0 - p.radius_spread) * 1e-3;
    let (t_r, t_r0) = match &table {
        Some(t) => {
            let (lo, f) = if t.components.is_empty() {
                (smallest, p.initial_radius_mm / p.radius_mm)
            } else {
                let lo = t
                    .components
                    .iter()
                    .map(|c| 0.5 * c.law.limits().0)
                    .fold(f64::INFINITY, f64::min);
                (lo, sc.initial_radius_fraction())
            };
            let t_r = t.materials[..t.sphere_materials]
                .iter()
                .map(|m| m.rayleigh_time(lo))
                .fold(f64::INFINITY, f64::min);
            (t_r, t_r * f)
        }
        None => (m.rayleigh_time(smallest), m.rayleigh_time(smallest_initial)),
    };
    let dt = ph.dt_fraction * t_r;
    let real = |t: f64| sc.real_time(t);
    let c = &sc.container;
    let mut rows: Vec<(&str, String)> = Vec::new();
    rows.push((
        "material",
        format!(
            "{}: G {} Pa, nu {}, density {} kg/m^3, friction {} (preparation phase 1: {}), rolling friction {}",
            m.name,
            num(m.shear_modulus),
            num(m.poisson),
            num(m.density),
            num(m.friction),
            num(sc.material.friction_preparation),
            num(m.rolling_friction)
        ),
    ));
    if let Some(t) = &table {
        rows.clear();
        for (k, m) in t.materials.iter().enumerate() {
            rows.push((
                if k < t.sphere_materials {
                    "material"
                } else {
                    "wall material"
                },
                format!(
                    "{}: E {} Pa (G {} Pa), nu {}, density {} kg/m^3, friction {}, rolling friction {}",
                    m.name,
                    num(m.young()),
                    num(m.shear_modulus),
                    num(m.poisson),
                    num(m.density),
                    num(m.friction),
                    num(m.rolling_friction)
                ),
            ));
        }
        for o in &drop.pairs {
            let n = |k: u16| t.materials[k as usize].name.clone();
            rows.push((
                "pair",
                format!(
                    "{}-{}: friction {}, beta {}",
                    n(o.materials[0]),
                    n(o.materials[1]),
                    o.friction.map(num).unwrap_or_else(|| "mixed".into()),
                    o.beta.map(num).unwrap_or_else(|| "the drop's".into())
                ),
            ));
        }
    }
    rows.push((
        "walls",
        match (c.wall.as_str(), sc.wall_material()) {
            ("rigid", _) => "rigid".to_string(),
            (_, Some(grainfall::walls::WallMaterial::Material(_))) => {
                format!("of {} (mixed with each sphere material)", c.wall)
            }
            _ => "of the spheres' material".to_string(),
        },
    ));
    if let Some(g) = drop.grading.as_ref().filter(|g| !g.components.is_empty()) {
        let pct = |q| grainfall::psd::requested_mass_percentile(&g.components, q) * 1e3;
        rows.push((
            "spheres",
            format!(
                "{} in {} size classes or components (fractions by mass): d10 {} mm, d50 {} mm, d90 {} mm by mass; placed at {} of their final radius, seed {}",
                p.count,
                g.components.len(),
                num(pct(0.1)),
                num(pct(0.5)),
                num(pct(0.9)),
                num(sc.initial_radius_fraction()),
                p.seed
            ),
        ));
        rows.push(("h_f", g.column_rule.clone()));
    } else {
        rows.push((
            "spheres",
            format!(
                "{} of radius {} mm (spread {}), placed at radius {} mm, seed {}",
                p.count,
                num(p.radius_mm),
                num(p.radius_spread),
                num(p.initial_radius_mm),
                p.seed
            ),
        ));
    }
    rows.push((
        "prism",
        format!(
            "{} x {} x {} mm{}",
            num(c.width_mm),
            num(c.depth_mm),
            num(c.height_mm),
            match sc.preparation.top_stress_kpa {
                Some(t) => format!(
                    " (top wall pressed to {} kPa in phase 1: the height is an outcome)",
                    num(t)
                ),
                None => " (top wall fixed in phase 1)".to_string(),
            }
        ),
    ));
    rows.push((
        "Rayleigh time",
        format!(
            "t_R = {} s for the smallest final sphere ({} s at placement)",
            num(t_r),
            num(t_r0)
        ),
    ));
    rows.push((
        "time step",
        format!(
            "dt = {} t_R = {} s (real-equivalent {} s; {} s while the spheres grow){}",
            num(ph.dt_fraction),
            num(dt),
            num(real(dt)),
            num(ph.dt_fraction * t_r0),
            if sc.timestep.adaptive {
                format!(
                    "; the drop adapts it, at most {} t_R",
                    num(sc.timestep.max_fraction)
                )
            } else {
                String::new()
            }
        ),
    ));
    rows.push((
        "gravity",
        format!(
            "{} m/s^2 along -z; mass scaling L = {} (real-equivalent time t / {})",
            num(ph.gravity_m_s2),
            num(ph.mass_scaling),
            num(ph.mass_scaling.sqrt())
        ),
    ));
    rows.push((
        "damping",
        format!(
            "drop: {}, beta {}; preparation: {}, beta {}",
            ph.damping,
            num(ph.beta),
            ph.damping_preparation.as_deref().unwrap_or(&ph.damping),
            num(ph.beta_preparation)
        ),
    ));
    rows.push((
        "contact options",
        format!(
            "{}{}",
            drop.contact.describe(),
            if drop.contact.is_paper() {
                " (the paper's law)"
            } else {
                ""
            }
        ),
    ));
    rows.push((
        "drop",
        format!(
            "from h0 = {} mm; ends when the unbalanced force ratio < {} and the kinetic energy < {} of its peak, at the latest after {} s real-equivalent",
            num(sc.drop.h0_mm),
            num(sc.drop.ratio_target),
            num(sc.drop.kinetic_fraction),
            num(sc.drop.max_real_time_s)
        ),
    ));
    rows.push((
        "threads",
        if ph.threads == 0 {
            "automatic (one per 1000 spheres, at most one per core)".to_string()
        } else {
            ph.threads.to_string()
        },
    ));
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    Ok(rows
        .iter()
        .map(|(k, v)| format!("  {k:width$}  {v}\n"))
        .collect())
}

/// One key's documentation: the cells of its row in the guide.
#[derive(Clone, Debug, Default)]
pub struct KeyDoc {
    pub unit: String,
    pub default: String,
    pub range: String,
    pub meaning: String,
}

/// One section's documentation: its introduction and its keys, in the guide's order.
#[derive(Clone, Debug, Default)]
pub struct SectionDoc {
    /// `""` for the top-level keys.
    pub name: String,
    pub intro: String,
    pub keys: Vec<(String, KeyDoc)>,
}

/// Markdown made plain for a TOML comment: links become their text, code spans lose their
/// backticks, `\|` becomes `|`.
fn plain(md: &str) -> String {
    let s = md.replace("\\|", "|").replace("**", "");
    let mut out = String::with_capacity(s.len());
    let mut rest = s.as_str();
    while let Some(k) = rest.find('[') {
        out.push_str(&rest[..k]);
        let after = &rest[k + 1..];
        match after.find("](") {
            Some(e) if !after[..e].contains('[') => {
                let text = &after[..e];
                let tail = &after[e + 2..];
                match tail.find(')') {
                    Some(c) => {
                        // a link to another page of docs/ names the page from the repository
                        let target = &tail[..c];
                        if text.ends_with(".md") && !target.contains("://") {
                            out.push_str("docs/");
                        }
                        out.push_str(text);
                        rest = &tail[c + 1..];
                    }
                    None => {
                        out.push('[');
                        rest = after;
                    }
                }
            }
            _ => {
                out.push('[');
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out.replace('`', "")
}

/// The guide's scenario reference: one entry per section heading under "## Scenario files"
/// (`### Top-level keys` and ``### `[section]` ``), in the guide's order.
pub fn guide_sections(guide: &str) -> Vec<SectionDoc> {
    let mut out: Vec<SectionDoc> = Vec::new();
    let mut inside = false;
    let mut in_table = false;
    for line in guide.lines() {
        if line.starts_with("## ") {
            inside = line.trim() == "## Scenario files";
            continue;
        }
        if !inside {
            continue;
        }
        if let Some(h) = line.strip_prefix("### ") {
            let h = h.trim();
            let name = if h == "Top-level keys" {
                Some(String::new())
            } else {
                h.strip_prefix("`[")
                    .and_then(|r| r.strip_suffix("]`"))
                    .map(str::to_string)
            };
            match name {
                Some(name) => out.push(SectionDoc {
                    name,
                    ..Default::default()
                }),
                None => {
                    // another kind of subsection: not a key table
                    inside = false;
                }
            }
            in_table = false;
            continue;
        }
        let Some(sec) = out.last_mut() else { continue };
        let t = line.trim();
        if t.starts_with('|') {
            in_table = true;
            if t.starts_with("|---") {
                continue;
            }
            let cells: Vec<String> = t
                .replace("\\|", "\u{1}")
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().replace('\u{1}', "\\|"))
                .collect();
            let key = cells[0].trim_matches('`').to_string();
            if key == "key" || cells.len() < 5 {
                continue;
            }
            sec.keys.push((
                key,
                KeyDoc {
                    unit: plain(&cells[1]),
                    default: plain(&cells[2]),
                    range: plain(&cells[3]),
                    meaning: plain(&cells[4..].join(" | ")),
                },
            ));
        } else if !in_table && !t.is_empty() {
            if !sec.intro.is_empty() {
                sec.intro.push(' ');
            }
            sec.intro.push_str(t);
        }
    }
    for s in &mut out {
        s.intro = plain(&s.intro);
    }
    out
}

/// `text` as `# ` comment lines of at most about 96 characters.
fn comment(text: &str, out: &mut String) {
    let mut line = String::from("#");
    for word in text.split_whitespace() {
        if line.chars().count() + 1 + word.chars().count() > 96 && line != "#" {
            out.push_str(&line);
            out.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line.push_str(word);
    }
    if line != "#" {
        out.push_str(&line);
        out.push('\n');
    }
}

/// The value an unset option takes in `sc`, where the code can say it (shown on the
/// commented-out line).
fn unset_value(sc: &Scenario, section: &str, key: &str) -> Option<toml::Value> {
    let m = sc.material().ok();
    let f = |x: f64| Some(toml::Value::Float(x));
    match (section, key) {
        ("material", "shear_modulus_pa") => f(m?.shear_modulus),
        ("material", "poisson") => f(m?.poisson),
        ("material", "density_kg_m3") => f(m?.density),
        ("material", "friction") => f(m?.friction),
        ("material", "rolling_friction") => f(m?.rolling_friction),
        ("physics", "damping_preparation") => Some(toml::Value::String(sc.physics.damping.clone())),
        ("physics", "tangential_beta") => f(sc.physics.beta),
        ("physics", "gamma_roll") => f(0.0),
        _ => None,
    }
}

/// The comment block of one key.
fn key_comment(doc: Option<&KeyDoc>, out: &mut String) {
    match doc {
        Some(d) => {
            comment(&d.meaning, out);
            let mut facts = Vec::new();
            if !d.unit.is_empty() {
                facts.push(format!("unit {}", d.unit));
            }
            facts.push(format!("default {}", d.default));
            if !d.range.is_empty() {
                facts.push(format!("allowed {}", d.range));
            }
            comment(&facts.join("; "), out);
        }
        None => comment("(not documented in docs/guide.md)", out),
    }
}

/// The scenario `sc` as a complete TOML file: every section and key in the guide's order with
/// its value (an unset option commented out), and as comments the guide's introduction of each
/// section and each key's meaning, unit, default and range. `preset` names it in the header.
pub fn annotated_toml(sc: &Scenario, preset: &str) -> Result<String> {
    let docs = guide_sections(GUIDE);
    // Every key, unset options as nulls (as tests/docs_links.rs enumerates them) ...
    let keys = serde_json::to_value(sc)?;
    let serde_json::Value::Object(keys) = keys else {
        bail!("a scenario serializes as a table")
    };
    // ... and the values as TOML writes them.
    let toml::Value::Table(values) = toml::Value::try_from(sc)? else {
        bail!("a scenario serializes as a table")
    };
    let mut out = String::new();
    comment(
        &format!(
            "grainfall scenario file: the preset {preset}, written by `grainfall scenario init` (grainfall {}).",
            env!("CARGO_PKG_VERSION")
        ),
        &mut out,
    );
    comment(
        "Every section and key is here with its value. The comments give each key's meaning, \
         unit, default (what an absent key takes) and allowed range, from the user guide \
         (docs/guide.md, \"Scenario files\"). A file names only what it changes: delete what \
         you keep at its default. A key commented out is unset, and its default applies; \
         remove the '#' to set it.",
        &mut out,
    );
    comment(
        "Lengths are in mm (keys ending _mm), stresses in kPa (_kpa), everything else SI. \
         Real-equivalent time is simulated time over sqrt(physics.mass_scaling).",
        &mut out,
    );
    comment(
        "Check a file with `grainfall scenario check FILE`; run it with `grainfall run FILE`.",
        &mut out,
    );
    let doc_of = |section: &str| docs.iter().find(|d| d.name == section);
    // Sections in the guide's order, then any the guide lacks (in the code's order).
    let mut sections: Vec<String> = vec![String::new()];
    for d in &docs {
        if !d.name.is_empty() && keys.get(&d.name).is_some_and(|v| v.is_object()) {
            sections.push(d.name.clone());
        }
    }
    for (k, v) in &keys {
        if v.is_object() && !sections.contains(k) {
            sections.push(k.clone());
        }
    }
    for section in &sections {
        let (fields, vals): (Vec<(String, bool)>, Option<&toml::Table>) = if section.is_empty() {
            (
                keys.iter()
                    .filter(|(_, v)| !v.is_object())
                    .map(|(k, v)| (k.clone(), v.is_null()))
                    .collect(),
                Some(&values),
            )
        } else {
            let Some(serde_json::Value::Object(o)) = keys.get(section) else {
                continue;
            };
            (
                o.iter().map(|(k, v)| (k.clone(), v.is_null())).collect(),
                values.get(section).and_then(|v| v.as_table()),
            )
        };
        let doc = doc_of(section);
        if !section.is_empty() {
            out.push_str(&format!("\n[{section}]\n"));
        }
        if let Some(d) = doc {
            if !d.intro.is_empty() {
                comment(&d.intro, &mut out);
            }
        }
        // Keys in the guide's order, then any it lacks.
        let mut order: Vec<&(String, bool)> = Vec::new();
        if let Some(d) = doc {
            for (k, _) in &d.keys {
                if let Some(f) = fields.iter().find(|f| &f.0 == k) {
                    order.push(f);
                }
            }
        }
        for f in &fields {
            if !order.iter().any(|o| o.0 == f.0) {
                order.push(f);
            }
        }
        for (key, is_null) in order {
            out.push('\n');
            key_comment(
                doc.and_then(|d| d.keys.iter().find(|k| &k.0 == key).map(|k| &k.1)),
                &mut out,
            );
            let value = vals.and_then(|t| t.get(key));
            match (value, is_null) {
                (Some(v), false) => out.push_str(&format!("{key} = {v}\n")),
                _ => match unset_value(sc, section, key) {
                    Some(v) => out.push_str(&format!("# {key} = {v}    (unset: it takes this)\n")),
                    None => out.push_str(&format!("# {key} =    (unset)\n")),
                },
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_is_made_plain() {
        assert_eq!(
            plain("damping model ([physics.md](physics.md#damping)), `tsuji` \\| x"),
            "damping model (docs/physics.md), tsuji | x"
        );
        assert_eq!(plain("each radius in [−1, 1]"), "each radius in [−1, 1]");
    }

    #[test]
    fn the_guide_has_every_section_the_code_has() {
        let docs = guide_sections(GUIDE);
        let names: Vec<&str> = docs.iter().map(|d| d.name.as_str()).collect();
        for s in ["", "material", "particles", "physics", "checks", "timestep"] {
            assert!(names.contains(&s), "{s}: {names:?}");
        }
        let physics = docs.iter().find(|d| d.name == "physics").unwrap();
        let (_, beta) = physics.keys.iter().find(|k| k.0 == "beta").unwrap();
        assert_eq!(
            (beta.default.as_str(), beta.range.as_str()),
            ("0.002", "0 ≤ β ≤ 1")
        );
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(num(2.6e10), "2.6e10");
        assert_eq!(num(0.002), "0.002");
        assert_eq!(num(130.0), "130");
        assert_eq!(num(1.2345678e-6), "1.235e-6");
        assert_eq!(num(0.34), "0.34");
    }
}
