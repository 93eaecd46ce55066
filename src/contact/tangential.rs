//! Tangential contact laws: the spring-slider in the contact plane.
//!
//! Simplified Mindlin (Mindlin 1949, initial tangent stiffness; paper Eq. 2, spec section 2):
//! k_t = 8 G* a, which for two like spheres is k_n 2(1-nu)/(2-nu). The history is the
//! tangential displacement xi of sphere i relative to its partner, and F_t = -k_t(a) xi, so the
//! elastic energy is |F_t|^2 / (2 k_t) whatever the load path. Each step xi is rotated into the
//! current tangent plane (its length kept), incremented by the relative tangential velocity
//! times dt, and capped by Coulomb's law |F_t| <= mu F_n; the energy the slider takes is the
//! friction dissipation.
//!
//! LAMMPS' variants of `pair granular`'s `tangential` keyword ([`MindlinHistory`], one row each
//! of [`TANGENTIAL_MODELS`]): `mindlin/force` keeps the tangential *force* as the history and
//! increments it by -k_t v_t dt (Thornton et al. 2013, Eq. 18: a stiffness change then does not
//! change the force at once); `mindlin_rescale` and `mindlin_rescale/force` scale the history by
//! a/a_old when the contact radius a shrinks (unloading), since the displacement a smaller
//! contact can hold is smaller. A tangential dashpot ([`crate::contact::TangentialDamping`])
//! adds -eta_t v_t inside the Coulomb cap, as LAMMPS does: when spring plus dashpot exceed
//! mu F_n, the total is scaled to the cap and the spring keeps the rest.

use crate::contact::history::History;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Result of one tangential update.
#[derive(Clone, Copy, Debug)]
pub struct TangentialEval {
    /// Tangential force on sphere i, N.
    pub force: Vec3,
    /// Energy dissipated by sliding during this step, J (>= 0).
    pub slip_energy: f64,
    /// Energy the spring gained because its stiffness changed at fixed displacement,
    /// (k_new - k_old) |xi|^2 / 2, J. The simplified Mindlin law with k_t following the contact
    /// radius is not conservative; this term is what closes the energy balance.
    pub stiffening_energy: f64,
}

/// The simplified Mindlin law with an incremental displacement history and a Coulomb slider.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mindlin;

impl Mindlin {
    /// Tangent stiffness k_t, N/m, from the normal stiffness `k_n` and the pair's
    /// `kt_over_kn` = 4 G*/E*: k_t = 8 G* a = k_n 4 G*/E* (for Hertz, where k_n = 2 E* a).
    #[inline(always)]
    pub fn stiffness(k_n: f64, kt_over_kn: f64) -> f64 {
        k_n * kt_over_kn
    }

    /// Advances the history `hist` by one step of `dt` (s) with relative tangential velocity
    /// `v_t` (m/s) at a contact of unit normal `n`, stiffness `k_t` (N/m) and slip limit
    /// `f_max` = mu F_n (N).
    ///
    /// Energy bookkeeping. Velocity Verlet does trapezoidal work on each step's displacement
    /// ds, so the spring takes W = (k_old x_old + k x).ds / 2 from the spheres. Of W minus the
    /// change of stored energy, the part an elastic step would also show is the stiffening
    /// source S = (k - k_old) x_old.(x_old + ds) / 2; the rest is the slip dissipation D
    /// (zero in an elastic step, f_max |ds| in steady sliding).
    #[inline(always)]
    pub fn update(
        hist: &mut History,
        n: Vec3,
        v_t: Vec3,
        dt: f64,
        k_t: f64,
        f_max: f64,
    ) -> TangentialEval {
        let x_old = rotate_into_plane(hist.xi, n);
        let k_old = hist.k_t;
        let ds = v_t * dt;
        let x_trial = x_old + ds;
        let mut x = x_trial;
        let mut f = x * (-k_t);
        let f2 = f.norm2();
        let stiffening_energy = 0.5 * (k_t - k_old) * x_old.dot(x_trial);
        let mut slip_energy = 0.0;
        if f2 > f_max * f_max {
            let scale = f_max / f2.sqrt();
            x *= scale;
            f *= scale;
            slip_energy = 0.5 * (x_old * k_old + x * k_t).dot(ds) - 0.5 * k_t * x.norm2()
                + 0.5 * k_old * x_old.norm2()
                + stiffening_energy;
        }
        hist.xi = x;
        hist.k_t = k_t;
        TangentialEval {
            force: f,
            slip_energy,
            stiffening_energy,
        }
    }

