//! The particle-impact benchmark of Chung & Ooi (2011, "Benchmark tests for verifying discrete
//! element modelling codes at particle impact level", Granular Matter 13: 643–656): eight
//! impacts of one or two spheres, each compared with theory and with the paper's curves.
//!
//! What each test is compared with:
//!
//! - **Theory** (pass/fail, tolerance 1%): Hertz's closed-form impact (tests 1–2); the input
//!   restitution (test 3); in the gross-sliding regime, the rigid-body impulse solution of an
//!   oblique impact with Coulomb friction (tests 4–8). In gross sliding the tangential impulse
//!   is mu times the normal one, J_t = mu (1 + e) m* Vn, whatever the contact's compliance, so
//!   with R the striker's radius and the contact point's slip u = Vt + R W (all relative):
//!   Vt' = Vt - mu (1+e) Vn (m*/m), R W' = R W - (5/2) mu (1+e) Vn (m*/m),
//!   u' = u - (7/2) mu (1+e) Vn. The regime holds when u/(mu Vn) > psi_g (see [`psi_gross`]).
//! - **Shape checks** (pass/fail) in the sticking and micro-slip regime, where no closed form
//!   exists: the bounds derived in [`psi_gross`] and [`shape_checks_test4`].
//! - **The paper's curves** (digitised, `tests/data/chung_ooi/`): reported, with the Kratos
//!   measure of deviation (sum |sim - ref| / sum |ref|), but not pass/fail: a digitised point
//!   carries about 1% of its axis span of reading error, and in the sticking regime the paper's
//!   codes use other tangential laws than grainfall's simplified Mindlin spring.
//!
//! The protocol runs impacts only; it writes no file (the command line writes the CSV, plots,
//! JSON and HTML from the [`Validation`] it returns).

use crate::contact::{ContactOptions, DampingModel};
use crate::error::{Error, Result};
use crate::material::{Material, PairProps};
use crate::protocol::impact::{beta_for_restitution, run_impact, ImpactResult, ImpactSpec, Target};
use crate::walls::WallMaterial;
use serde::{Deserialize, Serialize};

/// Name of the reference in every row compared with the paper's curves.
pub const PAPER: &str = "Chung & Ooi (2011), digitised (Kratos DEMApplication tests)";
/// Name of the rigid-body reference.
pub const RIGID: &str = "rigid-body impulse theory (gross sliding)";
/// Name of the Hertz reference.
pub const HERTZ: &str = "Hertz theory";

/// Which tests to run and how densely.
#[derive(Clone, Debug)]
pub struct ValidateOptions {
    /// Test numbers (1..=8), in the order to run.
    pub tests: Vec<u32>,
    /// A CI-sized subset: fewer angles, spins and restitutions per test.
    pub quick: bool,
    /// The contact sub-models every impact runs with (the normal dashpot is each test's
    /// Tsuji dashpot, or none where the test is elastic).
    pub contact: ContactOptions,
}

thread_local! {
    /// The contact options of the tests running on this thread (see [`with_contact`]).
    static CONTACT: std::cell::Cell<ContactOptions> =
        std::cell::Cell::new(ContactOptions::default());
}

/// Runs `f` with every impact that [`plate_spec`] describes (all the tests' impacts) taking
/// the contact options `c`; the paper's law before and after.
pub fn with_contact<R>(c: ContactOptions, f: impl FnOnce() -> R) -> R {
    struct Restore(ContactOptions);
    impl Drop for Restore {
        fn drop(&mut self) {
            CONTACT.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(CONTACT.with(|x| x.replace(c)));
    f()
}

/// One comparison: a simulated value beside a reference.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Material (or material pair) of the impact.
    pub material: String,
    /// What the abscissa is, with its unit.
    pub x_name: String,
    /// The abscissa (incident angle, spin, input restitution...).
    pub x: f64,
    /// The quantity compared, with its unit.
    pub quantity: String,
    /// grainfall's value.
    pub simulated: f64,
    /// The reference value (a bound, for a shape check).
    pub reference: f64,
    /// Where the reference comes from.
    pub source: String,
    /// |simulated - reference| / |reference|, or the absolute difference when
    /// `absolute_error` (a reference of zero, or a shape check).
    pub error: f64,
    /// Whether `error` is absolute.
    pub absolute_error: bool,
    /// The tolerance on `error` (None: reported only).
    pub tolerance: Option<f64>,
    /// Whether the row passes (None: reported only).
    pub pass: Option<bool>,
    /// For rows against the paper's oblique-impact curves: `gross sliding` or `sticking` (the
    /// derived regime of grainfall's contact at this x); empty otherwise.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub regime: String,
}

/// One series of a figure.
#[derive(Clone, Debug, Serialize)]
pub struct FigureSeries {
    /// Legend text.
    pub label: String,
    /// The points, in the figure's units.
    pub points: Vec<(f64, f64)>,
}

/// One figure: the axes of one of the paper's comparisons.
#[derive(Clone, Debug, Serialize)]
pub struct Figure {
    /// File stem (`test4_tangential_restitution`).
    pub stem: String,
    /// Title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The series: grainfall's, theory's and the paper's.
    pub series: Vec<FigureSeries>,
}

/// One test's results.
#[derive(Clone, Debug, Serialize)]
pub struct TestReport {
    /// Chung & Ooi's test number.
    pub number: u32,
    /// What the test is.
    pub title: String,
    /// Every comparison.
    pub rows: Vec<Row>,
    /// The figures.
    pub figures: Vec<Figure>,
    /// What the reader should know (the regime limits, how beta was found...).
    pub notes: Vec<String>,
}

/// One line of the summary table.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Test number.
    pub number: u32,
    /// What the test is.
    pub title: String,
    /// Rows with a tolerance.
    pub checks: usize,
    /// Of those, how many fail.
    pub failed: usize,
    /// Largest relative error among the checks against theory.
    pub worst_error: f64,
    /// The quantity of `worst_error`.
    pub worst_quantity: String,
    /// Kratos' deviation from the paper's digitised curves, sum |sim - ref| / sum |ref| (None:
    /// no digitised curve for this test).
    pub paper_deviation: Option<f64>,
    /// The same over the points in grainfall's gross-sliding regime only.
    pub paper_deviation_sliding: Option<f64>,
    /// The same over the points where grainfall's contact sticks for part of the impact.
    pub paper_deviation_sticking: Option<f64>,
}

impl TestReport {
    /// The summary line of this test.
    pub fn summary(&self) -> Summary {
        let checks: Vec<&Row> = self.rows.iter().filter(|r| r.pass.is_some()).collect();
        let failed = checks.iter().filter(|r| r.pass == Some(false)).count();
        let mut worst = (0.0f64, String::new());
        for r in &checks {
            if !r.absolute_error && r.error >= worst.0 {
                worst = (r.error, r.quantity.clone());
            }
        }
        let deviation = |regime: Option<&str>| -> Option<f64> {
            let paper: Vec<&Row> = self
                .rows
                .iter()
                .filter(|r| r.source == PAPER && regime.is_none_or(|g| r.regime == g))
                .collect();
            (!paper.is_empty()).then(|| {
                let num: f64 = paper
                    .iter()
                    .map(|r| (r.simulated - r.reference).abs())
                    .sum();
                let den: f64 = paper.iter().map(|r| r.reference.abs()).sum();
                num / den
            })
        };
        Summary {
            number: self.number,
            title: self.title.clone(),
            checks: checks.len(),
            failed,
            worst_error: worst.0,
            worst_quantity: worst.1,
            paper_deviation: deviation(None),
            paper_deviation_sliding: deviation(Some("gross sliding")),
            paper_deviation_sticking: deviation(Some("sticking")),
        }
    }
}

/// All tests run.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// Whether this was the `--quick` subset.
    pub quick: bool,
    /// One report per test.
    pub tests: Vec<TestReport>,
}

impl Validation {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.tests
            .iter()
            .all(|t| t.rows.iter().all(|r| r.pass != Some(false)))
    }
}

