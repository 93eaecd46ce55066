//! Walls: infinite planes that spheres touch from one side.
//!
//! A wall is a point on the plane and a unit normal pointing into the region where the spheres
//! are. It moves with a prescribed velocity (or is placed directly between steps), can be
//! switched off, and records the total force the spheres exert on it at each step.

use crate::error::{Error, Result};
use crate::material::{Material, PairProps};
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// What a wall is made of, for the contact laws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum WallMaterial {
    /// The touching sphere's own material (sphere–plate contact of like materials: E* = G/(1-nu)).
    #[default]
    SameAsParticle,
    /// A rigid wall: E* = E/(1 - nu^2) of the sphere's material.
    Rigid,
    /// A wall of the simulation's material with this index (a scenario's `wall = "steel"`):
    /// E*, G* and friction mixed from the sphere's material and the wall's as for two spheres.
    Material(u16),
}

impl WallMaterial {
    /// Pair properties of a sphere of material `m` against a wall of this material (a rigid
    /// wall takes the sphere's friction). A wall of a material of the table is taken as the
    /// sphere's own here: use [`WallMaterial::pair_props_in`] for it.
    pub fn pair_props(self, m: &Material) -> PairProps {
        match self {
            WallMaterial::SameAsParticle | WallMaterial::Material(_) => PairProps::between(m, m),
            WallMaterial::Rigid => PairProps::against_rigid(m, m.friction),
        }
    }

    /// Pair properties of a sphere of material `m` against a wall of this material, a
    /// [`WallMaterial::Material`] looked up in `materials` (the simulation's table; an index
    /// outside it is taken as the sphere's own material).
    pub fn pair_props_in(self, m: &Material, materials: &[Material]) -> PairProps {
        match self {
            WallMaterial::Material(k) => match materials.get(k as usize) {
                Some(w) => PairProps::between(m, w),
                None => PairProps::between(m, m),
            },
            other => other.pair_props(m),
        }
    }
}

/// One plane wall.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Wall {
    /// A name for reports ("floor", "top", "x-").
    pub name: String,
    /// A point on the plane, m.
    pub point: Vec3,
    /// Unit normal pointing towards the spheres.
    pub normal: Vec3,
    /// Velocity the wall moves with, m/s (applied by the pipeline every step).
    pub velocity: Vec3,
    /// Material of the wall.
    pub material: WallMaterial,
    /// Whether the wall takes part in contacts.
    pub active: bool,
    /// Area the wall's force is spread over, m^2, for stress reports (None: unknown).
    pub area: Option<f64>,
    /// Total force exerted by the spheres on the wall during the last step, N.
    pub force: Vec3,
}

impl Wall {
    /// A fixed, active wall through `point` with normal `normal` (normalised here).
    pub fn new(name: &str, point: Vec3, normal: Vec3) -> Result<Wall> {
        let n = normal.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::param(
                &format!("wall {name}: normal"),
                format!("{normal}"),
                "a non-zero finite vector",
            ));
        }
        if !point.is_finite() {
            return Err(Error::param(
                &format!("wall {name}: point"),
                format!("{point} m"),
                "finite coordinates",
            ));
        }
        Ok(Wall {
            name: name.to_string(),
            point,
            normal: normal / n,
            velocity: Vec3::ZERO,
            material: WallMaterial::SameAsParticle,
            active: true,
            area: None,
            force: Vec3::ZERO,
        })
    }

    /// Signed distance of point `p` from the plane along the normal, m.
    #[inline]
    pub fn distance(&self, p: Vec3) -> f64 {
        (p - self.point).dot(self.normal)
    }

    /// Normal stress the spheres exert on the wall, Pa (force along -normal over area);
    /// None if the area is unknown.
    pub fn normal_stress(&self) -> Option<f64> {
        self.area.map(|a| -self.force.dot(self.normal) / a)
    }
}

/// The walls of a simulation, addressed by index or name.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallSet {
    /// The walls, in the order they were added.
    pub walls: Vec<Wall>,
}

impl WallSet {
    /// An empty set.
    pub fn new() -> WallSet {
        WallSet::default()
    }

    /// Adds a wall, returning its index.
    pub fn add(&mut self, wall: Wall) -> usize {
        self.walls.push(wall);
        self.walls.len() - 1
    }

    /// Index of the wall named `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.walls.iter().position(|w| w.name == name)
    }

    /// The wall named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Wall> {
        self.walls.iter().find(|w| w.name == name)
    }

    /// The wall named `name`, mutably.
    pub fn by_name_mut(&mut self, name: &str) -> Option<&mut Wall> {
        self.walls.iter_mut().find(|w| w.name == name)
    }

    /// Number of walls.
    pub fn len(&self) -> usize {
        self.walls.len()
    }

    /// Whether there are no walls.
    pub fn is_empty(&self) -> bool {
        self.walls.is_empty()
    }

    /// Adds the six walls of an axis-aligned box [lo, hi] with normals pointing inwards, named
    /// `x-`, `x+`, `y-`, `y+`, `floor`, `top`, with their face areas set.
    pub fn add_box(&mut self, lo: Vec3, hi: Vec3) -> Result<()> {
        let d = hi - lo;
        if !(d.x > 0.0 && d.y > 0.0 && d.z > 0.0) {
            return Err(Error::param(
                "box",
                format!("{lo} m .. {hi} m"),
                "hi > lo in every direction",
            ));
        }
        let faces = [
            ("x-", lo, Vec3::X, d.y * d.z),
            ("x+", hi, -Vec3::X, d.y * d.z),
            ("y-", lo, Vec3::Y, d.x * d.z),
            ("y+", hi, -Vec3::Y, d.x * d.z),
            ("floor", lo, Vec3::Z, d.x * d.y),
            ("top", hi, -Vec3::Z, d.x * d.y),
        ];
        for (name, p, n, area) in faces {
            let mut w = Wall::new(name, p, n)?;
            w.area = Some(area);
            self.add(w);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_pair_properties_follow_the_wall_material() {
        // Like materials: E* = E / (2 (1 - nu^2)) = G / (1 - nu); a rigid wall has twice that,
        // E / (1 - nu^2) = 2 G / (1 - nu). Both take the sphere's friction.
        let m = Material::paper_aluminium();
        let same = WallMaterial::SameAsParticle.pair_props(&m);
        let rigid = WallMaterial::Rigid.pair_props(&m);
        let like = m.shear_modulus / (1.0 - m.poisson);
        assert!(
            (same.e_star - like).abs() <= 1e-12 * like,
            "{}",
            same.e_star
        );
        assert!(
            (rigid.e_star - 2.0 * like).abs() <= 1e-12 * like,
            "{}",
            rigid.e_star
        );
        assert_eq!((same.friction, rigid.friction), (m.friction, m.friction));
    }
}
