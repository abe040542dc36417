#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod element;
pub mod error;
pub mod geometry;
pub mod membrane;
pub mod mesh;

#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // tolerances only, not results
mod tests;

pub use element::{
    element_internal_forces, ElementReference, MembraneMaterial, TriangleResultants, Wrinkling,
};
pub use error::{MembraneError, Result};
pub use geometry::{enclosed_volume, ClosingCaps, TriangleGeometry};
pub use membrane::{Membrane, MembraneCheckpoint, MembraneConfig, StepReport, TimeStepEstimate};
pub use mesh::{cylinder, rectangle, sphere, CylinderMesh, CylinderSpec, Mesh};