/// Runs the chosen tests; `progress` is told each test number as it starts.
pub fn run_validation(opts: &ValidateOptions, progress: &mut dyn FnMut(u32)) -> Result<Validation> {
    with_contact(opts.contact, || run_tests(opts, progress))
}

fn run_tests(opts: &ValidateOptions, progress: &mut dyn FnMut(u32)) -> Result<Validation> {
    let mut tests = Vec::new();
    for &n in &opts.tests {
        progress(n);
        let q = opts.quick;
        tests.push(match n {
            1 => test1()?,
            2 => test2()?,
            3 => test3(q)?,
            4 => test4(q)?,
            5 => test5(q)?,
            6 => test6(q)?,
            7 => test7(q)?,
            8 => test8(q)?,
            _ => return Err(Error::param("test", n, "1 to 8")),
        });
    }
    Ok(Validation {
        quick: opts.quick,
        tests,
    })
}

// ---------------------------------------------------------------------------------------------
// Materials of the paper (E in Pa, nu, density in kg/m^3).

/// A material from Young's modulus `e` (Pa), Poisson's ratio, density (kg/m^3), friction.
pub fn material(name: &str, e: f64, nu: f64, density: f64, friction: f64) -> Material {
    Material {
        name: name.into(),
        shear_modulus: e / (2.0 * (1.0 + nu)),
        poisson: nu,
        density,
        friction,
        rolling_friction: 0.0,
    }
}

fn glass() -> Material {
    material("glass", 48e9, 0.20, 2800.0, 0.0)
}
fn limestone() -> Material {
    material("limestone", 20e9, 0.25, 2500.0, 0.0)
}
fn al_alloy_t2() -> Material {
    material("Al alloy", 70e9, 0.30, 2699.0, 0.0)
}
fn mg_alloy() -> Material {
    material("Mg alloy", 40e9, 0.35, 1800.0, 0.0)
}
/// Aluminium oxide of tests 3–4 (friction of test 4).
pub fn al_oxide() -> Material {
    material("Al oxide", 380e9, 0.23, 4000.0, 0.092)
}
fn cast_iron() -> Material {
    material("cast iron", 100e9, 0.25, 7000.0, 0.0)
}
/// Aluminium alloy of tests 4 and 6–8 (with friction `mu`).
pub fn al_alloy(mu: f64) -> Material {
    material("Al alloy", 70e9, 0.33, 2700.0, mu)
}
/// Steel of test 5.
pub fn steel() -> Material {
    material("steel", 208e9, 0.30, 7850.0, 0.3)
}
fn polyethylene() -> Material {
    material("polyethylene", 1e9, 0.40, 1400.0, 0.3)
}
/// Nylon of tests 6 and 8.
pub fn nylon() -> Material {
    material("nylon", 2.5e9, 0.40, 1000.0, 0.4)
}
fn copper() -> Material {
    material("copper", 120e9, 0.35, 8900.0, 0.4)
}

// ---------------------------------------------------------------------------------------------
// Helpers.

/// A sphere of `m` and radius `r` (m) on a rigid plane, Tsuji dashpot (beta 0).
pub fn plate_spec(m: Material, r: f64) -> ImpactSpec {
    let mut s = ImpactSpec::new(m, Target::Plate, 1.0, 0.0).expect("beta 0 is valid");
    s.radius = r;
    s.wall = WallMaterial::Rigid;
    s.damping = DampingModel::from_name("tsuji", 0.0).expect("beta 0 is valid");
    s.contact = CONTACT.with(|c| c.get());
    s
}

/// Sets the Tsuji beta of `s` for normal restitution `e` (bisection on normal impacts of `s`'s
/// bodies at its normal speed); returns (beta, restitution reached).
pub fn tune(s: &mut ImpactSpec, e: f64) -> Result<(f64, f64)> {
    let (beta, reached) = beta_for_restitution(s, e)?;
    s.damping.set_beta(beta)?;
    Ok((beta, reached))
}

/// Simplified-Mindlin stiffness ratio kappa = k_t/k_n of `m` against a rigid body or a sphere of
/// its own material: 2(1-nu)/(2-nu).
pub fn kappa(m: &Material) -> f64 {
    PairProps::against_rigid(m, m.friction).kt_over_kn
}

/// The normalised slip psi = u/(mu Vn) above which grainfall's contact slides throughout the
/// impact, so that the rigid-body gross-sliding results hold exactly (up to the lever arm R -
/// delta and the time step).
///
/// Derivation, for the simplified Mindlin spring (F_t = k_t xi, k_t = kappa k_n, k_n the Hertz
/// tangent stiffness, F_n = (2/3) k_n delta): while sliding, the spring sits at the Coulomb cap
/// xi_c = mu F_n / k_t = (2 mu / (3 kappa)) delta, and the slip rate is u - d(xi_c)/dt. The
/// rigid-body slip falls as the normal impulse grows: u(t) = mu Vn (psi - 3.5 J_n(t)/(m* Vn)),
/// with J_n = m* (Vn + s Vn) in restitution, s = |d delta/dt| / Vn rising from 0 to e.
/// - loading: d(xi_c)/dt <= (2 mu/(3 kappa)) Vn and u >= mu Vn (psi - 3.5), so sliding goes on
///   if psi > 3.5 + 2/(3 kappa);
/// - restitution: d(xi_c)/dt = -(2 mu/(3 kappa)) s Vn, so sliding goes on while
///   psi - 3.5 (1 + s) > -(2/(3 kappa)) s, i.e. up to separation if
///   psi > 3.5 (1 + e) - 2 e / (3 kappa).
///
/// Between psi_g and the rigid-body limit 3.5 (1 + e) the slider still slides at separation
/// although the rigid contact point has reversed: J_t = mu J_n holds and the rebound angle is
/// negative. (Below psi_g the contact sticks for a while and the impulse is smaller.)
pub fn psi_gross(kappa: f64, e: f64) -> f64 {
    let loading = 3.5 + 2.0 / (3.0 * kappa);
    let unloading = 3.5 * (1.0 + e) - 2.0 * e / (3.0 * kappa);
    loading.max(unloading)
}

