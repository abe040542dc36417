//! Time-step limit that a stiff pore fluid imposes on the explicit mechanical scheme.
//!
//! # Why the fluid matters for the time step
//!
//! The pore-pressure update itself has no stability limit (it is exact for a constant K_f
//! and an exact integral otherwise, see [`crate::PorePressure`]). But u feeds back into the
//! mechanics: the membrane receives sigma_c - u, and u grows with the volume change. Let the
//! boundary nodes have lumped masses m_i \[kg\] and nodal area vectors a_i = dV/dx_i \[m^2\]
//! (for a closed triangulated surface a_i is one third of the summed outward area vectors
//! A_t n_t of the triangles around node i). A node displacement dx changes the volume by
//! dV = sum_j a_j . dx_j, so d(eps_v) = -dV/V, du = alpha M d(eps_v), and the node loads
//! f_i = -(sigma_c - u) a_i change by df_i = a_i du. The fluid is therefore a rank-one
//! stiffness K_f = (alpha M / V) a a^T. Scaled by the masses its single non-zero eigenvalue
//! is
//!
//! lambda_fluid = (alpha M / V) sum_i |a_i|^2 / m_i  \[1/s^2\]
//!
//! ([`fluid_coupling_eigenvalue`]). Central differences are stable for
//! dt <= 2 / sqrt(lambda_max) of the whole system, and by Weyl's inequality
//! lambda_max(mechanical + fluid) <= lambda_mechanical + lambda_fluid, so
//!
//! dt <= 2 / sqrt(4 / dt_mech^2 + lambda_fluid)
//!
//! is a safe step ([`critical_time_step_with_fluid`]), tight when the fluid dominates.
//!
//! Order of magnitude (cylinder radius R, membrane areal mass rho_m t, uniform mesh, so
//! sum |a_i|^2/m_i = A_lat / (rho_m t)): lambda_fluid = 2 alpha M / (R rho_m t). For the
//! paper's membrane sample (R = 0.1 m, rho_m t = 950 x 3e-4 kg/m^2) and K_f = 2e9 Pa,
//! n = 0.44 this is 3.2e11 1/s^2, a step limit of 3.5e-6 s; K_f = 1e10 Pa at n = 0.3 gives
//! 1.3e-6 s. That is far below the membrane's own wave-speed limit, so a boundary that
//! ignores the fluid term can go unstable in undrained runs only.
//!
//! When eps_v comes from the particle strain fit instead of the membrane volume (as in the
//! paper) the loop goes nodes -> particles -> strain -> u -> nodes; the particles next to
//! the membrane move with it, so the same estimate applies, but it is then an estimate,
//! not a bound.

use crate::error::{BiotError, Result};

/// Largest eigenvalue lambda \[1/s^2\] that the pore-fluid coupling adds to the mass-scaled
/// stiffness of a boundary: (alpha M / V) sum_i |a_i|^2 / m_i, see the module docs.
///
/// * `volumetric_stiffness` alpha M \[Pa\] (from [`crate::PorePressure::volumetric_stiffness`]);
/// * `volume` V \[m^3\] of the sample;
/// * `area_vectors` a_i = dV/dx_i \[m^2\] of the nodes the pressure acts on;
/// * `masses` m_i \[kg\] of the same nodes (lumped, after any mass scaling).
///
/// The sum runs in slice order (deterministic).
///
/// # Errors
/// [`BiotError::LengthMismatch`] for empty or unequal slices; [`BiotError::InvalidInput`]
/// for a negative or non-finite stiffness, a non-positive volume or mass, or a non-finite
/// area vector.
pub fn fluid_coupling_eigenvalue(
    volumetric_stiffness: f64,
    volume: f64,
    area_vectors: &[[f64; 3]],
    masses: &[f64],
) -> Result<f64> {
    if area_vectors.len() != masses.len() || masses.is_empty() {
        return Err(BiotError::LengthMismatch {
            area_vectors: area_vectors.len(),
            masses: masses.len(),
        });
    }
    if !(volumetric_stiffness.is_finite() && volumetric_stiffness >= 0.0) {
        return Err(BiotError::InvalidInput {
            name: "volumetric stiffness",
            index: 0,
            value: volumetric_stiffness,
            requirement: "alpha M must be finite and >= 0 [Pa]",
        });
    }
    if !(volume.is_finite() && volume > 0.0) {
        return Err(BiotError::InvalidInput {
            name: "volume",
            index: 0,
            value: volume,
            requirement: "must be finite and positive [m^3]",
        });
    }
    let mut sum = 0.0;
    for (i, (a, &m)) in area_vectors.iter().zip(masses).enumerate() {
        if !(m.is_finite() && m > 0.0) {
            return Err(BiotError::InvalidInput {
                name: "masses",
                index: i,
                value: m,
                requirement: "nodal mass must be finite and positive [kg]",
            });
        }
        if let Some(&bad) = a.iter().find(|c| !c.is_finite()) {
            return Err(BiotError::InvalidInput {
                name: "area_vectors",
                index: i,
                value: bad,
                requirement: "area vector components must be finite [m^2]",
            });
        }
        sum += (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) / m;
    }
    Ok(volumetric_stiffness / volume * sum)
}

/// Safe central-difference time step \[s\] once the fluid is coupled:
/// 2 / sqrt(4 / dt_mech^2 + lambda_fluid).
///
/// * `mechanical_time_step` dt_mech \[s\]: the critical step of the boundary without the
///   fluid, *before* any safety factor (the exact 2/omega_max, or a lower bound of it);
/// * `fluid_eigenvalue` lambda_fluid \[1/s^2\] from [`fluid_coupling_eigenvalue`].
///
/// Apply the safety factor to the result.
///
/// # Errors
/// [`BiotError::InvalidInput`] for a non-positive or non-finite step, or a negative or
/// non-finite eigenvalue.
pub fn critical_time_step_with_fluid(
    mechanical_time_step: f64,
    fluid_eigenvalue: f64,
) -> Result<f64> {
    if !(mechanical_time_step.is_finite() && mechanical_time_step > 0.0) {
        return Err(BiotError::InvalidInput {
            name: "mechanical time step",
            index: 0,
            value: mechanical_time_step,
            requirement: "must be finite and positive [s]",
        });
    }
    if !(fluid_eigenvalue.is_finite() && fluid_eigenvalue >= 0.0) {
        return Err(BiotError::InvalidInput {
            name: "fluid eigenvalue",
            index: 0,
            value: fluid_eigenvalue,
            requirement: "must be finite and >= 0 [1/s^2]",
        });
    }
    let w = 2.0 / mechanical_time_step;
    Ok(2.0 / (w * w + fluid_eigenvalue).sqrt())
}
