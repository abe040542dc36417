//! # dem-core
//!
//! Spheres, contact laws, neighbour search and an explicit, deterministic integrator: the
//! engine every DEM crate of the `dem-triaxial` workspace stands on (SPEC §4.1–4.2, §8).
//!
//! Place in the workspace: a leaf (nalgebra, rayon, serde, thiserror only).
//! `dem-fem-coupling` (membrane triangles touching spheres) and `boundary-conditions`
//! (rigid walls, deforming periodic cell) build on the [`ExternalBody`] interface,
//! [`law::surface_contact`] / [`law::plane_contact`], and [`PeriodicCell`];
//! `granular-stats` reads [`World::contacts`] as plain data.
//!
//! ## Conventions
//! - SI units everywhere (m, kg, s, N, Pa, J).
//! - Compression positive for every stress-like value this crate reports: the normal
//!   contact force [`ContactInfo::normal_force`] is >= 0 in compression (no tension).
//!   Kinematic rates (the cell velocity gradient) keep the usual sign (extension positive).
//! - Z is the axial (loading) direction, X and Y lateral.
//! - Contact normals point from body 1 (particle `i`) to body 2 (`j`, or the wall); forces
//!   returned by laws act on body 1.
//! - Velocities are total velocities, mid-step (leapfrog) values; see [`PeriodicCell`].
//! - Determinism: forces are computed per pair in parallel into per-pair slots and summed
//!   per particle in a fixed order; every reduction uses fixed chunks. Results are the
//!   same bits for any number of rayon threads.
//!
//! ## Modules
//! - [`particles`]: the structure-of-arrays store.
//! - [`law`]: the [`ContactLaw`] trait, [`RollingResistanceLinear`] (paper Appendix A),
//!   [`LinearSpring`] (LIGGGHTS `hooke/stiffness` comparison), sphere–surface helpers.
//! - [`domain`]: open space or a periodic cell (deformable, fractional coordinates).
//! - [`neighbor`]: cell lists building the Verlet list.
//! - [`world`]: persistent contacts, force kernel, integrator, energy, external bodies.
//! - [`dump`]: LAMMPS dump reading (`id radius x y z`).
//!
//! ## Interfaces for the other crates
//! - Walls, membrane triangles, platens: implement [`ExternalBody`] (read `&Particles`,
//!   add forces through [`ForceSink`], keep one [`ContactHistory`] per (element,
//!   particle), use the world's law with `R2 = 0` via [`law::surface_contact`] or
//!   [`law::plane_contact`]) and call [`World::step_with`]; or drive the two phases
//!   yourself: [`World::compute_forces`], [`World::force_sink`], [`World::integrate`].
//! - Periodic cell servo: [`World::periodic_cell_mut`] then [`PeriodicCell::set_h`] /
//!   [`PeriodicCell::set_velocity_gradient`] (the cell advances with `L` every step; the
//!   rebuild criterion accounts for the cell change).
//! - Statistics: [`World::contacts`] (plain [`ContactInfo`]), [`World::coordination_number`],
//!   [`World::energy`].
//! - Preparation then shearing: [`World::set_law`], [`World::set_local_damping`],
//!   [`World::set_gravity`]; checkpoints: serde on [`World`] (resumes bitwise).
//!
//! ## Example
//! Two spheres of radius 5 mm collide head-on and bounce off without losing energy (no
//! damping):
//! ```
//! use dem_core::{Domain, Particles, RollingResistanceLinear, Vec3, World, WorldConfig};
//!
//! let mut p = Particles::new(
//!     vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.01001)],
//!     vec![0.005, 0.005],
//!     2650.0,
//! )?;
//! p.set_velocity(0, Vec3::new(0.0, 0.0, 0.1))?;
//! let config = WorldConfig { local_damping: 0.0, ..Default::default() };
//! let mut world = World::new(p, Domain::Open, RollingResistanceLinear::default(), config)?;
//! world.set_time_step(1e-7)?; // ~200 steps per contact
//! let e0 = world.energy().balance();
//! world.run(2000)?;
//! let v = world.particles().velocity[1];
//! assert!(v.z > 0.099, "sphere 1 takes the momentum: {v}");
//! let e1 = world.energy().balance();
//! // Leapfrog conserves energy up to O((omega dt)^2) at contact entry and exit.
//! assert!((e1 - e0).abs() < 1e-4 * e0, "energy {e0} -> {e1}");
//! # Ok::<(), dem_core::Error>(())
//! ```

pub mod domain;
pub mod dump;
mod error;
pub mod law;
pub mod neighbor;
pub mod particles;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;
mod threads;
pub mod world;

pub use domain::{Domain, PeriodicCell};
pub use error::Error;
pub use law::{
    ContactGeometry, ContactHistory, ContactLaw, ContactOutput, ContactRadius, LinearSpring,
    RollingResistanceLinear, Stiffness,
};
pub use particles::Particles;
pub use threads::on_worker;
pub use world::{
    BodyEnergy, ContactInfo, EnergyLedger, EnergyReport, ExternalBody, ForceSink, Timing, World,
    WorldConfig,
};

/// 3-vector of `f64` (nalgebra; the same type parry3d-f64 0.25 uses).
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3x3 matrix of `f64`.
pub type Mat3 = nalgebra::Matrix3<f64>;
