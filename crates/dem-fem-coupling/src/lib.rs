//! # dem-fem-coupling
//!
//! Work in progress.

pub mod broad_phase;
mod error;
mod geometry;
pub mod kinematics;
pub mod mesh_contacts;
pub mod nodal_forces;
pub mod sphere_triangle;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use error::CouplingError;
pub use geometry::DEGENERACY_TOLERANCE;