/// int_0^1 sqrt(1 - x^(5/2)) dx (= Gamma(7/5) Gamma(3/2) / Gamma(19/10) = 0.81758), by
/// Simpson's rule after the substitution x = 1 - u^2 (which makes the integrand smooth at x = 1).
pub fn hertz_overlap_weight() -> f64 {
    let f = |u: f64| -> f64 {
        let x = 1.0 - u * u;
        2.0 * u * (1.0 - x.powf(2.5)).max(0.0).sqrt()
    };
    let n = 2000;
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// The torque arm of a sliding contact over the radius, averaged over the impact with the
/// tangential force as weight. grainfall applies the tangential force at the contact point,
/// R - delta from the centre on a rigid plane (R - delta/2 for two spheres: `share` = 1 or
/// 1/2), where the rigid-body theory has R. With F_t = mu F_n and the Hertz impact,
/// int F_n delta dt / int F_n dt = delta_max int_0^1 sqrt(1 - x^(5/2)) dx (by parts:
/// int m delta'' delta dt = -m int delta'^2 dt, and delta'^2 = V^2 (1 - (delta/delta_max)^(5/2))),
/// so the arm is R (1 - 0.8176 share delta_max / R). Exact for an elastic impact; for the
/// damped impacts of the benchmark (delta_max/R <= 0.3%) the correction itself is below 0.25%.
pub fn arm_factor(delta_max: f64, r: f64, share: f64) -> f64 {
    1.0 - hertz_overlap_weight() * share * delta_max / r
}

/// Upper bound on the share of the rigid-body tangential impulse mu J_n that an initial stick
/// withholds, for a slip speed `u0` (m/s), from a traced frictionless impact `normal` of the
/// same bodies: with a contact dashpot inside the Coulomb cap, mu (F_el + c d(delta)/dt), the
/// cap of the spring's displacement, xi_c = mu F_n / k_t, starts infinite (c grows only like
/// k_n^(1/2), F_el like k_n^3) and the contact sticks until u0 t reaches xi_c(t) at t1. Before
/// t1 the tangential force is between 0 and mu F_n, so the impulse falls short of mu J_n by at
/// most mu J_n(t1): the bound is J_n(t1) / J_n. Without a dashpot xi_c = (2 mu/(3 kappa))
/// delta and the bound is 0 for u0/(mu Vn) > 2/(3 kappa).
pub fn stick_bound(
    normal: &ImpactResult,
    e_star: f64,
    r_eff: f64,
    mu: f64,
    kappa: f64,
    u0: f64,
) -> f64 {
    let tr = &normal.trace;
    let mut jn = Vec::with_capacity(tr.len());
    let mut acc = 0.0;
    let mut prev = (0.0, 0.0);
    for p in tr {
        acc += 0.5 * (p.normal_force_n + prev.1) * (p.t_s - prev.0);
        prev = (p.t_s, p.normal_force_n);
        jn.push(acc);
    }
    let total = acc;
    for (k, p) in tr.iter().enumerate() {
        let k_n = 2.0 * e_star * (r_eff * p.overlap_m).sqrt();
        let xi_c = mu * p.normal_force_n / (kappa * k_n);
        if u0 * p.t_s >= xi_c {
            return if k == 0 { 0.0 } else { jn[k - 1] / total };
        }
    }
    1.0
}

/// A frictionless normal impact of `s`'s bodies at `s`'s normal speed, traced.
fn normal_trace(s: &ImpactSpec) -> Result<ImpactResult> {
    let mut n = s.clone();
    let (vn, _) = s.velocity_components();
    n.set_velocity(vn, 0.0);
    n.spin = 0.0;
    n.target_spin = 0.0;
    n.trace = true;
    run_impact(&n)
}

fn rel(sim: f64, reference: f64) -> f64 {
    (sim - reference).abs() / reference.abs()
}

#[allow(clippy::too_many_arguments)]
fn check(
    rows: &mut Vec<Row>,
    material: &str,
    x_name: &str,
    x: f64,
    quantity: &str,
    simulated: f64,
    reference: f64,
    source: &str,
    tolerance: Option<f64>,
) {
    let absolute = reference == 0.0;
    let error = if absolute {
        (simulated - reference).abs()
    } else {
        rel(simulated, reference)
    };
    rows.push(Row {
        material: material.into(),
        x_name: x_name.into(),
        x,
        quantity: quantity.into(),
        simulated,
        reference,
        source: source.into(),
        error,
        absolute_error: absolute,
        tolerance,
        pass: tolerance.map(|t| error <= t),
        regime: String::new(),
    });
}

/// A shape check: `ok` says whether `simulated` satisfies the bound `reference`.
#[allow(clippy::too_many_arguments)]
fn shape(
    rows: &mut Vec<Row>,
    material: &str,
    x_name: &str,
    x: f64,
    quantity: &str,
    simulated: f64,
    reference: f64,
    ok: bool,
) {
    rows.push(Row {
        material: material.into(),
        x_name: x_name.into(),
        x,
        quantity: quantity.into(),
        simulated,
        reference,
        source: "derived bound (sticking / micro-slip regime)".into(),
        error: (simulated - reference).abs(),
        absolute_error: true,
        tolerance: Some(0.0),
        pass: Some(ok),
        regime: String::new(),
    });
}

/// A file of digitised reference data: its name (for errors) and its text.
type Reference = (&'static str, &'static str);

/// The [`Reference`] of a file in `tests/data/chung_ooi/`, built into the program.
macro_rules! reference {
    ($file:literal) => {
        (
            concat!("tests/data/chung_ooi/", $file),
            include_str!(concat!("../../tests/data/chung_ooi/", $file)),
        )
    };
}

/// A digitised curve: (series, points).
type Digitised = Vec<(String, Vec<(f64, f64)>)>;

/// A point of a digitised curve: a row of the `tests/data/chung_ooi/` files.
#[derive(Deserialize)]
struct DigitisedPoint {
    series: String,
    #[serde(with = "crate::io::table::required_num")]
    x: f64,
    #[serde(with = "crate::io::table::required_num")]
    y: f64,
}

/// Parses one of the `tests/data/chung_ooi/` files (`series,x,y`, points grouped by series in
/// the order the series first appear); `name` names it in errors.
fn digitised((name, text): Reference) -> Result<Digitised> {
    let t = crate::io::table::parse::<DigitisedPoint>(text)
        .map_err(|e| Error::Other(e.colon_style(name)))?;
    let mut out: Digitised = Vec::new();
    for (_, p) in t.rows {
        match out.iter_mut().find(|(s, _)| *s == p.series) {
            Some((_, pts)) => pts.push((p.x, p.y)),
            None => out.push((p.series, vec![(p.x, p.y)])),
        }
    }
    if out.is_empty() {
        return Err(Error::Other(format!("{name}: no digitised points")));
    }
    Ok(out)
}

fn series_of<'a>(d: &'a Digitised, name: &str) -> &'a [(f64, f64)] {
    d.iter()
        .find(|(n, _)| n == name)
        .map(|(_, p)| p.as_slice())
        .unwrap_or(&[])
}

/// Linear interpolation of `pts` (sorted by x here) at `x`; None outside their range.
pub fn interp(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    let mut p: Vec<(f64, f64)> = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if p.is_empty() || x < p[0].0 || x > p[p.len() - 1].0 {
        return None;
    }
    for w in p.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            if x1 == x0 {
                return Some(y0);
            }
            return Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0));
        }
    }
    Some(p[p.len() - 1].1)
}

/// Adds a row per simulated point that lies inside the digitised series' range.
fn against_paper(
    rows: &mut Vec<Row>,
    material: &str,
    x_name: &str,
    quantity: &str,
    sim: &[(f64, f64)],
    paper: &[(f64, f64)],
    sliding: &dyn Fn(f64) -> bool,
) {
    for &(x, y) in sim {
        if let Some(r) = interp(paper, x) {
            let regime = if sliding(x) {
                "gross sliding"
            } else {
                "sticking"
            };
            rows.push(Row {
                material: material.into(),
                x_name: x_name.into(),
                x,
                quantity: quantity.into(),
                simulated: y,
                reference: r,
                source: PAPER.into(),
                error: (y - r).abs(),
                absolute_error: true,
                tolerance: None,
                pass: None,
                regime: regime.into(),
            });
        }
    }
}

fn series(label: &str, points: Vec<(f64, f64)>) -> FigureSeries {
    FigureSeries {
        label: label.into(),
        points,
    }
}

fn figure(stem: &str, title: &str, x: &str, y: &str, s: Vec<FigureSeries>) -> Figure {
    Figure {
        stem: stem.into(),
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series: s,
    }
}

/// The contact-point slip of the striker relative to the target after the impact, m/s.
fn slip_after(r: &ImpactResult) -> f64 {
    r.rebound_angle_deg.to_radians().tan() * r.restitution * (r.normal_speed_m_s)
}

// ---------------------------------------------------------------------------------------------
// Tests 1 and 2: elastic normal impacts against Hertz.

const T1_FORCE_OVERLAP: Reference = reference!("test1_force_overlap_glass.csv");
const T1_FORCE_TIME: Reference = reference!("test1_force_time_glass.csv");
const T2_FORCE_OVERLAP: Reference = reference!("test2_force_overlap_al_alloy.csv");

/// Hertz checks of one elastic impact: contact time, peak overlap, peak force within 1%.
fn hertz_rows(rows: &mut Vec<Row>, r: &ImpactResult, name: &str, x_name: &str, x: f64) {
    let h = r.hertz;
    let tol = Some(0.01);
    check(
        rows,
        name,
        x_name,
        x,
        "contact time (s)",
        r.contact_time_s,
        h.contact_time_s,
        HERTZ,
        tol,
    );
    check(
        rows,
        name,
        x_name,
        x,
        "peak overlap (m)",
        r.max_overlap_m,
        h.max_overlap_m,
        HERTZ,
        tol,
    );
    check(
        rows,
        name,
        x_name,
        x,
        "peak force (N)",
        r.max_force_n,
        h.max_force_n,
        HERTZ,
        tol,
    );
    check(
        rows,
        name,
        x_name,
        x,
        "normal restitution",
        r.restitution,
        1.0,
        HERTZ,
        tol,
    );
}

