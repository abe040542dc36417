#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

mod any;
mod boundary;
mod cloud;
mod common;
mod control;
mod driver;
mod error;
#[cfg(feature = "membrane")]
mod flexible_membrane;
mod periodic;
mod rigid_box;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;
pub mod testing;

pub use any::AnyBoundary;
pub use boundary::{Boundary, BoundaryKind, BoundaryState, SurfaceMesh};
pub use cloud::{place_spheres, CloudRegion};
pub use control::{AxialControl, LateralControl, ServoConfig, TimeStepPolicy};
pub use driver::{
    compact_isotropic, particle_contacts, specimen_stress, unbalanced_force_ratio,
    CompactionConfig, CompactionReport,
};
pub use error::{BoundaryError, Result};
#[cfg(feature = "membrane")]
pub use flexible_membrane::{
    FlexibleMembrane, FlexibleMembraneConfig, NodeMassScaling, RigidCylinder, TimeStepLimits,
};
pub use periodic::{PeriodicBoundary, PeriodicConfig};
pub use rigid_box::{RigidBox, RigidBoxConfig, WallContact, BOTTOM, TOP, WALLS};
