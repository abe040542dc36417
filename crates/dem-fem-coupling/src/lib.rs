//! # dem-fem-coupling
//!
//! Work in progress.

mod error;
mod geometry;
pub mod nodal_forces;
pub mod sphere_triangle;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use error::CouplingError;
pub use geometry::DEGENERACY_TOLERANCE;