    /// Forgets the history of a contact that has just opened, returning the stiffening source
    /// of that last step (the spring's stored energy that vanishes with it, less the work of
    /// its last half step), J. Zero if the contact was not touching before.
    #[inline]
    pub fn release(hist: &mut History, n: Vec3, v_t: Vec3, dt: f64) -> f64 {
        let mut s = 0.0;
        if hist.k_t > 0.0 {
            let x_old = rotate_into_plane(hist.xi, n);
            s = -0.5 * hist.k_t * x_old.dot(x_old + v_t * dt);
        }
        *hist = History::default();
        s
    }
}

/// Which history a Mindlin spring keeps and whether it is rescaled on unloading (LAMMPS'
/// `mindlin`, `mindlin/force`, `mindlin_rescale`, `mindlin_rescale/force`), and whether its
/// stiffness follows Mindlin–Deresiewicz's micro-slip (`mindlin_deresiewicz`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MindlinHistory {
    /// The history is the tangential force, N, incremented by -k_t v_t dt (else the
    /// displacement, m, incremented by v_t dt).
    pub force: bool,
    /// The history is scaled by a/a_old (= k_t/k_old) when the contact radius shrinks.
    pub rescale: bool,
    /// Mindlin–Deresiewicz micro-slip (with `force`): the increment is -theta k_t v_t dt,
    /// theta^3 = 1 - |F - F_r| / (c mu F_n), with F_r the force at the last load reversal
    /// (kept in [`History::roll`], so not with SDS rolling; zero, and c = 1, on virgin loading; c = 2 after a reversal,
    /// Masing's rule). See [`Mindlin::micro_slip`].
    #[serde(default)]
    pub micro_slip: bool,
}

/// The result of [`Mindlin::update_general`]: [`TangentialEval`] and the dashpot's share.
#[derive(Clone, Copy, Debug)]
pub struct GeneralEval {
    /// Total tangential force (spring and dashpot, capped), its energies.
    pub eval: TangentialEval,
    /// The tangential dashpot's force on sphere i (-eta_t v_t, or less where the cap acts),
    /// N (its work is taken by the pipeline with the end-of-step velocities).
    pub damping: Vec3,
}

