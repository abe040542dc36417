#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod constant_volume;
mod error;
mod fluid;
mod pore_pressure;
pub mod stability;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

#[cfg(test)]
mod property_tests;

pub use error::{BiotError, Result};
pub use fluid::{
    ConstantModulus, ConstantModulusConfig, FluidModel, FluidModulus, QuasiSaturated,
    QuasiSaturatedConfig, HENRY_AIR_WATER_20C, STANDARD_ATMOSPHERE, WATER_BULK_MODULUS,
};
pub use pore_pressure::{
    biot_modulus, porosity_after_volumetric_strain, skempton_b, PorePressure,
    PorePressureCheckpoint, PorePressureConfig,
};
