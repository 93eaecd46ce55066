//! A press: a wall that advances at a constant speed until the normal stress it carries
//! stays at a target for a while, then stops (backing off first where it starts above the
//! target) (a seating load applied by a slow plate, strain-controlled, so
//! there is no feedback loop to oscillate).

use crate::sim::Simulation;

/// Presses wall `wall` along its normal at `speed` until it carries `target_pa`.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Press {
    /// Wall index.
    pub wall: usize,
    /// Target normal stress, Pa.
    pub target_pa: f64,
    /// Advance speed, m/s. The bulk's dynamic pressure rho phi v^2 must stay well below the
    /// target, or the plate's momentum, not the packing's stiffness, sets the stress.
    pub speed: f64,
    /// Consecutive steps the stress must stay at or above the target before the press stops
    /// (single collisions of loose spheres give short spikes, a jammed packing a lasting load).
    pub hold_steps: u32,
    /// Consecutive steps at or above the target so far.
    pub held: u32,
    /// Whether the wall first backs off: set where the press starts on a packing that already
    /// carries more than the target (growth in a prism a few diameters wide jams it, since the
    /// walls lower the packing fraction a random packing reaches), cleared once the stress has
    /// fallen to the target, after which the wall presses as usual.
    #[serde(default)]
    pub relieving: bool,
}

impl Press {
    /// Sets the wall moving, or stops it once the stress of the last step reached the target.
    /// Returns true when the target is reached.
    pub fn update(&mut self, sim: &mut Simulation) -> bool {
        let w = &mut sim.walls.walls[self.wall];
        let stress = w.normal_stress().unwrap_or(0.0);
        if self.relieving {
            if stress > self.target_pa {
                w.velocity = -w.normal * self.speed;
                return false;
            }
            self.relieving = false;
        }
        if stress >= self.target_pa {
            self.held += 1;
        } else {
            self.held = 0;
        }
        if self.held >= self.hold_steps {
            w.velocity = crate::Vec3::ZERO;
            true
        } else {
            // Until the wall first touches a sphere there is nothing to load: close the gap at
            // four times the pressing speed.
            let untouched = w.force.norm2() == 0.0;
            w.velocity = w.normal
                * if untouched {
                    4.0 * self.speed
                } else {
                    self.speed
                };
            false
        }
    }
}
