//! Inertia number, the quasi-static check of design §3 (paper Section 3.1:
//! `I <= 1e-4`).

use crate::error::{check_finite, check_positive, Result, StatsError};

/// The paper's quasi-static limit on the inertia number, `I <= 1e-4`.
pub const QUASI_STATIC_LIMIT: f64 = 1e-4;

/// Inertia number `I = |eps_dot| d sqrt(rho / p')` (dimensionless).
///
/// - `strain_rate`: axial (or shear) strain rate, s^-1; its sign does not
///   matter (extension and compression alike),
/// - `mean_diameter`: mean particle diameter, m,
/// - `density`: grain density, kg/m^3 (the real one, not a scaled one, when the
///   question is how quasi-static the physical test is; the scaled one when the
///   question is how quasi-static the simulation is),
/// - `p_eff`: mean effective stress p', Pa, compression positive.
///
/// # Errors
/// [`StatsError::NonPositive`] for `p_eff <= 0` (no confinement: the inertia
/// number is undefined), `mean_diameter <= 0` or `density <= 0`;
/// [`StatsError::NonFinite`] for NaN/infinite input.
///
/// # Example
/// ```
/// // 4-20 mm spheres (mean ~ 10 mm), 2650 kg/m^3, 400 kPa, 1 %/s:
/// let i = granular_stats::inertia_number(0.01, 0.01, 2650.0, 4e5)?;
/// assert!((i - 0.01 * 0.01 * (2650.0f64 / 4e5).sqrt()).abs() < 1e-18);
/// assert!(i < granular_stats::QUASI_STATIC_LIMIT);
/// # Ok::<(), granular_stats::StatsError>(())
/// ```
pub fn inertia_number(
    strain_rate: f64,
    mean_diameter: f64,
    density: f64,
    p_eff: f64,
) -> Result<f64> {
    check_finite("strain rate", strain_rate)?;
    check_positive("mean diameter", mean_diameter)?;
    check_positive("density", density)?;
    check_finite("p' (mean effective stress)", p_eff)?;
    if p_eff <= 0.0 {
        return Err(StatsError::NonPositive {
            quantity: "p' (mean effective stress)",
            value: p_eff,
        });
    }
    Ok(strain_rate.abs() * mean_diameter * (density / p_eff).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_number_scales_with_rate_and_inverse_sqrt_pressure() {
        let i1 = inertia_number(1e-3, 0.01, 2650.0, 1e5).unwrap();
        let i2 = inertia_number(-2e-3, 0.01, 2650.0, 4e5).unwrap();
        // double rate, four times pressure: same I
        assert!((i1 - i2).abs() <= 1e-15 * i1);
        assert!((i1 - 1e-3 * 0.01 * (2650.0f64 / 1e5).sqrt()).abs() < 1e-18);
    }

    #[test]
    fn inertia_number_rejects_non_positive_pressure() {
        assert!(matches!(
            inertia_number(1e-3, 0.01, 2650.0, 0.0),
            Err(StatsError::NonPositive { value, .. }) if value == 0.0
        ));
        assert!(matches!(
            inertia_number(1e-3, 0.01, 2650.0, -5.0),
            Err(StatsError::NonPositive { value, .. }) if value == -5.0
        ));
        assert!(matches!(
            inertia_number(f64::NAN, 0.01, 2650.0, 1e5),
            Err(StatsError::NonFinite { .. })
        ));
        assert!(inertia_number(1e-3, 0.0, 2650.0, 1e5).is_err());
    }
}
