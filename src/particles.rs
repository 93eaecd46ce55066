//! The particle store: spheres as structure-of-arrays.
//!
//! Each field is its own column, indexed by the particle's slot, and 3-vectors are three
//! columns (x, y, z; see [`crate::columns`]), so the stepping kernels load and store them as
//! vectors. Read and write a sphere's vectors with the accessors ([`ParticleSet::pos`],
//! [`ParticleSet::set_vel`], ...). Slots may be reordered by the engine (for memory locality);
//! `id` keeps each sphere's permanent identity.

use crate::columns::{Column, Vec3Column};
use crate::error::{Error, Result};
use crate::material::Material;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// All spheres of a simulation, one column per property (SI units).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ParticleSet {
    /// Permanent identity of the sphere in each slot.
    pub id: Vec<u32>,
    /// Centre position, m.
    pub pos: Vec3Column,
    /// Translational velocity, m/s.
    pub vel: Vec3Column,
    /// Angular velocity, rad/s.
    pub omega: Vec3Column,
    /// Radius, m.
    pub radius: Column,
    /// Mass, kg.
    pub mass: Column,
    /// Moment of inertia about the centre, kg m^2 (2/5 m R^2 for a solid sphere).
    pub inertia: Column,
    /// Index into the simulation's material table.
    pub material: Vec<u16>,
    /// Total force of the last force evaluation (contacts, gravity and damping), N.
    pub force: Vec3Column,
    /// Total torque of the last force evaluation, N m.
    pub torque: Vec3Column,
    /// Id of the sphere in each slot in packing files (`grainfall import` and `export`, the
    /// Python `Sample.ids`): an imported sphere's id in its file. Empty when no sphere has one:
    /// then every id is the permanent identity + 1 (LAMMPS' 1..N); see [`ParticleSet::file_id`].
    #[serde(default, with = "crate::format::since_v4")]
    pub file_ids: Vec<i64>,
}

impl ParticleSet {
    /// An empty store.
    pub fn new() -> ParticleSet {
        ParticleSet::default()
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether the store is empty.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Centre position of sphere `i`, m.
    #[inline]
    pub fn pos(&self, i: usize) -> Vec3 {
        self.pos.get(i)
    }
    /// Sets the centre position of sphere `i`, m.
    #[inline]
    pub fn set_pos(&mut self, i: usize, v: Vec3) {
        self.pos.set(i, v);
    }
    /// Translational velocity of sphere `i`, m/s.
    #[inline]
    pub fn vel(&self, i: usize) -> Vec3 {
        self.vel.get(i)
    }
    /// Sets the translational velocity of sphere `i`, m/s.
    #[inline]
    pub fn set_vel(&mut self, i: usize, v: Vec3) {
        self.vel.set(i, v);
    }
    /// Angular velocity of sphere `i`, rad/s.
    #[inline]
    pub fn omega(&self, i: usize) -> Vec3 {
        self.omega.get(i)
    }
    /// Sets the angular velocity of sphere `i`, rad/s.
    #[inline]
    pub fn set_omega(&mut self, i: usize, v: Vec3) {
        self.omega.set(i, v);
    }
    /// Total force on sphere `i` at the last evaluation, N.
    #[inline]
    pub fn force(&self, i: usize) -> Vec3 {
        self.force.get(i)
    }
    /// Total torque on sphere `i` at the last evaluation, N m.
    #[inline]
    pub fn torque(&self, i: usize) -> Vec3 {
        self.torque.get(i)
    }

    /// Adds a solid sphere of radius `radius` (m) of material `material` (with index
    /// `material_index` in the simulation's table) at `pos` (m), at rest. Returns its slot.
    pub fn add_sphere(
        &mut self,
        pos: Vec3,
        radius: f64,
        material: &Material,
        material_index: u16,
    ) -> Result<usize> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::param("radius", radius, "radius > 0 m"));
        }
        if !pos.is_finite() {
            return Err(Error::param(
                "position",
                format!("{pos} m"),
                "finite coordinates",
            ));
        }
        let mass = material.density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let slot = self.len();
        self.id.push(slot as u32);
        self.pos.push(pos);
        self.vel.push(Vec3::ZERO);
        self.omega.push(Vec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.material.push(material_index);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        if !self.file_ids.is_empty() {
            // Beside imported spheres, a new one takes the next id after the largest, so that
            // ids stay unique (a linear scan: only samples with file ids pay it).
            let next = self.file_ids.iter().copied().max().unwrap_or(0) + 1;
            self.file_ids.push(next);
        }
        Ok(slot)
    }

    /// Changes the radius of sphere `i` to `radius` (m), keeping its density: mass and inertia
    /// follow. Used by growth protocols.
    pub fn set_radius(&mut self, i: usize, radius: f64, density: f64) {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.radius[i] = radius;
        self.mass[i] = mass;
        self.inertia[i] = 0.4 * mass * radius * radius;
    }

    /// Largest radius, m (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// Smallest radius, m (infinite when empty).
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// The packing-file id of the sphere in slot `i`: its file's id if it was imported, else
    /// its permanent identity + 1.
    pub fn file_id(&self, i: usize) -> i64 {
        match self.file_ids.get(i) {
            Some(&f) => f,
            None => self.id[i] as i64 + 1,
        }
    }

    /// Sets the packing-file ids, by slot (`ids.len()` must be the number of spheres).
    pub fn set_file_ids(&mut self, ids: Vec<i64>) -> Result<()> {
        if ids.len() != self.len() {
            return Err(Error::param(
                "file ids",
                ids.len(),
                &format!("one per sphere ({})", self.len()),
            ));
        }
        self.file_ids = ids;
        Ok(())
    }

    /// Slot of the sphere with permanent identity `id`, if present (linear search).
    pub fn slot_of(&self, id: u32) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Applies the permutation `order` (new slot k holds old slot `order[k]`) to every column.
    ///
    /// # Panics
    /// If `order` is not as long as the set.
    pub fn permute(&mut self, order: &[usize]) {
        assert_eq!(order.len(), self.len(), "a permutation of every slot");
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            let old = std::mem::take(v);
            v.extend(order.iter().map(|&k| old[k]));
        }
        // In place through one scratch list: the length, and so the zero padding, stays (a
        // column built again value by value costs several times the copies).
        let mut tmp: Vec<f64> = Vec::with_capacity(order.len());
        let mut col = |v: &mut [f64]| {
            tmp.clear();
            tmp.extend(order.iter().map(|&k| v[k]));
            v.copy_from_slice(&tmp);
        };
        for c in [
            &mut self.pos,
            &mut self.vel,
            &mut self.omega,
            &mut self.force,
            &mut self.torque,
        ] {
            col(&mut c.x);
            col(&mut c.y);
            col(&mut c.z);
        }
        col(&mut self.radius);
        col(&mut self.mass);
        col(&mut self.inertia);
        apply(&mut self.id, order);
        apply(&mut self.material, order);
        if !self.file_ids.is_empty() {
            apply(&mut self.file_ids, order);
        }
    }

    /// Whether every column has one entry per sphere.
    pub fn is_consistent(&self) -> bool {
        let n = self.id.len();
        [&self.pos, &self.vel, &self.omega, &self.force, &self.torque]
            .iter()
            .all(|c| c.is_consistent() && c.len() == n)
            && [&self.radius, &self.mass, &self.inertia]
                .iter()
                .all(|c| c.len() == n)
            && self.material.len() == n
            && (self.file_ids.is_empty() || self.file_ids.len() == n)
    }
}