impl Mindlin {
    /// One step of any Mindlin variant, with a tangential dashpot of coefficient `eta` (kg/s;
    /// 0 for none): the history `hist` (a displacement, or a force with `h.force`) is rotated
    /// into the tangent plane, rescaled on unloading with `h.rescale`, incremented, and the
    /// spring plus dashpot force is capped at `f_max` (N). `touching` is false for a contact
    /// that has just opened (then `k_t` is 0 and only the stiffening source counts).
    ///
    /// The cap: with `lammps_cap` (LAMMPS' `x_gammat`), spring plus dashpot are scaled to
    /// `f_max` and the history is set so that the spring holds that less the dashpot; else
    /// Kratos' rule (`DEM_D_Hertz_viscous_Coulomb`, whose results are the digitised reference
    /// curves of Chung & Ooi's benchmark): the spring keeps its trial force while the dashpot
    /// shrinks to fill the cap, and a spring that exceeds the cap alone slides with the
    /// dashpot off.
    ///
    /// Energy: the spring did the trapezoidal work W = -(f_prev + f_s).ds / 2 on the spheres'
    /// relative displacement ds, with f_prev the spring force applied last step and f_s this
    /// step's; the stiffening source S = U_trial - U_0 + (f_prev + f_trial).ds / 2 is what
    /// an uncapped step would give beyond that work (the variants are not conservative), and the
    /// slip dissipation D = U_trial - U + (f_trial - f_s).ds / 2 is zero unless the cap acts.
    /// With `h.micro_slip` (Mindlin–Deresiewicz), the trial force is
    /// [`Mindlin::micro_slip`]'s and the energy the softer spring does not store is slip (the
    /// micro-slip annulus's friction): D = U_el - U + (f_el - f_s).ds / 2, with f_el, U_el the
    /// full-stiffness trial's, and S is that trial's stiffening source.
    ///
    /// Written operation for operation as the batched kernel, so both give the same bits.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn update_general(
        hist: &mut History,
        n: Vec3,
        v_t: Vec3,
        dt: f64,
        k_t: f64,
        f_max: f64,
        h: MindlinHistory,
        eta: f64,
        lammps_cap: bool,
        touching: bool,
    ) -> GeneralEval {
        let k_old = hist.k_t;
        let x_old = rotate_into_plane(hist.xi, n);
        let (f_prev, u0) = if h.force {
            let u0 = if k_old > 0.0 {
                0.5 * x_old.norm2() / k_old
            } else {
                0.0
            };
            (x_old, u0)
        } else {
            (x_old * (-k_old), 0.5 * k_old * x_old.norm2())
        };
        let h0 = if h.rescale && k_t < k_old {
            x_old * (k_t / k_old)
        } else {
            x_old
        };
        let ds = v_t * dt;
        let (x_tr, f_tr, u_tr) = if h.force {
            if touching {
                let f = h0 - ds * k_t;
                (f, f, 0.5 * f.norm2() / k_t)
            } else {
                (Vec3::ZERO, Vec3::ZERO, 0.0)
            }
        } else {
            let x = h0 + ds;
            (x, x * (-k_t), 0.5 * k_t * x.norm2())
        };
        let stiffening_energy = u_tr - u0 + 0.5 * (f_prev + f_tr).dot(ds);
        // Mindlin–Deresiewicz: the softer trial replaces the full-stiffness one (kept as
        // (f_el, u_el) for the slip energy); the reversal point is rotated as the force is.
        let (x_tr, f_tr, u_tr, f_el, u_el) = if h.micro_slip && touching {
            let r_old = rotate_into_plane(hist.roll, n);
            let (f, r) = Mindlin::micro_slip(h0, r_old, ds, k_t, f_max);
            hist.roll = r;
            (f, f, 0.5 * f.norm2() / k_t, f_tr, u_tr)
        } else {
            (x_tr, f_tr, u_tr, f_tr, u_tr)
        };
        let micro = u_el - u_tr + 0.5 * (f_el - f_tr).dot(ds);
        let f_d = v_t * (-eta);
        let f_tot = f_tr + f_d;
        let f2 = f_tot.norm2();
        let (x, f, f_d, slip_energy) = if f2 > f_max * f_max {
            let (x, f_s, f_d) = if lammps_cap {
                // LAMMPS: the total scaled to the cap, the spring holds the rest.
                let f = f_tot * (f_max / f2.sqrt());
                let f_s = f - f_d;
                let x = if h.force { f_s } else { f_s / (-k_t) };
                (x, f_s, f_d)
            } else {
                // Kratos (the benchmark's reference): the spring keeps its trial force and the
                // dashpot shrinks to fill the cap, unless the spring alone exceeds the cap (then
                // it is scaled to it and the dashpot is off); a dashpot against the spring and
                // stronger than it takes the cap plus the spring's force.
                let el = f_tr.norm2().sqrt();
                let vd = f_d.norm2().sqrt();
                let against = f_tr.dot(f_d) < 0.0;
                let spring_slides = if against { vd < el } else { el > f_max };
                if spring_slides {
                    let s = f_max / el;
                    let x = if h.force { f_tr * s } else { x_tr * s };
                    (x, f_tr * s, Vec3::ZERO)
                } else {
                    let fill = if against { f_max + el } else { f_max - el };
                    (x_tr, f_tr, f_d * (fill / vd))
                }
            };
            let u1 = if h.force {
                0.5 * f_s.norm2() / k_t
            } else {
                0.5 * k_t * x.norm2()
            };
            (x, f_s + f_d, f_d, u_el - u1 + 0.5 * (f_el - f_s).dot(ds))
        } else {
            (x_tr, f_tot, f_d, if h.micro_slip { micro } else { 0.0 })
        };
        if touching {
            hist.xi = x;
            hist.k_t = k_t;
        } else {
            *hist = History::default();
        }
        GeneralEval {
            eval: TangentialEval {
                force: f,
                slip_energy,
                stiffening_energy,
            },
            damping: f_d,
        }
    }
}

