#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod assembly;
pub mod binding;
pub mod broad_phase;
pub mod detector;
mod error;
mod geometry;
pub mod kinematics;
pub mod mesh_contacts;
pub mod nodal_forces;
pub mod sphere_triangle;
pub mod stability;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use error::CouplingError;
pub use geometry::DEGENERACY_TOLERANCE;
