//! The contact sub-model options that `impact`, `drop`, `validate` and `bench` share.

use anyhow::Result;
use clap::Args;
use grainfall::contact::{ContactOptions, RollingModel, TangentialDamping, TangentialModel};
use grainfall::io::scenario::Scenario;

/// `--tangential`, `--tangential-damping` and `--rolling` with their parameters. Each left out
/// keeps what the run had (the scenario's, or the paper's law).
#[derive(Args, Debug, Clone, Default)]
pub struct ContactArgs {
    /// Tangential law: mindlin (the paper's), mindlin_rescale, mindlin/force,
    /// mindlin_rescale/force (LAMMPS' variants), mindlin_deresiewicz (micro-slip with
    /// Masing's rule, Thornton et al. 2011; not with --rolling sds), frictionless.
    #[arg(long)]
    pub tangential: Option<String>,
    /// Tangential dashpot inside the Coulomb cap: none (the paper's), x_gammat (LAMMPS: eta_t =
    /// x_gammat eta_n; needs --damping tsuji), tsuji (EDEM: 2 beta_t sqrt(m* k_t)).
    #[arg(long)]
    pub tangential_damping: Option<String>,
    /// LAMMPS' x_gammat for --tangential-damping x_gammat (>= 0; default 1).
    #[arg(long, allow_negative_numbers = true)]
    pub x_gammat: Option<f64>,
    /// beta_t for --tangential-damping tsuji (0..=1; default: the damping's beta).
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "tangential_restitution"
    )]
    pub tangential_beta: Option<f64>,
    /// Tangential restitution e for --tangential-damping tsuji, instead of --tangential-beta:
    /// beta_t = sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2).
    #[arg(long, allow_negative_numbers = true)]
    pub tangential_restitution: Option<f64>,
    /// Rolling resistance: none (the paper's), constant-torque (EDEM's rolling friction:
    /// mu_r R* F_n against the relative rolling), sds (LAMMPS' spring-dashpot-slider, with
    /// --k-roll and --gamma-roll; its slider is --rolling-friction).
    #[arg(long)]
    pub rolling: Option<String>,
    /// SDS rolling spring stiffness, N/m (> 0).
    #[arg(long, allow_negative_numbers = true)]
    pub k_roll: Option<f64>,
    /// SDS rolling dashpot coefficient, N s/m (>= 0; default 0).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma_roll: Option<f64>,
    /// Rolling friction coefficient mu_r of the spheres (>= 0).
    #[arg(long, allow_negative_numbers = true)]
    pub rolling_friction: Option<f64>,
}

impl ContactArgs {
    /// The options given, over `base`.
    pub fn options(&self, base: ContactOptions) -> Result<ContactOptions> {
        let mut o = base;
        if let Some(t) = &self.tangential {
            o.tangential = TangentialModel::from_name(t)?;
        }
        if self.tangential_damping.is_some()
            || self.x_gammat.is_some()
            || self.tangential_beta.is_some()
            || self.tangential_restitution.is_some()
        {
            let name = match (&self.tangential_damping, base.tangential_damping) {
                (Some(n), _) => n.clone(),
                (None, b) => b.name().to_string(),
            };
            let x = match base.tangential_damping {
                TangentialDamping::XGammat(x) => x,
                _ => 1.0,
            };
            o.tangential_damping = TangentialDamping::from_name(
                &name,
                self.x_gammat.unwrap_or(x),
                self.tangential_beta,
                self.tangential_restitution,
            )?;
        }
        if self.rolling.is_some() || self.k_roll.is_some() || self.gamma_roll.is_some() {
            let name = self
                .rolling
                .clone()
                .unwrap_or_else(|| base.rolling.name().to_string());
            let (k0, g0) = match base.rolling {
                RollingModel::Sds { k_roll, gamma_roll } => (k_roll, gamma_roll),
                _ => (f64::NAN, 0.0),
            };
            o.rolling = RollingModel::from_name_with(
                &name,
                self.k_roll.unwrap_or(k0),
                self.gamma_roll.unwrap_or(g0),
            )?;
        }
        Ok(o)
    }

    /// Writes the options given into a scenario's `[physics]` and `material.rolling_friction`.
    pub fn apply(&self, sc: &mut Scenario) {
        let ph = &mut sc.physics;
        if let Some(t) = &self.tangential {
            ph.tangential = t.clone();
        }
        if let Some(t) = &self.tangential_damping {
            ph.tangential_damping = t.clone();
        }
        if let Some(x) = self.x_gammat {
            ph.x_gammat = x;
        }
        if self.tangential_beta.is_some() || self.tangential_restitution.is_some() {
            ph.tangential_beta = self.tangential_beta;
            ph.tangential_restitution = self.tangential_restitution;
        }
        if let Some(r) = &self.rolling {
            ph.rolling = r.clone();
        }
        if let Some(k) = self.k_roll {
            ph.k_roll = Some(k);
        }
        if let Some(g) = self.gamma_roll {
            ph.gamma_roll = Some(g);
        }
        if let Some(mu_r) = self.rolling_friction {
            sc.material.rolling_friction = Some(mu_r);
        }
    }
}