/// Hertz force–overlap curve F = (4/3) E* sqrt(R*) delta^1.5 up to the peak, in (µm, kN).
fn hertz_curve(r: &ImpactResult, e_star: f64, r_eff: f64) -> Vec<(f64, f64)> {
    let d = r.hertz.max_overlap_m;
    (0..=40)
        .map(|k| {
            let x = d * k as f64 / 40.0;
            (
                x * 1e6,
                4.0 / 3.0 * e_star * r_eff.sqrt() * x.powf(1.5) * 1e-3,
            )
        })
        .collect()
}

/// Every k-th point of `pts` (and the last), at most about 80: a plot's markers then do not
/// hide the curves beside them.
fn thin(pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let k = pts.len().div_ceil(80).max(1);
    let last = pts.last().copied();
    let mut out: Vec<(f64, f64)> = pts.into_iter().step_by(k).collect();
    if let (Some(l), Some(o)) = (last, out.last()) {
        if *o != l {
            out.push(l);
        }
    }
    out
}

fn trace_fd(r: &ImpactResult) -> Vec<(f64, f64)> {
    r.trace
        .iter()
        .map(|p| (p.overlap_m * 1e6, p.normal_force_n * 1e-3))
        .collect()
}

fn trace_ft(r: &ImpactResult) -> Vec<(f64, f64)> {
    r.trace
        .iter()
        .map(|p| (p.t_s * 1e6, p.normal_force_n * 1e-3))
        .collect()
}

/// The loading branch of a force–overlap trace (up to the peak overlap).
fn loading(fd: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &p in fd {
        if out.last().is_some_and(|l: &(f64, f64)| p.0 < l.0) {
            break;
        }
        out.push(p);
    }
    out
}

fn elastic_test(
    number: u32,
    title: &str,
    cases: Vec<(Material, ImpactSpec)>,
    paper_fd: (&str, Reference),
    paper_ft: Option<(&str, Reference)>,
) -> Result<TestReport> {
    let mut rows = Vec::new();
    let (mut fd, mut ft) = (Vec::new(), Vec::new());
    let x_name = "impact speed (m/s)";
    for (m, spec) in cases {
        let r = run_impact(&spec)?;
        let x = spec.approach_speed();
        hertz_rows(&mut rows, &r, &m.name, x_name, x);
        let (e_star, r_eff, _) = spec.effective();
        let sim_fd = trace_fd(&r);
        if paper_fd.0 == m.name {
            let d = digitised(paper_fd.1)?;
            let pts = series_of(&d, &d[0].0).to_vec();
            for &(x, y) in &pts {
                if let Some(s) = interp(&loading(&sim_fd), x) {
                    rows.push(Row {
                        material: m.name.clone(),
                        x_name: "overlap (µm)".into(),
                        x,
                        quantity: "normal force on loading (kN)".into(),
                        simulated: s,
                        reference: y,
                        source: PAPER.into(),
                        error: (s - y).abs(),
                        absolute_error: true,
                        tolerance: None,
                        pass: None,
                        regime: String::new(),
                    });
                }
            }
            fd.push(series(&format!("{}, Chung & Ooi (digitised)", m.name), pts));
        }
        if let Some((name, text)) = paper_ft {
            if name == m.name {
                let d = digitised(text)?;
                ft.push(series(
                    &format!("{}, Chung & Ooi (digitised)", m.name),
                    series_of(&d, &d[0].0).to_vec(),
                ));
            }
        }
        fd.push(series(
            &format!("{}, Hertz", m.name),
            hertz_curve(&r, e_star, r_eff),
        ));
        fd.push(series(&format!("{}, grainfall", m.name), thin(sim_fd)));
        ft.push(series(
            &format!("{}, grainfall", m.name),
            thin(trace_ft(&r)),
        ));
    }
    Ok(TestReport {
        number,
        title: title.into(),
        rows,
        figures: vec![
            figure(
                &format!("test{number}_force_overlap"),
                &format!("Test {number}: normal force against overlap"),
                "overlap (µm)",
                "normal contact force (kN)",
                fd,
            ),
            figure(
                &format!("test{number}_force_time"),
                &format!("Test {number}: normal force against time"),
                "time (µs)",
                "normal contact force (kN)",
                ft,
            ),
        ],
        notes: vec![
            "Elastic (no damping, e = 1), frictionless; dt = 1/500 of the Hertz contact time."
                .into(),
        ],
    })
}

/// Test 1: two identical spheres, R = 10 mm, each at 10 m/s towards the other.
pub fn test1() -> Result<TestReport> {
    let cases = [glass(), limestone()]
        .into_iter()
        .map(|m| {
            let mut s = ImpactSpec::new(m.clone(), Target::Sphere, 10.0, 0.0).expect("valid");
            s.radius = 0.01;
            s.target_speed = 10.0;
            s.damping = DampingModel::None;
            s.trace = true;
            (m, s)
        })
        .collect();
    elastic_test(
        1,
        "two identical spheres, normal elastic impact",
        cases,
        ("glass", T1_FORCE_OVERLAP),
        Some(("glass", T1_FORCE_TIME)),
    )
}

/// Test 2: a sphere of R = 0.1 m on a rigid plane at 0.2 m/s.
pub fn test2() -> Result<TestReport> {
    let cases = [al_alloy_t2(), mg_alloy()]
        .into_iter()
        .map(|m| {
            let mut s = plate_spec(m.clone(), 0.1);
            s.speed = 0.2;
            s.damping = DampingModel::None;
            s.trace = true;
            (m, s)
        })
        .collect();
    elastic_test(
        2,
        "sphere on a rigid plane, normal elastic impact",
        cases,
        ("Al alloy", T2_FORCE_OVERLAP),
        None,
    )
}

// ---------------------------------------------------------------------------------------------
// Test 3: restitution.

/// Input restitutions of test 3. The Tsuji dashpot with Hertz contact cannot go below
/// e = 0.119 with beta <= 1 (grainfall's range for a damping ratio), so 0.1 is left out.
pub fn test3_restitutions(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.2, 0.5, 0.8, 1.0]
    } else {
        vec![0.125, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    }
}

