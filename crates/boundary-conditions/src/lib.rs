//! # boundary-conditions
//!
//! The one trait through which a triaxial test drives the boundary of its specimen,
//! [`Boundary`], and its three implementations (SPEC §4.8):
//!
//! - [`RigidBox`]: six planar walls; four frictionless lateral walls servo-controlled to
//!   the confining stress (or moved to keep the volume), a fixed bottom platen and a top
//!   platen driven by strain rate or a stress servo.
//! - [`PeriodicBoundary`]: dem-core's periodic cell deformed homogeneously by a diagonal
//!   velocity gradient, with the Love–Weber stress of the contacts servo-controlled.
//! - `FlexibleMembrane` (feature `membrane`, on by default): a CST membrane
//!   (`cst-membrane`) between two rigid platens, loaded by the cell pressure as a follower
//!   load and by the grains through `dem-fem-coupling`'s contacts. A rigid-wall or
//!   periodic-cell user can build without it (`default-features = false`) and then does
//!   not compile the membrane crates.
//!
//! Place in the workspace: uses `dem-core` (the [`dem_core::World`], its force sink for
//! wall forces, its periodic cell), `granular-stats` (Love–Weber stress, inertia
//! number) and, for the membrane, `cst-membrane` and `dem-fem-coupling`; `triaxial`
//! builds its protocols on [`Boundary`].
//!
//! # Conventions
//! - SI units (m, s, N, Pa, J).
//! - **Compression positive** for every reported stress and strain (SPEC §3):
//!   `eps_a = -dH/H0`, `eps_v = -dV/V0`, lateral strains `-dW/W0`, stresses are forces of
//!   the grains on the boundary per area (or Love–Weber, compression positive). Strain
//!   rates given to [`AxialControl::StrainRate`] are compression positive too. Only the
//!   periodic cell's velocity gradient (a kinematic rate) keeps extension positive.
//! - Z is axial, X and Y lateral.
//! - Deterministic: same input, same bits, with any number of rayon threads (the wall loops
//!   are sequential in a fixed order; dem-core's kernels are chunked).
//!
//! # Servo
//! Face velocity `v = G (sigma - sigma_target)` along the outward normal with
//! `G = alpha A / (k_total dt)` from the stiffness of the contacts the face carries
//! ([`ServoConfig`]); speeds are capped and the cap is reported ([`BoundaryState::saturated`]).
//!
//! # Speed and accuracy knobs (SPEC §7)
//! Measured on the 250-sphere samples of the tests (radii 2–4 mm, 100 kPa, dense), on a
//! shared 2-core machine (timings are noisy, ± 30 %):
//!
//! | knob | values | effect measured |
//! |---|---|---|
//! | \[`ServoConfig::alpha`\] (RigidBox, axial stress servo following a 30 kPa sine of period 0.01 s) | 0.1 / 0.3 / 0.6 / 0.9 | worst tracking error 7.3 / 2.7 / 1.4 / 0.9 % of the amplitude; lateral stress error 0.29 / 0.11 / 0.06 / 0.04 % |
//! | \[`PeriodicConfig::affine_interval`\] (drained, 0.2 1/s, 15 000 steps) | 1 / 20 / 100 | q at eps_a = 0.247 %: 99.2 / 101.2 / 99.8 kPa; eps_v -5.6e-4 / -5.4e-4 / -5.6e-4; lateral error 0.28 / 0.29 / 0.27 %; cost 430 / 81 / 65 µs per step (a neighbour rebuild per correction) |
//! | [`ServoConfig::max_inertia_number`] | 1e-4 (paper) | the rate cap: 0.1 1/s for 6 mm grains at 100 kPa; tests run at 2e-4–2e-3 with `allow_dynamic` and say so |
//!
//! # Example
//! A loose cloud of 60 spheres in a rigid box, driven towards isotropic compaction at
//! 50 kPa for 2,000 steps (a full compaction to equilibrium is [`compact_isotropic`]):
//! ```
//! use boundary_conditions::{testing, Boundary, RigidBox, RigidBoxConfig};
//! use dem_core::{Domain, RollingResistanceLinear, World, WorldConfig};
//!
//! let spec = testing::CloudSpec::for_solid_fraction(60, 2e-3, 3e-3, 0.2, 1.0, 7, false);
//! let particles = testing::random_cloud(&spec)?;
//! let law = RollingResistanceLinear { mu: 0.1, mu_r: 0.0, ..Default::default() };
//! let config = WorldConfig { assumed_contacts: 6, ..Default::default() };
//! let mut world = World::new(particles, Domain::Open, law, config)?;
//! let mut walls = RigidBox::new(&world, RigidBoxConfig::new(spec.lo, spec.hi))?;
//! walls.set_isotropic_target(50e3)?;
//! for _ in 0..2000 {
//!     walls.step(&mut world)?;
//! }
//! let s = walls.state();
//! // Compression positive: the box closed in, so every strain is > 0.
//! assert!(s.volumetric_strain > 0.0 && s.axial_strain > 0.0 && s.lateral_strain[0] > 0.0);
//! assert!(s.volume < (spec.hi - spec.lo).product());
//! # Ok::<(), boundary_conditions::BoundaryError>(())
//! ```

mod boundary;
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

pub use boundary::{Boundary, BoundaryKind, BoundaryState, SurfaceMesh};
pub use control::{AxialControl, LateralControl, ServoConfig, TimeStepPolicy};
pub use driver::{
    compact_isotropic, particle_contacts, specimen_stress, unbalanced_force_ratio,
    CompactionConfig, CompactionReport,
};
pub use error::{BoundaryError, Result};
#[cfg(feature = "membrane")]
pub use flexible_membrane::{
    FlexibleMembrane, FlexibleMembraneConfig, NodeMassScaling, TimeStepLimits,
};
pub use periodic::{PeriodicBoundary, PeriodicConfig};
pub use rigid_box::{RigidBox, RigidBoxConfig, WallContact, BOTTOM, TOP, WALLS};
