//! # cst-membrane
//!
//! A geometrically nonlinear constant-strain-triangle (CST) membrane with explicit
//! central-difference dynamics (SPEC §4.3, paper Section 2.1). It models the latex membrane
//! of the triaxial cell but knows nothing of particles: it is a small standalone membrane
//! solver (inflated tube, balloon, drum). In the workspace it is a leaf crate;
//! `dem-fem-coupling` reads node positions/velocities, triangles and per-triangle geometry,
//! adds the grain contact forces as external nodal forces each step, prescribes the motion
//! of the rings clamped to the platens, and calls [`Membrane::step`] at the DEM time step.
//!
//! ## Sign conventions and units
//! SI units. Public strains and stresses are **compression positive** (SPEC §3): a
//! stretched membrane reports negative strains and membrane forces
//! ([`TriangleResultants`]). Forces are vectors in global axes. Internally the element
//! works tension positive, as usual in mechanics.
//!
//! ## Element formulation (why total-Lagrangian St Venant–Kirchhoff)
//! Each triangle stores an orthonormal 2-D frame of its stress-free reference shape. The
//! 3x2 deformation gradient `F` maps that frame to the current 3-D triangle, the
//! Green–Lagrange strain `E = (F^T F - I)/2` is then exactly invariant to rigid rotations
//! of any size, and the plane-stress elastic law of Eq. 5 acting on `E` gives the second
//! Piola–Kirchhoff stress `S`. Nodal forces `r_a = A0 t F S grad N_a` are the exact
//! derivative of the strain energy, so (i) rigid motion gives zero force to round-off,
//! (ii) forces sum to zero and have no net moment, (iii) an undamped run conserves energy
//! up to the O(dt^2) error of central differences. At small strain it reduces to Eq. 6,
//! `B^T E_m B d A t` in the rotated local frame. A co-rotational CST would need a polar
//! decomposition or a frame-tracking rule per element and per step to reach the same
//! rotation invariance; SVK gets it exactly from `F^T F`, with no branch choices.
//! Limits: SVK is a linear law in Green strain, accurate for the strains of a triaxial
//! membrane (a few to some tens of percent) but stiffer than rubber (neo-Hookean) at very
//! large stretch, and it softens in strong compression, which a membrane never carries for
//! long (it wrinkles).
//!
//! Eq. 5 as printed in the paper has a garbled second row (`E/(1-nu^2), 0, 0`); the
//! standard isotropic plane-stress matrix `E/(1-nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0,
//! (1-nu)/2]]` is used (engineering shear strain). Eq. 2 is the consistent mass; its
//! row-sum lumping (one third per node for a CST) is used, as explicit codes do.
//!
//! ## Wrinkling
//! [`Wrinkling::Elastic`] (default, the paper's Flac3D model) or
//! [`Wrinkling::TensionField`] (mixed stress/strain tension-field criterion). See
//! [`Wrinkling`] for why the default is elastic.
//!
//! ## Loads, constraints, mass, damping
//! * External nodal forces: a slice passed to [`Membrane::step`].
//! * Follower pressure p ([`Membrane::set_pressure`]): each triangle gives `-p A n / 3` to
//!   each node with its current area and unit normal; the normal follows the node order
//!   (`(x_b - x_a) x (x_c - x_a)`), outward for the cylinder generator, so p > 0 is a
//!   confining (cell) pressure and an inflation pressure is p < 0 (or reverse the node
//!   order). [`Membrane::set_pressure_caps`] closes open ends with pressure caps.
//! * Prescribed motion of node sets: [`Membrane::prescribe_velocity`].
//! * Lumped mass (Eq. 2): one third of `rho t A0` per node, times the explicit
//!   `mass_scale` knob ([`MembraneConfig::mass_scale`]); [`Membrane::lumped_masses`].
//! * Mass-proportional damping (Eq. 3): `C = alpha M`, alpha in 1/s
//!   ([`MembraneConfig::damping`]).
//!
//! ## Time step
//! Central difference (Eq. 7) with any dt from outside (the DEM step). Per triangle the
//! critical step is the exact limit `2 / w_max` of the linear element with its lumped
//! mass ([`element::linear_critical_step`]: the largest eigenvalue of a 3x3 matrix,
//! computed once per reference), then scaled by `sqrt(mass_scale)`, reduced for large
//! stretches (St Venant–Kirchhoff stiffening) and for damping; the minimum over triangles
//! is [`Membrane::critical_time_step`]. The usual `h_min / c` with the dilatational speed
//! `c = sqrt(E / (rho (1 - nu^2)))` was tried first and rejected: the property test
//! `critical_step_estimate_equals_exact_element_limit` found a right triangle (legs 0.50
//! and 0.71, nu = 0) where it exceeds the true limit by 8.7 % (kept in
//! `proptest-regressions/`). [`Membrane::step`] refuses a dt above the estimate with [`MembraneError::TimeStepTooLarge`] ([`Membrane::step_forced`]
//! overrides). A blow-up (non-finite state or a node faster than
//! `divergence_speed_factor` times c) is returned as [`MembraneError::Diverged`] and the
//! state stays at the last good step. The coupling must also respect its contact springs,
//! `sqrt(m_i / k_contact)` from [`Membrane::lumped_masses`].
//!
//! ## The calls a DEM coupling makes
//! Once: [`cylinder`] -> [`Membrane::new`]; [`Membrane::prescribe_velocity`] on the rings;
//! [`Membrane::lumped_masses`] for the contact time step. Every DEM step: read
//! [`Membrane::positions`], [`Membrane::velocities`] (half step), [`Membrane::triangles`],
//! [`Membrane::triangle_geometry`]; compute contact forces into one `Vector3` per node;
//! [`Membrane::set_pressure`] (effective cell pressure, undrained tests change it);
//! [`Membrane::prescribe_velocity`] with the platen velocities; [`Membrane::step`] with the
//! DEM dt (fails rather than run unstable); [`Membrane::enclosed_volume`] with the two
//! platen caps ([`Membrane::closing_caps`], built once). After consolidation:
//! [`Membrane::reset_reference`]. For records: [`Membrane::triangle_resultants`],
//! [`Membrane::strain_energy`], [`Membrane::kinetic_energy`]; for restarts:
//! [`Membrane::checkpoint`] / [`Membrane::from_checkpoint`], or serde on [`Membrane`]
//! itself (same format).
//!
//! ## Meshes
//! [`Mesh::new`] validates any triangle list (errors name the element or node);
//! [`cylinder`] builds the triaxial membrane with its two rings, [`rectangle`] flat
//! sheets, [`sphere`] a closed balloon; [`Mesh::boundary_loops`] finds the open rings of
//! any mesh.
//!
//! ## Geometry and output
//! [`Membrane::enclosed_volume`] (Eq. 8, with optional planar caps closing the rings),
//! [`Membrane::node_normals`], [`Membrane::triangle_geometry`],
//! [`Membrane::triangle_resultants`], [`Membrane::strain_energy`],
//! [`Membrane::kinetic_energy`], [`Membrane::reset_reference`].
//!
//! ## Determinism
//! Element force triples are computed in parallel (rayon) into a per-element buffer and
//! then gathered per node in a fixed order (node -> element incidence in CSR, sorted by
//! element). No float reduction crosses threads, so results are bitwise identical for any
//! thread count.
//!
//! ## Default material (assumptions)
//! Latex: `E = 1.4 MPa` and `t = 0.3 mm` are assumptions from published latex membrane
//! data (the paper's Table 1 lost them); `nu = 0.49` and `rho = 950 kg/m^3` are Table 1.
//!
//! ## Example: a capped tube under internal pressure
//! ```
//! use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneConfig};
//!
//! let tube = cylinder(&CylinderSpec { radius: 0.05, height: 0.1, z0: 0.0, n_circ: 16, n_axial: 5 })?;
//! let config = MembraneConfig { damping: 200.0, ..MembraneConfig::default() };
//! let mut m = Membrane::new(tube.mesh, config)?;
//! m.set_pressure_caps(vec![tube.bottom_ring.clone(), tube.top_ring.clone()])?;
//! m.set_pressure(-100.0)?; // outward normals: inflation is a negative pressure
//! let caps = m.closing_caps(vec![tube.bottom_ring, tube.top_ring])?;
//! let v0 = m.enclosed_volume(&caps);
//! let dt = 0.9 * m.critical_time_step().dt;
//! for _ in 0..200 {
//!     m.step(dt, &[])?;
//! }
//! assert!(m.enclosed_volume(&caps) > v0); // the tube inflates
//! // a too-large step is refused, not taken
//! assert!(m.step(10.0 * dt, &[]).is_err());
//! # Ok::<(), cst_membrane::MembraneError>(())
//! ```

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