/// Test 3: sphere of R = 2.5 mm on a rigid plane at 3.9 m/s, e in (0.119, 1]. Beta is found by
/// bisection for Al oxide; the same beta is then used for cast iron (and for Al oxide at 1/10
/// of the speed): the Hertz–Tsuji impact is self-similar (the dashpot c = 2 beta sqrt(m* k_n)
/// scales like the elastic force), so e depends on beta alone, and the cast-iron row checks
/// that grainfall's law has that property rather than reading back the bisection.
pub fn test3(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut curves: Vec<FigureSeries> = Vec::new();
    let x_name = "input restitution";
    let mut pts_ox = Vec::new();
    let mut pts_ci = Vec::new();
    let mut pts_slow = Vec::new();
    let mut betas = Vec::new();
    for e in test3_restitutions(quick) {
        let mut ox = plate_spec(al_oxide(), 0.0025);
        ox.speed = 3.9;
        let (beta, _) = tune(&mut ox, e)?;
        betas.push((e, beta));
        let r_ox = run_impact(&ox)?;
        let mut ci = plate_spec(cast_iron(), 0.0025);
        ci.speed = 3.9;
        ci.damping.set_beta(beta)?;
        let r_ci = run_impact(&ci)?;
        let mut slow = ox.clone();
        slow.speed = 0.39;
        let r_slow = run_impact(&slow)?;
        let tol = Some(0.01);
        let src = "input restitution";
        check(
            &mut rows,
            "Al oxide (beta by bisection)",
            x_name,
            e,
            "output restitution",
            r_ox.restitution,
            e,
            src,
            tol,
        );
        check(
            &mut rows,
            "cast iron (Al oxide's beta)",
            x_name,
            e,
            "output restitution",
            r_ci.restitution,
            e,
            src,
            tol,
        );
        check(
            &mut rows,
            "Al oxide at 0.39 m/s (same beta)",
            x_name,
            e,
            "output restitution",
            r_slow.restitution,
            e,
            src,
            tol,
        );
        pts_ox.push((e, r_ox.restitution));
        pts_ci.push((e, r_ci.restitution));
        pts_slow.push((e, r_slow.restitution));
    }
    curves.push(series("input = output", vec![(0.0, 0.0), (1.0, 1.0)]));
    curves.push(series("Al oxide, grainfall", pts_ox));
    curves.push(series("cast iron, grainfall (Al oxide's beta)", pts_ci));
    curves.push(series("Al oxide at 0.39 m/s, grainfall", pts_slow));
    let notes = vec![
        "Tsuji dashpot; beta by bisection on the Al-oxide impact (to 1e-5 in e), reused unchanged for cast iron and for 1/10 of the speed.".into(),
        format!(
            "beta for e: {}",
            betas
                .iter()
                .map(|(e, b)| format!("{e}: {b:.5}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        "e = 0.1 is out of reach: with beta <= 1 (the damping ratio's allowed range) the Hertz-Tsuji impact keeps e >= 0.119.".into(),
    ];
    Ok(TestReport {
        number: 3,
        title: "sphere on a rigid plane, normal impact with restitution".into(),
        rows,
        figures: vec![figure(
            "test3_restitution",
            "Test 3: output against input restitution",
            "input coefficient of restitution",
            "output coefficient of restitution",
            curves,
        )],
        notes,
    })
}

// ---------------------------------------------------------------------------------------------
// Test 4: oblique impacts at constant speed.

const T4_ET: Reference = reference!("test4_tangential_restitution.csv");
const T4_SPIN: Reference = reference!("test4_rebound_spin.csv");
const T4_ANGLE: Reference = reference!("test4_rebound_angle.csv");

/// Incident angles of test 4, degrees.
pub fn test4_angles(quick: bool) -> Vec<f64> {
    if quick {
        vec![5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 45.0, 60.0, 80.0]
    } else {
        (1..=17).map(|k| 5.0 * k as f64).collect()
    }
}

/// One test-4 impact: `m` (R = 2.5 mm) on a rigid plane at 3.9 m/s, `angle` degrees, Tsuji beta
/// `beta`.
pub fn test4_impact(m: &Material, beta: f64, angle: f64) -> Result<ImpactResult> {
    let mut s = plate_spec(m.clone(), 0.0025);
    s.speed = 3.9;
    s.angle_deg = angle;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

/// Rigid-body values of an oblique plane impact in gross sliding, for incident angle `theta`
/// (deg), speed `v`, friction `mu`, restitution `e`, radius `r`, torque arm over radius `arm`
/// (1 for the textbook solution, see [`arm_factor`]): (tangential restitution, rebound spin
/// rad/s, contact-point rebound angle deg).
pub fn rigid_oblique(theta: f64, v: f64, mu: f64, e: f64, r: f64, arm: f64) -> (f64, f64, f64) {
    let t = theta.to_radians();
    let (vn, vt) = (v * t.cos(), v * t.sin());
    let et = 1.0 - mu * (1.0 + e) * vn / vt;
    let w = -2.5 * mu * (1.0 + e) * vn / r * arm;
    let u = vt - mu * (1.0 + e) * vn * (1.0 + 2.5 * arm);
    (et, w, u.atan2(e * vn).to_degrees())
}

/// Shape checks of test 4 in the sticking / micro-slip regime, for one material's impacts
/// `results` (sorted by angle) at friction `mu`, restitution `e`, stiffness ratio `kappa`:
///
/// 1. The minimum of the tangential restitution lies above theta_0 = atan(2 mu / (3 kappa))
///    and at or below theta_g = atan(mu psi_g): below theta_0 the spring sticks from the first
///    instant (its trial force k_t Vt t stays under mu F_n = mu (2/3) k_n Vn t) and the impact
///    is linear in Vt, so e_t is flat there; above theta_g e_t = 1 - mu (1+e)/tan(theta)
///    rises strictly.
/// 2. Its value is below the rigid body's 5/7: at theta_g the contact slides throughout but the
///    contact point has reversed (theta_g < theta_c), so e_t(theta_g) = 1 - mu(1+e)/tan
///    theta_g < 5/7; the minimum is no higher.
/// 3. The rebound angle changes sign at theta_c = atan(3.5 mu (1 + e)): it is negative between
///    theta_g and theta_c (J_t = mu J_n while the rigid contact point has reversed) and
///    positive above theta_c (|J_t| <= mu J_n always).
///
/// Returns the rows (pass/fail).
pub fn shape_checks_test4(
    name: &str,
    results: &[(f64, ImpactResult)],
    mu: f64,
    e: f64,
    kappa: f64,
) -> Vec<Row> {
    let mut rows = Vec::new();
    let x_name = "incident angle (deg)";
    let theta_0 = (2.0 * mu / (3.0 * kappa)).atan().to_degrees();
    let theta_g = (mu * psi_gross(kappa, e)).atan().to_degrees();
    let theta_c = (3.5 * mu * (1.0 + e)).atan().to_degrees();
    let (amin, emin) = results
        .iter()
        .map(|(a, r)| (*a, r.tangential_restitution.unwrap_or(f64::NAN)))
        .fold(
            (f64::NAN, f64::INFINITY),
            |b, p| if p.1 < b.1 { p } else { b },
        );
    shape(
        &mut rows,
        name,
        x_name,
        amin,
        &format!("angle of the e_t minimum (deg), > theta_0 = {theta_0:.2}"),
        amin,
        theta_0,
        amin > theta_0,
    );
    // On a grid of step h the sampled minimum may sit up to one step past the true one.
    let h = results
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .fold(0.0f64, f64::max);
    shape(
        &mut rows,
        name,
        x_name,
        amin,
        &format!("angle of the e_t minimum (deg), <= theta_g = {theta_g:.2} (+ one grid step)"),
        amin,
        theta_g,
        amin <= theta_g + h,
    );
    let bound = 1.0 - (1.0 + e) / psi_gross(kappa, e);
    shape(
        &mut rows,
        name,
        x_name,
        amin,
        "minimum e_t, <= 1 - (1+e)/psi_g (< 5/7)",
        emin,
        bound,
        emin <= bound + 1e-3,
    );
    for (a, r) in results {
        if *a > theta_c {
            shape(
                &mut rows,
                name,
                x_name,
                *a,
                &format!("rebound angle (deg) above theta_c = {theta_c:.2}: > 0"),
                r.rebound_angle_deg,
                0.0,
                r.rebound_angle_deg > 0.0,
            );
        } else if *a > theta_g {
            shape(
                &mut rows,
                name,
                x_name,
                *a,
                &format!(
                    "rebound angle (deg) in (theta_g, theta_c] = ({theta_g:.2}, {theta_c:.2}]: < 0"
                ),
                r.rebound_angle_deg,
                0.0,
                r.rebound_angle_deg < 0.0,
            );
        }
    }
    rows
}

/// Test 4: oblique impacts of Al oxide and Al alloy (R = 2.5 mm) on a rigid plane at 3.9 m/s,
/// theta = 5..85 deg, e = 0.98, mu = 0.092.
pub fn test4(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let (mu, e) = (0.092, 0.98);
    let et_paper = digitised(T4_ET)?;
    let spin_paper = digitised(T4_SPIN)?;
    let angle_paper = digitised(T4_ANGLE)?;
    let (mut f_et, mut f_w, mut f_a) = (Vec::new(), Vec::new(), Vec::new());
    let x_name = "incident angle (deg)";
    for (m, paper_name) in [(al_oxide(), "Oxide"), (al_alloy(mu), "Alloy")] {
        let mut s = plate_spec(m.clone(), 0.0025);
        s.speed = 3.9;
        let (beta, reached) = tune(&mut s, e)?;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        let theta_g = (mu * psi_g).atan().to_degrees();
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}; kappa = {k:.4}; gross sliding for theta > theta_g = {theta_g:.2} deg (psi_g = {psi_g:.3}); rigid-body transition theta_c = {:.2} deg",
            m.name,
            (3.5 * mu * (1.0 + e)).atan().to_degrees()
        ));
        let mut results = Vec::new();
        for a in test4_angles(quick) {
            results.push((a, test4_impact(&m, beta, a)?));
        }
        let (e_star, r_eff, _) = s.effective();
        let (mut et, mut w, mut ang) = (Vec::new(), Vec::new(), Vec::new());
        let (mut ret, mut rw, mut rang) = (Vec::new(), Vec::new(), Vec::new());
        for (a, r) in &results {
            let e_sim = r.restitution;
            let arm = arm_factor(r.hertz.max_overlap_m, 0.0025, 1.0);
            let (r_et, r_w, r_ang) = rigid_oblique(*a, 3.9, mu, e_sim, 0.0025, arm);
            let et_sim = r.tangential_restitution.unwrap_or(f64::NAN);
            et.push((*a, et_sim));
            w.push((*a, r.rebound_spin_rad_s));
            ang.push((*a, r.rebound_angle_deg));
            let mut n = s.clone();
            n.angle_deg = *a;
            let bound = stick_bound(
                &normal_trace(&n)?,
                e_star,
                r_eff,
                mu,
                k,
                r.tangential_speed_m_s,
            );
            if *a > theta_g && bound < 0.01 {
                ret.push((*a, r_et));
                rw.push((*a, r_w));
                rang.push((*a, r_ang));
                let tol = Some(0.01);
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    *a,
                    "tangential restitution",
                    et_sim,
                    r_et,
                    RIGID,
                    tol,
                );
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    *a,
                    "rebound spin (rad/s)",
                    r.rebound_spin_rad_s,
                    r_w,
                    RIGID,
                    tol,
                );
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    *a,
                    "rebound angle (deg)",
                    r.rebound_angle_deg,
                    r_ang,
                    RIGID,
                    tol,
                );
            }
        }
        rows.extend(shape_checks_test4(&m.name, &results, mu, e, k));
        let p_et = series_of(&et_paper, paper_name);
        against_paper(
            &mut rows,
            &m.name,
            x_name,
            "tangential restitution",
            &et,
            p_et,
            &|a| a > theta_g,
        );
        f_et.push(series(&format!("{}, Chung & Ooi", m.name), p_et.to_vec()));
        if paper_name == "Oxide" {
            let p_w = series_of(&spin_paper, "Oxide");
            let p_a = series_of(&angle_paper, "Oxide");
            against_paper(
                &mut rows,
                &m.name,
                x_name,
                "rebound spin (rad/s)",
                &w,
                p_w,
                &|a| a > theta_g,
            );
            against_paper(
                &mut rows,
                &m.name,
                x_name,
                "rebound angle (deg)",
                &ang,
                p_a,
                &|a| a > theta_g,
            );
            f_w.push(series("Al oxide, Chung & Ooi", p_w.to_vec()));
            f_a.push(series("Al oxide, Chung & Ooi", p_a.to_vec()));
        }
        f_et.push(series(&format!("{}, grainfall", m.name), et));
        f_et.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            ret,
        ));
        f_w.push(series(&format!("{}, grainfall", m.name), w));
        f_w.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            rw,
        ));
        f_a.push(series(&format!("{}, grainfall", m.name), ang));
        f_a.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            rang,
        ));
    }
    f_et.insert(
        0,
        series(
            "Kharaz et al. 2001, experiment",
            series_of(&et_paper, "Experiment").to_vec(),
        ),
    );
    Ok(TestReport {
        number: 4,
        title: "oblique impact on a rigid plane at constant speed".into(),
        rows,
        figures: vec![
            figure(
                "test4_tangential_restitution",
                "Test 4: tangential restitution",
                "incident angle (deg)",
                "tangential coefficient of restitution Vt'/Vt",
                f_et,
            ),
            figure(
                "test4_rebound_spin",
                "Test 4: rebound angular velocity",
                "incident angle (deg)",
                "angular velocity after impact (rad/s)",
                f_w,
            ),
            figure(
                "test4_rebound_angle",
                "Test 4: rebound angle of the contact point",
                "incident angle (deg)",
                "rebound angle atan((Vt' + R w')/Vn') (deg)",
                f_a,
            ),
        ],
        notes,
    })
}

