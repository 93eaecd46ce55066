//! The contact sub-model options that `impact`, `drop`, `validate` and `bench` share.

use anyhow::Result;
use clap::Args;
use grainfall::contact::ContactOptions;
use grainfall::io::scenario::{ContactKeywords, Scenario};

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
    /// The options given, as the library's keywords.
    fn keywords(&self) -> ContactKeywords {
        ContactKeywords {
            tangential: self.tangential.clone(),
            tangential_damping: self.tangential_damping.clone(),
            x_gammat: self.x_gammat,
            tangential_beta: self.tangential_beta,
            tangential_restitution: self.tangential_restitution,
            rolling: self.rolling.clone(),
            k_roll: self.k_roll,
            gamma_roll: self.gamma_roll,
            rolling_friction: self.rolling_friction,
        }
    }

    /// The options given, over `base`.
    pub fn options(&self, base: ContactOptions) -> Result<ContactOptions> {
        Ok(self.keywords().options(base)?)
    }

    /// Writes the options given into a scenario's `[physics]` and `material.rolling_friction`.
    pub fn apply(&self, sc: &mut Scenario) {
        sc.set_contact_keywords(&self.keywords());
    }
}