impl Mindlin {
    /// One Mindlin–Deresiewicz step of the force history at constant-or-varying normal force
    /// (Mindlin & Deresiewicz 1953; the incremental form of Thornton 1991 and Thornton, Cummins
    /// & Cleary 2011, Eq. 13–15, without their mu dF_n (1 - theta) term): from the force `f`
    /// (N, on sphere i, rotated into the tangent plane) and the last load reversal `r` (N; zero
    /// before the first), the displacement increment `ds` (m), the initial tangent stiffness
    /// `k_t` = 8 G* a (N/m) and the slip limit `f_max` = mu F_n (N), returns the trial force
    /// f - theta k_t ds and the reversal point.
    ///
    /// The load reverses when the increment -k_t ds points against f - r: r becomes f.
    /// theta^3 = 1 - |f - r| / (c f_max), c = 1 on virgin loading (r = 0) and 2 after a
    /// reversal (Masing's rule: the unloading curve is the loading curve doubled), clamped at 0
    /// (the Coulomb cap then decides). At constant normal force this integrates Mindlin and
    /// Deresiewicz's curves: loading F = mu F_n (1 - (1 - k_t s / (1.5 mu F_n))^1.5), unloading
    /// from (s*, F*) F = F* - 2 mu F_n (1 - (1 - k_t (s* - s) / (3 mu F_n))^1.5).
    #[inline(always)]
    pub fn micro_slip(f: Vec3, r: Vec3, ds: Vec3, k_t: f64, f_max: f64) -> (Vec3, Vec3) {
        let inc = ds * (-k_t);
        let reverses = inc.dot(f - r) < 0.0;
        let r = if reverses { f } else { r };
        let virgin = r.x == 0.0 && r.y == 0.0 && r.z == 0.0;
        let c = if virgin { 1.0 } else { 2.0 };
        let dev = (f - r).norm2().sqrt();
        let t3 = if f_max > 0.0 {
            // As the kernel's compare-select (not f64::max), for the same bits at 0.
            let t = 1.0 - dev / (c * f_max);
            if t > 0.0 {
                t
            } else {
                0.0
            }
        } else {
            1.0
        };
        (f + inc * t3.cbrt(), r)
    }
}

/// The tangential laws by keyword, as scenario files, `--tangential` and Python take them:
/// (keyword, aliases, what it is). [`TangentialModel::from_name`] builds each.
pub const TANGENTIAL_MODELS: &[(&str, &[&str], &str)] = &[
    (
        "mindlin",
        &[],
        "simplified Mindlin, k_t = 8 G* a, displacement history, Coulomb cap (the paper's law)",
    ),
    (
        "mindlin_rescale",
        &[],
        "as mindlin, the displacement history scaled by a/a_old when the contact radius shrinks (LAMMPS mindlin_rescale)",
    ),
    (
        "mindlin/force",
        &["mindlin_force"],
        "as mindlin, the history is the force, incremented by -k_t v_t dt (LAMMPS mindlin/force)",
    ),
    (
        "mindlin_rescale/force",
        &["mindlin_rescale_force"],
        "mindlin/force with the force history scaled by a/a_old on unloading (LAMMPS mindlin_rescale/force)",
    ),
    (
        "mindlin_deresiewicz",
        &["md"],
        "Mindlin-Deresiewicz micro-slip (Thornton et al. 2011's MD model, Masing's rule): force history, stiffness 8 G* a theta, theta^3 = 1 - |F - F_r|/(c mu F_n) from the last load reversal F_r (c = 1 on virgin loading, 2 after a reversal); not with rolling sds",
    ),
    ("frictionless", &["none"], "no tangential force"),
];

/// Rotates `xi` into the plane normal to `n`, keeping its length, so that a rolling or turning
/// contact neither gains nor loses stored energy.
#[inline(always)]
pub(crate) fn rotate_into_plane(xi: Vec3, n: Vec3) -> Vec3 {
    let len2 = xi.norm2();
    if len2 == 0.0 {
        return xi;
    }
    let p = xi - n * xi.dot(n);
    let p2 = p.norm2();
    if p2 > 0.0 {
        p * (len2 / p2).sqrt()
    } else {
        Vec3::ZERO
    }
}

