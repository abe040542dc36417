#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod domain;
pub mod dump;
mod error;
pub mod law;
pub mod neighbor;
pub mod particles;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;
mod threads;
pub mod world;

pub use domain::{Domain, PeriodicCell};
pub use error::{Error, SharedError};
pub use law::{
    ContactGeometry, ContactHistory, ContactLaw, ContactLawModel, ContactOutput, ContactRadius,
    LinearSpring, RollingResistanceLinear, Stiffness,
};
pub use particles::Particles;
pub use threads::on_worker;
pub use world::{
    BodyEnergy, ContactInfo, EnergyLedger, EnergyReport, ExternalBody, ForceSink, Timing, World,
    WorldConfig, MAX_SAFETY_FACTOR,
};

/// 3-vector of `f64` (nalgebra; the same type parry3d-f64 0.25 uses).
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3x3 matrix of `f64`.
pub type Mat3 = nalgebra::Matrix3<f64>;
