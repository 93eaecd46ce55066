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
//!
//! The module's files, one concern each: [`report`] (the result types and how rows and
//! figures are made), [`setup`] (the paper's materials and the impact set-up every test
//! shares), [`theory`] (the closed forms and regime bounds), [`reference`] (the digitised
//! curves and their reading), and the tests' definitions: [`normal`] (tests 1–3),
//! [`oblique`] (tests 4–5), [`spin`] (tests 6–8).

pub mod normal;
pub mod oblique;
pub mod reference;
pub mod report;
pub mod setup;
pub mod spin;
pub mod theory;

pub use crate::protocol::impact::hertz_overlap_weight;
pub use normal::{test1, test2, test3, test3_restitutions};
pub use oblique::{
    shape_checks_test4, test4, test4_angles, test4_impact, test5, test5_impact, test5_psis,
};
pub use reference::interp;
pub use report::{Figure, FigureSeries, Row, Summary, TestReport, Validation, HERTZ, PAPER, RIGID};
pub use setup::{
    al_alloy, al_oxide, kappa, material, nylon, plate_spec, steel, tune, with_contact,
};
pub use spin::{spin_impact, spin_spec, spins, test6, test7, test7_impact, test8};
pub use theory::{arm_factor, psi_gross, rigid_oblique, stick_bound};

use crate::contact::ContactOptions;
use crate::error::{Error, Result};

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