/// The tangential law of a contact model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TangentialModel {
    /// Simplified Mindlin with Coulomb cap, the paper's law (default).
    Mindlin(Mindlin),
    /// No tangential force at all.
    Frictionless,
    /// A LAMMPS variant of the Mindlin spring (force history, rescaling on unloading).
    MindlinVariant(MindlinHistory),
    /// Mindlin–Deresiewicz micro-slip with Masing's rule (force history; see
    /// [`Mindlin::micro_slip`]).
    MindlinDeresiewicz,
}

impl TangentialModel {
    /// Builds a law from its keyword (see [`TANGENTIAL_MODELS`]).
    pub fn from_name(name: &str) -> crate::error::Result<TangentialModel> {
        let v = |force, rescale| {
            TangentialModel::MindlinVariant(MindlinHistory {
                force,
                rescale,
                micro_slip: false,
            })
        };
        match name {
            "mindlin" => Ok(TangentialModel::Mindlin(Mindlin)),
            "mindlin_rescale" => Ok(v(false, true)),
            "mindlin/force" | "mindlin_force" => Ok(v(true, false)),
            "mindlin_rescale/force" | "mindlin_rescale_force" => Ok(v(true, true)),
            "mindlin_deresiewicz" | "md" => Ok(TangentialModel::MindlinDeresiewicz),
            "frictionless" | "none" => Ok(TangentialModel::Frictionless),
            other => Err(crate::error::Error::param(
                "tangential",
                other,
                &format!("one of {}", crate::contact::keywords(TANGENTIAL_MODELS)),
            )),
        }
    }

    /// The keyword of this law (the first column of [`TANGENTIAL_MODELS`]).
    pub fn name(&self) -> &'static str {
        match self {
            TangentialModel::Mindlin(_) => "mindlin",
            TangentialModel::Frictionless => "frictionless",
            TangentialModel::MindlinDeresiewicz => "mindlin_deresiewicz",
            TangentialModel::MindlinVariant(h) => match (h.force, h.rescale) {
                (false, false) => "mindlin",
                (false, true) => "mindlin_rescale",
                (true, false) => "mindlin/force",
                (true, true) => "mindlin_rescale/force",
            },
        }
    }

    /// The Mindlin spring's history, if the law has one (the paper's law: displacement, no
    /// rescaling).
    #[inline]
    pub fn history(&self) -> Option<MindlinHistory> {
        match self {
            TangentialModel::Mindlin(_) => Some(MindlinHistory::default()),
            TangentialModel::MindlinVariant(h) => Some(*h),
            TangentialModel::MindlinDeresiewicz => Some(MindlinHistory {
                force: true,
                rescale: false,
                micro_slip: true,
            }),
            TangentialModel::Frictionless => None,
        }
    }
}

impl Default for TangentialModel {
    fn default() -> Self {
        TangentialModel::Mindlin(Mindlin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_into_the_tangent_plane_keeps_length() {
        let mut h = History {
            xi: Vec3::new(1e-6, 0.0, 1e-7),
            k_t: 1e5,
            ..Default::default()
        };
        let e = Mindlin::update(&mut h, Vec3::Z, Vec3::ZERO, 1e-6, 1e5, 1e9);
        assert!(h.xi.z.abs() < 1e-20);
        assert!((h.xi.norm() - (1e-12f64 + 1e-14).sqrt()).abs() < 1e-18);
        assert_eq!(e.slip_energy, 0.0);
        assert_eq!(e.stiffening_energy, 0.0);
    }

    #[test]
    fn coulomb_cap_limits_force_and_reports_slip_energy() {
        let mut h = History::default();
        let k = 1e6;
        let fmax = 0.5;
        // displacement 1e-6 m -> trial force 1 N, capped at 0.5 N.
        let e = Mindlin::update(&mut h, Vec3::Z, Vec3::new(1.0, 0.0, 0.0), 1e-6, k, fmax);
        let xi = h.xi;
        assert!((e.force.norm() - fmax).abs() < 1e-12);
        // from rest: (k/2)(0 + x_c).ds - (k/2)|x_c|^2 = (k/2)(0.5e-6 * 1e-6 - 0.25e-12)
        let expected = 0.5 * k * (0.5e-12 - 0.25e-12);
        assert!((e.slip_energy - expected).abs() < 1e-15);
        assert!((xi.norm() - 0.5e-6).abs() < 1e-18);
    }
}