// ---------------------------------------------------------------------------------------------
// Test 5: constant normal speed, varying tangential speed.

const T5_SPIN: Reference = reference!("test5_rebound_spin.csv");

/// Normalised incident angles psi_1 = Vt/(mu Vn) of test 5.
pub fn test5_psis(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.5, 2.0, 4.0, 8.0, 14.0]
    } else {
        vec![
            0.1, 0.35, 0.7, 1.0, 1.35, 1.7, 2.0, 2.35, 3.0, 3.35, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0,
            12.0, 14.0,
        ]
    }
}

/// One test-5 impact of `m` (R = 10 µm) on a rigid plane: Vn = 5 m/s, Vt = psi mu Vn, e = 1.
pub fn test5_impact(m: &Material, psi: f64) -> Result<ImpactResult> {
    let mut s = plate_spec(m.clone(), 10e-6);
    s.damping = DampingModel::None;
    s.set_velocity(5.0, psi * m.friction * 5.0);
    run_impact(&s)
}

/// Test 5: steel and polyethylene (R = 10 µm) at Vn = 5 m/s, Vt = 0.1 mu Vn .. 14 mu Vn (up to
/// 21 m/s), e = 1, mu = 0.3.
pub fn test5(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let paper = digitised(T5_SPIN)?;
    let (mut f_u, mut f_w) = (Vec::new(), Vec::new());
    let x_name = "Vt/(mu Vn)";
    let e = 1.0;
    for (m, pname) in [(steel(), "Steel"), (polyethylene(), "Polyethylene")] {
        let mu = m.friction;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        notes.push(format!(
            "{}: kappa = {k:.4}, gross sliding for Vt/(mu Vn) > psi_g = {psi_g:.3} (rigid-body limit 7)",
            m.name
        ));
        let (mut u, mut w, mut ru, mut rw) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for psi in test5_psis(quick) {
            let r = test5_impact(&m, psi)?;
            let vn = 5.0;
            let radius = 10e-6;
            let u_sim = (r.rebound_tangential_velocity_m_s + radius * r.rebound_spin_rad_s)
                / (mu * r.rebound_normal_velocity_m_s);
            let w_sim = radius * r.rebound_spin_rad_s / (mu * vn);
            u.push((psi, u_sim));
            w.push((psi, w_sim));
            if psi > psi_g {
                let e_sim = r.restitution;
                let arm = arm_factor(r.hertz.max_overlap_m, radius, 1.0);
                let u_ref = (psi - (1.0 + e_sim) * (1.0 + 2.5 * arm)) / e_sim;
                let w_ref = -2.5 * (1.0 + e_sim) * arm;
                ru.push((psi, u_ref));
                rw.push((psi, w_ref));
                let tol = Some(0.01);
                // Near psi = 7 the recoil passes through zero; compare it on the scale of 1.
                let u_err_ref = if u_ref.abs() < 1.0 { 0.0 } else { u_ref };
                if u_err_ref == 0.0 {
                    check(
                        &mut rows,
                        &m.name,
                        x_name,
                        psi,
                        "(Vt' + R w')/(mu Vn') (absolute, near 0)",
                        u_sim - u_ref,
                        0.0,
                        RIGID,
                        tol,
                    );
                } else {
                    check(
                        &mut rows,
                        &m.name,
                        x_name,
                        psi,
                        "(Vt' + R w')/(mu Vn')",
                        u_sim,
                        u_ref,
                        RIGID,
                        tol,
                    );
                }
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    psi,
                    "R w'/(mu Vn)",
                    w_sim,
                    w_ref,
                    RIGID,
                    tol,
                );
            }
        }
        let p = series_of(&paper, pname);
        against_paper(&mut rows, &m.name, x_name, "R w'/(mu Vn)", &w, p, &|x| {
            x > psi_g
        });
        f_w.push(series(&format!("{}, Chung & Ooi", m.name), p.to_vec()));
        f_u.push(series(&format!("{}, grainfall", m.name), u));
        f_u.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            ru,
        ));
        f_w.push(series(&format!("{}, grainfall", m.name), w));
        f_w.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            rw,
        ));
    }
    f_w.push(series(
        "FEM (Chung & Ooi)",
        series_of(&paper, "FEM").to_vec(),
    ));
    notes.push("No digitised recoil-angle curve was found for test 5; it is compared with the rigid-body limit only.".into());
    Ok(TestReport {
        number: 5,
        title: "oblique impact on a rigid plane at constant normal speed".into(),
        rows,
        figures: vec![
            figure(
                "test5_recoil",
                "Test 5: normalised recoil angle",
                "normalised incident angle Vt/(mu Vn)",
                "normalised recoil angle (Vt' + R w')/(mu Vn')",
                f_u,
            ),
            figure(
                "test5_rebound_spin",
                "Test 5: normalised rebound angular velocity",
                "normalised incident angle Vt/(mu Vn)",
                "normalised angular velocity R w'/(mu Vn)",
                f_w,
            ),
        ],
        notes,
    })
}

