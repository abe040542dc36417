#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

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
