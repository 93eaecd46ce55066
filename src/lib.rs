//! # grainfall — a discrete element method simulator for granular materials
//!
//! grainfall simulates spheres with Hertz normal contacts, simplified Mindlin tangential
//! contacts with Coulomb friction, and the mass-proportional damping model of Zhou et al.'s
//! "Numerical and experimental verification of a damping model used in DEM".
//!
//! ## Architecture
//!
//! Data is kept apart from the algorithms that step it:
//!
//! - [`particles::ParticleSet`] — spheres, structure-of-arrays;
//! - [`walls::WallSet`] — plane walls, their motion and recorded forces;
//! - [`contact::ContactSet`] — the Verlet pair list with each pair's tangential history;
//! - [`pipeline::Pipeline`] — the velocity-Verlet step over them (scratch space only);
//! - [`contact`] — the contact law, one small type per sub-model: [`contact::normal`] (Hertz),
//!   [`contact::tangential`] (Mindlin + Coulomb), [`contact::damping`] (paper, Tsuji, none);
//! - [`observe`] — read-only observers (energies, coordination, unbalanced force ratio);
//! - [`protocol`] — study protocols written on the public API (impact, preparation, drop):
//!   typed settings in (e.g. [`protocol::drop::DropSettings`]), results out, reports through a
//!   [`protocol::Monitor`] generic over each protocol's own types ([`protocol::Protocol`]);
//!   the pieces they share are in [`protocol::setup`];
//! - [`io`] — the edges: scenario files become typed settings
//!   ([`io::scenario::Scenario::drop_settings`]), and the run folder's files are monitors in
//!   [`io::monitors`], one per kind of file, combined by [`io::monitors::Monitors`];
//! - [`guard`] — instability detection between steps;
//! - [`Simulation`] — the handle that ties them together.
//!
//! All quantities are SI inside; millimetres and kPa appear only at the edges, with the unit in
//! the name.
//!
//! ## Example
//!
//! ```
//! use grainfall::{Simulation, Material, Vec3, ContactModel, walls::Wall};
//! let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
//! let al = sim.add_material(Material::paper_aluminium()).unwrap();
//! sim.add_sphere(Vec3::new(0.0, 0.0, 0.0041), 0.004, al).unwrap();
//! sim.walls.add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
//! sim.set_dt_fraction(0.2).unwrap();
//! sim.run(100).unwrap();
//! assert!(sim.particles.pos(0).z < 0.0041);
//! ```

pub mod analysis;
pub mod columns;
pub mod contact;
pub mod error;
pub mod format;
pub mod guard;
pub mod io;
pub mod material;
pub mod math;
pub mod neighbor;
pub mod observe;
pub mod particles;
pub mod pipeline;
pub mod protocol;
pub mod psd;
pub mod scoped;
pub mod sim;
pub mod team;
pub mod timestep;
pub mod walls;

pub use contact::ContactModel;
pub use error::{Error, Result};
pub use material::Material;
pub use math::Vec3;
pub use sim::Simulation;
