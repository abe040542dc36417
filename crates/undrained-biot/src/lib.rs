//! # undrained-biot
//!
//! Excess pore pressure of an undrained granular sample from its volumetric strain and an
//! effective pore-fluid bulk modulus (paper Section 2.4, Eq. 12–13; SPEC §4.6).
//!
//! **Place in the workspace.** A leaf crate (serde and thiserror only; it does not depend on
//! `dem-core`). Each DEM step (or record interval) the caller measures the volumetric
//! strain increment of the sample, from the membrane volume (Eq. 8) or the particle strain
//! fit of `granular-stats`, and its current porosity; [`PorePressure::update`] returns the
//! new excess pore pressure u, and `boundary-conditions` / `triaxial` apply the effective
//! cell pressure sigma_c - u to the membrane (or use it as the lateral stress target of a
//! rigid or periodic boundary). [`constant_volume`] has the helpers of the classical
//! constant-volume test (u = sigma_c - sigma_r'), and [`stability`] the time-step limit a
//! stiff fluid imposes on the explicit mechanics.
//!
//! **Model.** The paper writes (1/M) du/dt = alpha_Biot d(eps_v)/dt with the Biot modulus
//! M = K_f / n, which neglects the grain compressibility; over one step
//! du = (K_f / n) alpha_Biot d(eps_v). [`PorePressureConfig::grain_bulk_modulus`] offers the
//! full Biot modulus 1/M = n/K_f + (alpha - n)/K_s (default: K_s infinite, the paper).
//! Eq. 13 is applied as written, sigma_c' = sigma_c - u (Terzaghi), also when alpha < 1.
//! K_f comes from a [`FluidModulus`] law: [`ConstantModulus`] (the paper's 8e8 to 2e9 Pa) or
//! [`QuasiSaturated`] (water with air bubbles, Boyle and optionally Henry; Fredlund 1976).
//!
//! **In a DEM loop** (paper Section 2.4): at the end of each DEM cycle measure
//! d(eps_v) and n, call [`PorePressure::update`] (or [`PorePressure::update_to_strain`] with
//! the accumulated eps_v), and apply [`PorePressure::effective_cell_pressure`] in the next
//! cycle. The update is exact for a constant K_f whatever its size; what a stiff fluid
//! limits is the mechanical time step, which [`stability`] quantifies (for the paper's
//! membrane sample and K_f = 2e9 Pa about 3.5e-6 s).
//!
//! **Choosing K_f.** The paper fits 8e8 Pa to Toyoura sand at e = 0.79 and finds 2e9 Pa
//! nearly volume-preserving. A lab B-value can be turned into K_f with [`skempton_b`]; a
//! measured degree of saturation into a pressure-dependent K_f with [`QuasiSaturated`]
//! (0.1 % air at one atmosphere already makes the fluid about 20 times softer than water).
//!
//! **Conventions.** SI units. Compression positive: eps_v = -dV/V0 > 0 for contraction,
//! u > 0 when the sample tends to contract (so it rises in a contractive, loose sample and
//! falls in a dilative, dense one), stresses positive in compression,
//! p' = (sigma_a' + 2 sigma_r')/3, q = sigma_a - sigma_r. u is an excess (gauge) pressure;
//! the absolute pore pressure is atmospheric + back pressure + u. Invalid input returns a
//! [`BiotError`] naming the value; a failed update leaves the state unchanged. Everything is
//! sequential and deterministic (no threads, fixed evaluation order).
//!
//! ```
//! use undrained_biot::{ConstantModulus, PorePressure, PorePressureConfig};
//!
//! # fn main() -> Result<(), undrained_biot::BiotError> {
//! // Paper Section 4.1: K_f = 8e8 Pa, e = 0.79 (n = 0.441), cell pressure 400 kPa.
//! let n = 0.79 / 1.79;
//! let mut pore = PorePressure::new(PorePressureConfig::default(), ConstantModulus::new(8e8)?)?;
//! // A contracting step: d(eps_v) = 1e-5 raises u by K_f/n * 1e-5 = 18.1 kPa.
//! let du = pore.update(1e-5, n)?;
//! assert!((du - 8e8 / n * 1e-5).abs() < 1e-9);
//! // The membrane now carries the effective cell pressure sigma_c - u (Eq. 13).
//! let sigma_c_eff = pore.effective_cell_pressure(400e3)?;
//! assert!((sigma_c_eff - (400e3 - du)).abs() < 1e-9);
//! // A dilating step lowers u again.
//! pore.update(-1e-5, n)?;
//! assert!(pore.excess_pressure().abs() < 1e-9);
//! # Ok(())
//! # }
//! ```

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