// ---------------------------------------------------------------------------------------------
// Tests 6 and 8: spinning sphere, no tangential velocity.

const T6_RATIO: Reference = reference!("test6_contact_velocity_ratio.csv");
const T8_RECOIL: Reference = reference!("test8_recoil_tangent.csv");

/// Initial spins w0 of tests 6–8, rad/s: (Vn / R) tan(theta) for theta = 5, 10, ... 85 deg
/// (0.175 to 22.9 rad/s), as in Kratos' set-up of the paper's tests.
pub fn spins(quick: bool) -> Vec<f64> {
    let angles: Vec<f64> = if quick {
        vec![10.0, 30.0, 50.0, 70.0, 85.0]
    } else {
        (1..=17).map(|k| 5.0 * k as f64).collect()
    };
    angles
        .into_iter()
        .map(|a| 0.2 / 0.1 * a.to_radians().tan())
        .collect()
}

/// A spinning-sphere impact of test 6 (`big = None`: rigid plane) or 8 (`big = Some(factor)`:
/// a free sphere of radius 0.5 m and `factor` times the density): R = 0.1 m, Vn = 0.2 m/s,
/// spin `w0`, Tsuji beta `beta`.
pub fn spin_impact(m: &Material, big: Option<f64>, beta: f64, w0: f64) -> Result<ImpactResult> {
    let mut s = spin_spec(m, big);
    s.spin = w0;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

fn spin_spec(m: &Material, big: Option<f64>) -> ImpactSpec {
    let mut s = plate_spec(m.clone(), 0.1);
    s.speed = 0.2;
    if let Some(factor) = big {
        s.target = Target::Sphere;
        let mut tm = m.clone();
        tm.density *= factor;
        s.target_material = Some(tm);
        s.target_radius = Some(0.5);
    }
    s
}

fn spin_test(number: u32, big: Option<f64>, quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let e = 0.5;
    let ratio_paper = digitised(T6_RATIO)?;
    let recoil_paper = digitised(T8_RECOIL)?;
    let (mut f_r, mut f_t) = (Vec::new(), Vec::new());
    let (xr, xt) = ("3.5 mu (1+e) Vn/(R w0)", "R w0/Vn");
    for (m, pname) in [(al_alloy(0.4), "Al. alloy"), (nylon(), "Nylon")] {
        let mu = m.friction;
        let mut s = spin_spec(&m, big);
        let (beta, reached) = tune(&mut s, e)?;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        // Mass ratio m*/m of the striker (1 on a plane).
        let (e_star, r_eff, m_eff) = s.effective();
        let mr = m_eff / s.striker_mass();
        let normal = normal_trace(&s)?;
        // Torque arms over radii: R - delta (plane) or R_i - delta/2 (two spheres).
        let share = if big.is_some() { 0.5 } else { 1.0 };
        let arm1 = arm_factor(normal.hertz.max_overlap_m, 0.1, share);
        let arm2 = arm_factor(normal.hertz.max_overlap_m, 0.5, share);
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}; kappa = {k:.4}; gross sliding for R w0/Vn > mu psi_g = {:.3}, i.e. 3.5 mu (1+e) Vn/(R w0) < {:.3}; m*/m = {mr:.9}",
            m.name,
            mu * psi_g,
            3.5 * (1.0 + e) / psi_g
        ));
        let (mut ratio, mut recoil, mut r_ratio, mut r_recoil) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut checked = Vec::new();
        for w0 in spins(quick) {
            let r = spin_impact(&m, big, beta, w0)?;
            let (vn, radius) = (0.2, 0.1);
            let u0 = radius * w0;
            let u1 = slip_after(&r);
            let chi = 3.5 * mu * (1.0 + e) * vn / u0;
            let y_ratio = -u1 / u0;
            let y_recoil = r.rebound_angle_deg.to_radians().tan();
            ratio.push((chi, y_ratio));
            recoil.push((u0 / vn, y_recoil));
            let e_sim = r.restitution;
            let bound = stick_bound(&normal, e_star, r_eff, mu, k, u0);
            if u0 / (mu * vn) > psi_g && bound < 0.01 {
                checked.push(format!("{w0:.2}"));
                let x_name = "spin w0 (rad/s)";
                let jt = mu * (1.0 + e_sim) * vn; // J_t / m*
                                                  // Slip change: J_t (1/m1 + R1^2 arm1/I1 + 1/m2 + R2^2 arm2/I2), m*/m2 = 1 - mr.
                let du = jt * (mr * (1.0 + 2.5 * arm1) + (1.0 - mr) * (1.0 + 2.5 * arm2));
                let ref_ratio = -(u0 - du) / u0;
                let ref_recoil = (u0 - du) / (e_sim * vn);
                let ref_vt = -jt * mr;
                let ref_w = w0 - 2.5 * jt * mr / radius * arm1;
                r_ratio.push((chi, ref_ratio));
                r_recoil.push((u0 / vn, ref_recoil));
                let tol = Some(0.01);
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    w0,
                    "centre tangential velocity Vt' (m/s)",
                    r.rebound_tangential_velocity_m_s,
                    ref_vt,
                    RIGID,
                    tol,
                );
                check(
                    &mut rows,
                    &m.name,
                    x_name,
                    w0,
                    "rebound spin w' (rad/s)",
                    r.rebound_spin_rad_s,
                    ref_w,
                    RIGID,
                    tol,
                );
                if ref_ratio.abs() > 0.1 {
                    check(
                        &mut rows,
                        &m.name,
                        x_name,
                        w0,
                        "-(Vt' + R w')/(R w0)",
                        y_ratio,
                        ref_ratio,
                        RIGID,
                        tol,
                    );
                }
                if ref_recoil.abs() > 0.5 {
                    check(
                        &mut rows,
                        &m.name,
                        x_name,
                        w0,
                        "tan recoil (Vt' + R w')/Vn'",
                        y_recoil,
                        ref_recoil,
                        RIGID,
                        tol,
                    );
                }
            }
        }
        notes.push(format!(
            "{}: against the rigid body at w0 = {} rad/s, where also the Tsuji dashpot's initial stick withholds < 1% of mu J_n (stick_bound)",
            m.name,
            checked.join(", ")
        ));
        if big.is_none() {
            let p = series_of(&ratio_paper, pname);
            let chi_g = 3.5 * (1.0 + e) / psi_g;
            against_paper(
                &mut rows,
                &m.name,
                xr,
                "-(Vt' + R w')/(R w0)",
                &ratio,
                p,
                &|x| x < chi_g,
            );
            f_r.push(series(&format!("{}, Chung & Ooi", m.name), p.to_vec()));
        }
        f_r.push(series(&format!("{}, grainfall", m.name), ratio));
        f_r.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            r_ratio,
        ));
        f_t.push(series(&format!("{}, grainfall", m.name), recoil.clone()));
        f_t.push(series(
            &format!("{}, rigid body (gross sliding)", m.name),
            r_recoil,
        ));
        let pname8 = if big.is_none() {
            "Sphere vs rigid surface (Test 6)"
        } else {
            "Two spheres impact (case A)"
        };
        if m.name == "Al alloy" {
            let p = series_of(&recoil_paper, pname8);
            against_paper(
                &mut rows,
                &m.name,
                xt,
                "tan recoil (Vt' + R w')/Vn'",
                &recoil,
                p,
                &|x| x / mu > psi_g,
            );
            f_t.push(series(&format!("Chung & Ooi: {pname8}"), p.to_vec()));
            if big.is_some() {
                let pb = series_of(&recoil_paper, "Two spheres impact (case B)");
                f_t.push(series(
                    "Chung & Ooi: Two spheres impact (case B)",
                    pb.to_vec(),
                ));
            }
        }
    }
    notes.push("The digitised recoil curve (Kratos' benchmark8_graph2) carries no material name; it is compared with the Al-alloy run.".into());
    let (title, stem_note) = match big {
        None => ("spinning sphere on a rigid plane, normal impact", "test6"),
        Some(_) => (
            "spinning sphere on a larger free sphere (R2 = 0.5 m, 1000 x density), normal impact",
            "test8",
        ),
    };
    Ok(TestReport {
        number,
        title: title.into(),
        rows,
        figures: vec![
            figure(
                &format!("{stem_note}_contact_velocity_ratio"),
                &format!("Test {number}: contact-point tangential velocity ratio"),
                xr,
                "-(Vt' + R w')/(R w0)",
                f_r,
            ),
            figure(
                &format!("{stem_note}_recoil"),
                &format!("Test {number}: tangent of the recoil angle"),
                "tangent of the incident angle R w0/Vn",
                "tangent of the recoil angle (Vt' + R w')/Vn'",
                f_t,
            ),
        ],
        notes,
    })
}

