//! # dem-fem-coupling
//!
//! Contact between spheres (grains) and a triangulated membrane (the latex
//! membrane of a triaxial test, paper Section 2.2 and Fig. 1; SPEC §4.4): broad
//! phase on a deforming mesh, sphere–triangle narrow phase against face, edge
//! and vertex, one contact per sphere and surface patch with shear history that
//! follows the sphere from triangle to triangle, and the closed-form reduction of
//! the contact force and moment to three nodal forces.
//!
//! ## Place in the workspace
//!
//! `dem-core` (spheres, contact law) and `cst-membrane` (the CST membrane) are
//! leaves; this crate joins them ([`binding`]), and `boundary-conditions` uses it
//! for the `FlexibleMembrane` boundary. The geometry modules work on plain
//! slices (node positions, triangle connectivity, sphere centres and radii), so
//! the binding is thin.
//!
//! ## Modules
//!
//! * [`nodal_forces`] — the 9-equation scheme of Section 2.2, solved in closed
//!   form (derivation in the module docs).
//! * [`sphere_triangle`] — closest point, overlap, normal, feature.
//! * [`mesh_contacts`] — de-duplication over shared edges and vertices, concave
//!   patches, and the [`mesh_contacts::PatchTracker`] that carries history.
//! * [`broad_phase`] — uniform grid with a Verlet skin, rebuilt when a sphere or
//!   a node moved more than half the skin.
//! * [`detector`] — broad phase + narrow phase + patch tracking in one object,
//!   called once per step.
//! * [`kinematics`] — contact-point velocity from the node velocities.
//! * [`assembly`] — contact loads → nodal force array, deterministic.
//! * [`binding`] — one coupled step: dem-core's law on each patch, forces to
//!   the grains through the force sink, reactions to the nodes, pass-through
//!   detection, coupled time step; [`binding::CoupledMembrane`] is a dem-core
//!   `ExternalBody`.
//! * [`stability`] — time-step limit from the contact springs on nodes and
//!   spheres (Gershgorin bound).
//!
//! ## One coupled step (what [`binding`] does)
//!
//! 1. [`broad_phase::GridBroadPhase::update`] with the current sphere centres and
//!    node positions (rebuilds only when needed).
//! 2. [`mesh_contacts::mesh_contacts_all`] → de-duplicated contacts, sorted by
//!    (sphere, feature); [`mesh_contacts::PatchTracker::update`] carries each
//!    patch's history (dem-core's shear spring) to its new feature. Steps 1–2
//!    are [`detector::MeshContactDetector::detect`].
//! 3. For each patch, the contact law of SPEC §4.1 from dem-core, as for a wall:
//!    R2 = 0, so r = R1 and K_n = E_mod π R1² / R1 (Eq. A2 as printed), shear
//!    stiffness K_n/(kn/ks), Coulomb cap μ|f_n|, **no rolling resistance** (paper
//!    3.1), so the moment on the membrane is zero. The overlap and normal come
//!    from [`sphere_triangle::SphereTriangleContact`]; the relative velocity from
//!    [`kinematics::relative_velocity`] (sphere velocity and spin against the
//!    barycentric interpolation of the owner triangle's node velocities). The
//!    stored shear force is rotated onto the current tangent plane each step,
//!    which also handles a patch that migrated to a neighbouring triangle.
//! 4. The sphere receives the law's force; the membrane receives its opposite,
//!    spread over the owner triangle's nodes by
//!    [`assembly::accumulate_nodal_forces`].
//!
//! ## Conventions
//!
//! SI units (m, N, N·m, m/s). The contact normal points from the membrane to
//! the sphere centre; overlap is positive when the sphere penetrates. Nodal
//! forces are the forces *on the triangle*. Stress-type quantities do not appear
//! in this crate; the workspace convention (compression positive) applies to
//! those computed from its forces downstream. Triangles are given by node
//! indices; their right-hand normal is only used as a fallback when a sphere
//! centre lies on a triangle. Results are bitwise identical for any number of
//! rayon threads (parallel per sphere or per contact, sequential fixed-order
//! accumulation).
//!
//! Checkpoints: [`binding::CoupledMembrane`] (membrane, contacts, histories,
//! broad phase, energy accumulators) is serde-serialisable and a deserialised
//! one continues bitwise. The contacts found do not depend on when the broad
//! phase was last rebuilt (only on positions; tested), so a
//! [`detector::MeshContactDetector::with_tracker`] resume from the
//! [`mesh_contacts::PatchTracker`] alone gives the same contacts; the serde form
//! of the detector stores the broad phase anyway, so the rebuild schedule (and
//! its build count) continue exactly. With serde_json, enable its
//! `float_roundtrip` feature, or some f64 come back one ulp off and the resumed
//! run is no longer bitwise identical (tested).
//!
//! ## Example
//!
//! ```
//! use dem_fem_coupling::broad_phase::{BroadPhaseConfig, GridBroadPhase};
//! use dem_fem_coupling::mesh_contacts::{mesh_contacts_all, PatchConfig};
//! use dem_fem_coupling::assembly::{accumulate_nodal_forces, ContactLoad};
//! use nalgebra::Vector3;
//!
//! # fn main() -> Result<(), dem_fem_coupling::CouplingError> {
//! // A 1 cm square membrane patch of two triangles in z = 0.
//! let nodes = vec![
//!     Vector3::new(0.0, 0.0, 0.0),
//!     Vector3::new(0.01, 0.0, 0.0),
//!     Vector3::new(0.01, 0.01, 0.0),
//!     Vector3::new(0.0, 0.01, 0.0),
//! ];
//! let triangles = vec![[0, 1, 2], [0, 2, 3]];
//! // A grain of radius 2 mm right above the shared diagonal, 0.1 mm into the sheet.
//! let centres = vec![Vector3::new(0.005, 0.005, 0.0019)];
//! let radii = vec![0.002];
//!
//! let mut broad = GridBroadPhase::new(BroadPhaseConfig::default())?;
//! broad.update(&centres, &radii, &nodes, &triangles)?;
//! let contacts = mesh_contacts_all(&centres, &radii, &nodes, &triangles, &broad,
//!                                  &PatchConfig::default())?;
//! assert_eq!(contacts.len(), 1); // one contact, not one per triangle
//! let c = contacts[0].1;
//! assert!((c.contact.overlap - 1e-4).abs() < 1e-12);
//!
//! // A 1 N push on the sheet at the contact point (a stand-in for the law).
//! let load = ContactLoad { force: -c.contact.normal, moment: Vector3::zeros() };
//! let mut f = vec![Vector3::zeros(); nodes.len()];
//! accumulate_nodal_forces(&nodes, &triangles, &[c], &[load], &mut f)?;
//! let total: Vector3<f64> = f.iter().sum();
//! assert!((total - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
//! // On the diagonal 0-2: half to each end, nothing to the other nodes.
//! assert!((f[0].z + 0.5).abs() < 1e-12 && (f[2].z + 0.5).abs() < 1e-12);
//! assert!(f[1].norm() < 1e-12 && f[3].norm() < 1e-12);
//! # Ok(())
//! # }
//! ```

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
