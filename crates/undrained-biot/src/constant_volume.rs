//! The classical constant-volume "undrained" test on rigid or periodic boundaries.
//!
//! With a saturated, incompressible pore fluid an undrained sample cannot change volume,
//! so the test can be run drained at constant volume: the lateral walls (or the periodic
//! cell) move so that V stays V0 while the platen shears the sample. The pore pressure is
//! then not computed from a fluid law but inferred: the total radial stress must stay equal
//! to the cell pressure sigma_c, so the change in measured (effective) radial stress is the
//! pore pressure, u = sigma_c - sigma_r' (design §7). The paper (Section 1 and 4.1) explains
//! why this is only an approximation: a real undrained sample changes volume slightly, and a
//! quasi-saturated one noticeably; use [`crate::PorePressure`] for that.
//!
//! All stresses are in Pa, compression positive; strains compression positive.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite_pressure, BiotError, Result};

/// Equivalent excess pore pressure u = sigma_c - sigma_r' \[Pa\] of a constant-volume test,
/// from the total cell pressure `cell_pressure` sigma_c \[Pa\] and the measured radial
/// effective stress `radial_effective_stress` sigma_r' \[Pa\] (wall or Love–Weber stress).
///
/// # Errors
/// [`BiotError::InvalidPressure`] if either input is not finite.
pub fn equivalent_pore_pressure(cell_pressure: f64, radial_effective_stress: f64) -> Result<f64> {
    check_finite_pressure("cell pressure", cell_pressure)?;
    check_finite_pressure("radial effective stress", radial_effective_stress)?;
    Ok(cell_pressure - radial_effective_stress)
}

/// Radial stress \[Pa\] of a box or periodic cell as the mean of its two lateral normal
/// stresses `sigma_xx` and `sigma_yy` \[Pa\] (Z is the axial direction).
///
/// # Errors
/// [`BiotError::InvalidPressure`] if either input is not finite.
pub fn radial_stress(sigma_xx: f64, sigma_yy: f64) -> Result<f64> {
    check_finite_pressure("sigma_xx", sigma_xx)?;
    check_finite_pressure("sigma_yy", sigma_yy)?;
    Ok(0.5 * (sigma_xx + sigma_yy))
}

/// Lateral strain eps_r \[-\] (compression positive, each lateral dimension scales by
/// 1 - eps_r) that keeps the volume of a box or cylinder constant at axial strain
/// `axial_strain` eps_a \[-\] (compression positive, H = H0 (1 - eps_a)):
/// (1 - eps_a)(1 - eps_r)^2 = 1, so eps_r = 1 - 1/sqrt(1 - eps_a) (negative: the sample
/// bulges when compressed). The target for the lateral walls of a constant-volume test.
///
/// # Errors
/// [`BiotError::NonFiniteStrain`]; [`BiotError::StrainTooLarge`] for eps_a >= 1.
pub fn constant_volume_lateral_strain(axial_strain: f64) -> Result<f64> {
    if !axial_strain.is_finite() {
        return Err(BiotError::NonFiniteStrain {
            name: "axial strain",
            value: axial_strain,
        });
    }
    if axial_strain >= 1.0 {
        return Err(BiotError::StrainTooLarge {
            eps_v: axial_strain,
        });
    }
    Ok(1.0 - 1.0 / (1.0 - axial_strain).sqrt())
}

/// Stress state of a constant-volume undrained test at one record (all in Pa, compression
/// positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UndrainedStressState {
    /// Equivalent excess pore pressure u = sigma_c - sigma_r' \[Pa\].
    pub excess_pore_pressure: f64,
    /// Axial effective stress sigma_a' \[Pa\] (as measured on the skeleton).
    pub axial_effective_stress: f64,
    /// Radial effective stress sigma_r' \[Pa\] (as measured on the skeleton).
    pub radial_effective_stress: f64,
    /// Mean effective stress p' = (sigma_a' + 2 sigma_r')/3 \[Pa\].
    pub mean_effective_stress: f64,
    /// Deviator q = sigma_a' - sigma_r' = sigma_a - sigma_r \[Pa\].
    pub deviator_stress: f64,
    /// Total axial stress sigma_a = sigma_a' + u \[Pa\].
    pub axial_total_stress: f64,
    /// Total radial stress sigma_r = sigma_r' + u \[Pa\]; equals the cell pressure.
    pub radial_total_stress: f64,
    /// Total mean stress p = p' + u \[Pa\].
    pub mean_total_stress: f64,
}

/// Stress state of a constant-volume undrained test from the cell pressure
/// `cell_pressure` sigma_c \[Pa\] and the measured axial and radial effective stresses
/// \[Pa\] (compression positive).
///
/// # Errors
/// [`BiotError::InvalidPressure`] if any input is not finite.
pub fn constant_volume_state(
    cell_pressure: f64,
    axial_effective_stress: f64,
    radial_effective_stress: f64,
) -> Result<UndrainedStressState> {
    check_finite_pressure("axial effective stress", axial_effective_stress)?;
    let u = equivalent_pore_pressure(cell_pressure, radial_effective_stress)?;
    let sa = axial_effective_stress;
    let sr = radial_effective_stress;
    let p_eff = (sa + 2.0 * sr) / 3.0;
    Ok(UndrainedStressState {
        excess_pore_pressure: u,
        axial_effective_stress: sa,
        radial_effective_stress: sr,
        mean_effective_stress: p_eff,
        deviator_stress: sa - sr,
        axial_total_stress: sa + u,
        radial_total_stress: cell_pressure,
        mean_total_stress: p_eff + u,
    })
}