/// Test 6: Al alloy and nylon (R = 0.1 m) spinning at w0, hitting a rigid plane at 0.2 m/s,
/// e = 0.5, mu = 0.4.
pub fn test6(quick: bool) -> Result<TestReport> {
    spin_test(6, None, quick)
}

/// Test 8: as test 6, onto a free sphere of R2 = 0.5 m with 1000 times the density.
pub fn test8(quick: bool) -> Result<TestReport> {
    spin_test(8, Some(1000.0), quick)
}

// ---------------------------------------------------------------------------------------------
// Test 7: counter-spinning identical spheres.

/// One test-7 impact: two spheres of `m`, R = 0.1 m, each at 0.2 m/s towards the other, with
/// opposite spins +-w0 (their contact points move together), Tsuji beta `beta`.
pub fn test7_impact(m: &Material, beta: f64, w0: f64) -> Result<ImpactResult> {
    let mut s = test7_spec(m);
    s.spin = w0;
    s.target_spin = -w0;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

fn test7_spec(m: &Material) -> ImpactSpec {
    let mut s = plate_spec(m.clone(), 0.1);
    s.target = Target::Sphere;
    s.wall = WallMaterial::SameAsParticle;
    s.speed = 0.2;
    s.target_speed = 0.2;
    s
}

/// Test 7: two identical spheres (Al alloy, copper; R = 0.1 m) at +-0.2 m/s spinning at +-w0,
/// e = 0.5, mu = 0.4: the contact points move together, so no tangential force acts: Vt' = 0
/// and w' = w0 (the test catches sign errors in the relative velocity).
pub fn test7(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let (mut f_v, mut f_w) = (Vec::new(), Vec::new());
    let x_name = "spin w0 (rad/s)";
    for m in [al_alloy(0.4), copper()] {
        let mut s = test7_spec(&m);
        let (beta, reached) = tune(&mut s, 0.5)?;
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}",
            m.name
        ));
        let (mut v, mut w) = (Vec::new(), Vec::new());
        for w0 in spins(quick) {
            let r = test7_impact(&m, beta, w0)?;
            v.push((w0, r.rebound_tangential_velocity_m_s));
            w.push((w0, r.rebound_spin_rad_s));
            check(
                &mut rows,
                &m.name,
                x_name,
                w0,
                "centre tangential velocity Vt' (m/s, absolute)",
                r.rebound_tangential_velocity_m_s,
                0.0,
                "no slip (contact points move together)",
                Some(1e-9),
            );
            check(
                &mut rows,
                &m.name,
                x_name,
                w0,
                "rebound spin w' (rad/s)",
                r.rebound_spin_rad_s,
                w0,
                "no slip (contact points move together)",
                Some(0.01),
            );
        }
        f_v.push(series(&format!("{}, grainfall", m.name), v));
        f_w.push(series(&format!("{}, grainfall", m.name), w));
    }
    let w_all = spins(quick);
    f_v.push(series(
        "no slip: Vt' = 0",
        w_all.iter().map(|&x| (x, 0.0)).collect(),
    ));
    f_w.push(series(
        "no slip: w' = w0",
        w_all.iter().map(|&x| (x, x)).collect(),
    ));
    notes.push("The paper's curves of test 7 are these limits (Kratos' digitised file holds Vt' = 0 at every w0); no separate digitised data are used.".into());
    Ok(TestReport {
        number: 7,
        title: "two identical counter-spinning spheres, normal impact".into(),
        rows,
        figures: vec![
            figure(
                "test7_tangential_velocity",
                "Test 7: tangential velocity of the centre after impact",
                "initial angular velocity (rad/s)",
                "tangential velocity after impact (m/s)",
                f_v,
            ),
            figure(
                "test7_rebound_spin",
                "Test 7: angular velocity after impact",
                "initial angular velocity (rad/s)",
                "angular velocity after impact (rad/s)",
                f_w,
            ),
        ],
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_weight_is_the_beta_function_value() {
        // int_0^1 (1 - x^p)^(1/2) dx = Gamma(1 + 1/p) Gamma(3/2) / Gamma(1/p + 3/2), p = 5/2:
        // 0.887264 * 0.886227 / 0.961766 = 0.817576.
        assert!((hertz_overlap_weight() - 0.817_576).abs() < 1e-5);
    }

    #[test]
    fn every_digitised_point_is_read() {
        for r in [
            T1_FORCE_OVERLAP,
            T1_FORCE_TIME,
            T2_FORCE_OVERLAP,
            T4_ET,
            T4_SPIN,
            T4_ANGLE,
            T5_SPIN,
            T6_RATIO,
            T8_RECOIL,
        ] {
            let d = digitised(r).unwrap();
            let points: usize = d.iter().map(|(_, p)| p.len()).sum();
            let lines = r.1.lines().skip(1).filter(|l| !l.trim().is_empty()).count();
            assert_eq!(points, lines, "{}", r.0);
            assert!(
                d.iter().all(|(s, p)| !s.is_empty() && p.len() >= 2),
                "{}",
                r.0
            );
        }
        let e = digitised(("t.csv", "series,x,y\na,1,2\na,1,zz\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv:3: y: 'zz' is not a number"), "{e}");
    }

    #[test]
    fn interpolation_is_linear_and_refuses_extrapolation() {
        let p = [(2.0, 4.0), (0.0, 0.0), (1.0, 1.0)];
        assert_eq!(interp(&p, 0.5), Some(0.5));
        assert_eq!(interp(&p, 1.5), Some(2.5));
        assert_eq!(interp(&p, 2.5), None);
        assert_eq!(interp(&p, -0.1), None);
    }

    #[test]
    fn gross_sliding_starts_before_the_rigid_transition() {
        // For kappa = 0.87, e = 0.98: max(3.5 + 0.766, 6.93 - 0.751) = 6.179 < 3.5 (1 + e).
        let k = 0.87;
        let psi = psi_gross(k, 0.98);
        assert!((psi - (3.5 * 1.98 - 2.0 * 0.98 / (3.0 * k))).abs() < 1e-12);
        assert!(psi < 3.5 * 1.98);
        // Elastic and frictionless limits: e = 0 leaves only the loading condition.
        assert!((psi_gross(k, 0.0) - (3.5 + 2.0 / (3.0 * k))).abs() < 1e-12);
    }
}
