//! # granular-stats
//!
//! The measurements of the triaxial paper (Sections 2.3 and 3.2; SPEC §4.5 and
//! §4.7) as plain numerical functions on slices: positions, velocities, radii
//! and contacts in, plain data out.
//!
//! Its place in the workspace: a leaf crate with no dependency on `dem-core`,
//! so that anyone's DEM data can use it; `boundary-conditions` and `triaxial`
//! call it to fill their records.
//!
//! | measurement | function / type |
//! |---|---|
//! | coordination number Z = 2 N_c / N (Eq. 14) | [`coordination_number`] |
//! | mechanical Z with iterative rattler removal | [`mechanical_coordination`], [`RattlerConfig`] |
//! | fabric tensor, principal values, anisotropy A (Eq. 15–16) | [`Fabric`] |
//! | Love–Weber average stress, p, q | [`love_weber_stress`], [`StressInvariants`] |
//! | best-fit velocity gradient and strain rate (Eq. 9–11) | [`fit_velocity_gradient`] |
//! | strain matrix integrated over time | [`StrainAccumulator`] |
//! | strain from boundary motion (eps_a = -dH/H0, eps_v = -dV/V0) | [`axial_strain_from_height`], [`volumetric_strain_from_volume`] |
//! | porosity / void ratio in a measurement sphere (exact lens volumes) | [`porosity_in_sphere`], [`MeasurementSphere`] |
//! | PSD by mass, D10…D60, Cu, Cc, generation of radii, Toyoura preset | [`Psd`], [`percent_passing_by_mass`] |
//! | inertia number I | [`inertia_number`] |
//!
//! # Conventions
//! - SI units (m, s, N, Pa, kg/m^3) everywhere.
//! - **Compression positive** in every public stress and strain (SPEC §3): an
//!   isotropically compressed packing has p > 0, a shortening sample a positive
//!   axial strain, a contracting one a positive volumetric strain. The raw
//!   velocity gradient [`VelocityGradientFit::velocity_gradient`] alone keeps the
//!   continuum sign (`v = L x`) and is labelled so.
//! - The axial direction is chosen by the caller ([`Axis`], default Z).
//! - A [`Contact`] holds the normal from `i` to `j`, the branch vector from the
//!   centre of `i` to the centre of `j`, and the force exerted by `i` on `j`.
//! - Bad input returns a [`StatsError`] naming the bad value; nothing panics on
//!   user data and no NaN is propagated.
//! - Sums over particles and contacts run in parallel (rayon) over fixed-size
//!   chunks added in a fixed order, so results are bitwise identical for any
//!   number of threads.
//!
//! # Example
//! ```
//! use granular_stats::*;
//! use nalgebra::Vector3;
//!
//! // 7,500 radii with the Toyoura grading scaled to the paper's 4-20 mm.
//! let psd = Psd::toyoura().scaled_to_range(4e-3, 20e-3)?;
//! let radii = psd.generate_radii(7_500, 42)?;
//! let d50 = Psd::from_radii(&radii)?.grading().d50;
//! assert!((d50 / psd.grading().d50 - 1.0).abs() < 0.02);
//!
//! // Two grains pressed together along z: compressive stress, A = 3.
//! let c = Contact::between(0, 1, Vector3::zeros(), Vector3::new(0.0, 0.0, 0.01),
//!                          Vector3::new(0.0, 0.0, 50.0))?;
//! let s = love_weber_stress(&[c], 1e-6)?;
//! let inv = StressInvariants::from_tensor(&s, Axis::Z);
//! assert!(inv.p > 0.0 && inv.q > 0.0);
//! assert_eq!(Fabric::from_contacts(&[c], None)?.anisotropy(Axis::Z), 3.0);
//! # Ok::<(), StatsError>(())
//! ```

pub mod coordination;
pub mod error;
pub mod fabric;
pub mod hull;
pub mod inertia;
pub mod porosity;
pub mod psd;
pub mod strain;
pub mod stress;
pub mod types;

#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use coordination::{
    coordination_number, mechanical_coordination, MechanicalCoordination, RattlerConfig,
};
pub use error::{Result, StatsError};
pub use fabric::{Fabric, UNIT_NORMAL_TOLERANCE};
pub use hull::convex_hull_volume;
pub use inertia::{inertia_number, QUASI_STATIC_LIMIT};
pub use porosity::{
    porosity_in_sphere, relative_density, sphere_intersection_volume, sphere_volume,
    void_ratio_from_porosity, MeasurementSphere, PorosityMeasurement,
    PAPER_MEASUREMENT_DIAMETER_FRACTION,
};
pub use psd::{
    mean_diameter, percent_passing_by_mass, Grading, Psd, PsdTable, TOYOURA_E_MAX, TOYOURA_E_MIN,
    TOYOURA_GRAIN_DENSITY, TOYOURA_SPECIFIC_GRAVITY,
};
pub use strain::{
    axial_strain_from_height, fit_velocity_gradient, volumetric_strain_from_volume,
    StrainAccumulator, StrainFitConfig, VelocityGradientFit,
};
pub use stress::{
    deviator_stress, love_weber_stress, mean_stress, symmetric_part, StressInvariants,
};
pub use types::{Axis, Contact};
