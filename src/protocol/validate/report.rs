//! What the benchmark reports: one row per comparison, one figure per axes of the paper, one
//! report per test and the summary line of each; and the helpers the tests make them with.

use serde::Serialize;

/// Name of the reference in every row compared with the paper's curves.
pub const PAPER: &str = "Chung & Ooi (2011), digitised (Kratos DEMApplication tests)";
/// Name of the rigid-body reference.
pub const RIGID: &str = "rigid-body impulse theory (gross sliding)";
/// Name of the Hertz reference.
pub const HERTZ: &str = "Hertz theory";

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

fn rel(sim: f64, reference: f64) -> f64 {
    (sim - reference).abs() / reference.abs()
}

/// Where the rows of one comparison go and what they stand at: the material and the abscissa
/// (what it is, with its unit, and its value).
pub(super) struct At<'a> {
    rows: &'a mut Vec<Row>,
    material: &'a str,
    x_name: &'a str,
    x: f64,
}

/// The rows of `material` at `x` (`x_name`: what x is, with its unit), added to `rows`.
pub(super) fn at<'a>(rows: &'a mut Vec<Row>, material: &'a str, x_name: &'a str, x: f64) -> At<'a> {
    At {
        rows,
        material,
        x_name,
        x,
    }
}

impl At<'_> {
    /// Adds a row reported only, its error absolute; the caller makes it a check.
    fn push(&mut self, quantity: &str, simulated: f64, reference: f64, source: &str) -> &mut Row {
        self.rows.push(Row {
            material: self.material.into(),
            x_name: self.x_name.into(),
            x: self.x,
            quantity: quantity.into(),
            simulated,
            reference,
            source: source.into(),
            error: (simulated - reference).abs(),
            absolute_error: true,
            tolerance: None,
            pass: None,
            regime: String::new(),
        });
        self.rows.last_mut().expect("a row was just added")
    }

    /// A check of `simulated` against `reference` from `source`: the error relative (absolute
    /// against a reference of zero), passing within `tolerance` (None: reported only).
    pub(super) fn check(
        &mut self,
        quantity: &str,
        simulated: f64,
        reference: f64,
        source: &str,
        tolerance: Option<f64>,
    ) {
        let row = self.push(quantity, simulated, reference, source);
        if reference != 0.0 {
            row.absolute_error = false;
            row.error = rel(simulated, reference);
        }
        row.tolerance = tolerance;
        row.pass = tolerance.map(|t| row.error <= t);
    }

    /// A check against the rigid-body impulse theory of gross sliding, within 1% (the
    /// benchmark's standard for a closed form).
    pub(super) fn rigid(&mut self, quantity: &str, simulated: f64, reference: f64) {
        self.check(quantity, simulated, reference, RIGID, Some(0.01));
    }

    /// A shape check: `ok` says whether `simulated` satisfies the bound `bound`.
    pub(super) fn shape(&mut self, quantity: &str, simulated: f64, bound: f64, ok: bool) {
        let source = "derived bound (sticking / micro-slip regime)";
        let row = self.push(quantity, simulated, bound, source);
        row.tolerance = Some(0.0);
        row.pass = Some(ok);
    }

    /// A point against the paper's digitised curve, reported only; `regime` is grainfall's
    /// regime there (`gross sliding` or `sticking`; empty where no regime applies).
    pub(super) fn paper(&mut self, quantity: &str, simulated: f64, reference: f64, regime: &str) {
        self.push(quantity, simulated, reference, PAPER).regime = regime.into();
    }
}

pub(super) fn series(label: &str, points: Vec<(f64, f64)>) -> FigureSeries {
    FigureSeries {
        label: label.into(),
        points,
    }
}

/// grainfall's series of `material` and, beside it, the rigid-body theory's (where the
/// contact slides throughout).
pub(super) fn with_rigid(
    figure: &mut Vec<FigureSeries>,
    material: &str,
    grainfall: Vec<(f64, f64)>,
    rigid: Vec<(f64, f64)>,
) {
    figure.push(series(&format!("{material}, grainfall"), grainfall));
    figure.push(series(
        &format!("{material}, rigid body (gross sliding)"),
        rigid,
    ));
}

pub(super) fn figure(stem: &str, title: &str, x: &str, y: &str, s: Vec<FigureSeries>) -> Figure {
    Figure {
        stem: stem.into(),
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series: s,
    }
}
