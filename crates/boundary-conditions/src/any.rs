//! [`AnyBoundary`]: the workspace's boundaries as one concrete, serialisable value.

use crate::boundary::{Boundary, BoundaryKind, BoundaryState, SurfaceMesh};
use crate::control::{AxialControl, LateralControl};
use crate::error::Result;
#[cfg(feature = "membrane")]
use crate::flexible_membrane::{FlexibleMembrane, RigidCylinder};
use crate::periodic::PeriodicBoundary;
use crate::rigid_box::RigidBox;
use dem_core::{BodyEnergy, ContactLaw, Vec3, World};
use granular_stats::Contact;
use serde::{Deserialize, Serialize};

/// One of the workspace's boundaries, as concrete data that can be saved with its sample
/// and reloaded to continue bit for bit (serde, tagged by `kind`, for a law that is serde).
///
/// The enum is itself a [`Boundary`]: every method goes to the boundary it holds, so a
/// protocol drives it, and a checkpoint saves it, without knowing which one it is. Where
/// a trait object is enough (a boundary of one's own that is never saved), drive a
/// `&mut dyn Boundary<L>` instead; the protocols accept both.
///
/// Adding a boundary to the workspace is one file (its type and its `impl Boundary`) and
/// one variant here (with the arms of [`AnyBoundary::as_dyn`] and
/// [`AnyBoundary::as_dyn_mut`]); nothing else names the variants.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind")]
#[allow(clippy::large_enum_variant)] // one per sample; boxing would only add an indirection
pub enum AnyBoundary<L> {
    /// Six rigid walls.
    RigidBox(RigidBox<L>),
    /// Periodic cell.
    PeriodicCell(PeriodicBoundary<L>),
    /// CST membrane between two platens (membrane nodes, grain–membrane contact histories
    /// and servo state are all kept; a reloaded sample continues bitwise).
    #[cfg(feature = "membrane")]
    FlexibleMembrane(FlexibleMembrane<L>),
    /// The rigid cylinder a membrane sample is compacted in before its membrane goes on
    /// (a preparation stage; prepared samples hold the membrane).
    #[cfg(feature = "membrane")]
    RigidCylinder(RigidCylinder<L>),
}

impl<L: ContactLaw> AnyBoundary<L> {
    /// The boundary behind the trait.
    pub fn as_dyn_mut(&mut self) -> &mut dyn Boundary<L> {
        match self {
            AnyBoundary::RigidBox(b) => b,
            AnyBoundary::PeriodicCell(b) => b,
            #[cfg(feature = "membrane")]
            AnyBoundary::FlexibleMembrane(b) => b,
            #[cfg(feature = "membrane")]
            AnyBoundary::RigidCylinder(b) => b,
        }
    }

    /// The boundary behind the trait (shared).
    pub fn as_dyn(&self) -> &dyn Boundary<L> {
        match self {
            AnyBoundary::RigidBox(b) => b,
            AnyBoundary::PeriodicCell(b) => b,
            #[cfg(feature = "membrane")]
            AnyBoundary::FlexibleMembrane(b) => b,
            #[cfg(feature = "membrane")]
            AnyBoundary::RigidCylinder(b) => b,
        }
    }

    /// The membrane boundary, if this is one.
    #[cfg(feature = "membrane")]
    pub fn membrane(&self) -> Option<&FlexibleMembrane<L>> {
        match self {
            AnyBoundary::FlexibleMembrane(b) => Some(b),
            _ => None,
        }
    }
}

impl<L> From<RigidBox<L>> for AnyBoundary<L> {
    fn from(b: RigidBox<L>) -> Self {
        AnyBoundary::RigidBox(b)
    }
}

impl<L> From<PeriodicBoundary<L>> for AnyBoundary<L> {
    fn from(b: PeriodicBoundary<L>) -> Self {
        AnyBoundary::PeriodicCell(b)
    }
}

#[cfg(feature = "membrane")]
impl<L> From<FlexibleMembrane<L>> for AnyBoundary<L> {
    fn from(b: FlexibleMembrane<L>) -> Self {
        AnyBoundary::FlexibleMembrane(b)
    }
}

#[cfg(feature = "membrane")]
impl<L> From<RigidCylinder<L>> for AnyBoundary<L> {
    fn from(b: RigidCylinder<L>) -> Self {
        AnyBoundary::RigidCylinder(b)
    }
}

impl<L: ContactLaw> Boundary<L> for AnyBoundary<L> {
    fn kind(&self) -> BoundaryKind {
        self.as_dyn().kind()
    }
    fn name(&self) -> &'static str {
        self.as_dyn().name()
    }
    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()> {
        self.as_dyn_mut().set_lateral_control(control)
    }
    fn set_axial_control(&mut self, control: AxialControl) -> Result<()> {
        self.as_dyn_mut().set_axial_control(control)
    }
    fn lateral_control(&self) -> LateralControl {
        self.as_dyn().lateral_control()
    }
    fn axial_control(&self) -> AxialControl {
        self.as_dyn().axial_control()
    }
    fn set_isotropic_target(&mut self, target: f64) -> Result<()> {
        self.as_dyn_mut().set_isotropic_target(target)
    }
    fn step(&mut self, world: &mut World<L>) -> Result<()> {
        self.as_dyn_mut().step(world)
    }
    fn state(&self) -> BoundaryState {
        self.as_dyn().state()
    }
    fn lateral_stress_on_grains(&self) -> f64 {
        self.as_dyn().lateral_stress_on_grains()
    }
    fn reset_reference(&mut self) {
        self.as_dyn_mut().reset_reference()
    }
    fn stable_time_step(&self, world: &World<L>) -> f64 {
        self.as_dyn().stable_time_step(world)
    }
    fn boundary_contacts(&self) -> Vec<Contact> {
        self.as_dyn().boundary_contacts()
    }
    fn energy(&self) -> BodyEnergy {
        self.as_dyn().energy()
    }
    fn specimen_extent(&self, world: &World<L>) -> Option<(Vec3, f64)> {
        self.as_dyn().specimen_extent(world)
    }
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        self.as_dyn().servo_compliance(world)
    }
    fn surface_mesh(&self) -> Option<SurfaceMesh> {
        self.as_dyn().surface_mesh()
    }
}
