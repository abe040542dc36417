//! How a test drives a boundary: lateral and axial controls, servo settings, time-step policy.
//!
//! All stresses are effective stresses in Pa, **compression positive**; strain rates are
//! in 1/s, **compression (shortening) positive**: `rate = d eps_a / dt` with
//! `eps_a = -dH/H0`, so a positive rate moves the top platen down at `rate * H0`.

use crate::error::{check_param, check_target, Result};
use serde::{Deserialize, Serialize};

/// Control of the two lateral directions (X and Y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum LateralControl {
    /// Servo-control each lateral direction to this effective stress \[Pa\], compression
    /// positive. An undrained test changes it every step (`sigma_c - u`).
    Stress {
        /// Target lateral effective stress \[Pa\], `>= 0`.
        target: f64,
    },
    /// Move the lateral boundaries (both directions by the same factor) so that the
    /// specimen volume stays at its value when this control was set, whatever the axial
    /// motion: the classical constant-volume undrained test (rigid and periodic only).
    ConstantVolume,
    /// Lateral boundaries do not move (oedometric).
    Fixed,
}

impl LateralControl {
    /// Checks the target. Errors: [`crate::BoundaryError::InvalidStressTarget`].
    pub fn validate(&self) -> Result<()> {
        if let LateralControl::Stress { target } = self {
            check_target("lateral stress", *target)?;
        }
        Ok(())
    }
}

/// Control of the axial (Z) direction through the top platen (the bottom platen is fixed,
/// as in a laboratory cell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum AxialControl {
    /// Constant engineering strain rate \[1/s\], compression positive: the top platen moves
    /// at `-rate * H0` along Z (`H0` the reference height). Negative = extension.
    ///
    /// The rate is checked against the quasi-static cap (inertia number
    /// `I = |rate| d_mean sqrt(rho / p')` against [`ServoConfig::max_inertia_number`]) and
    /// the platen speed against [`ServoConfig::max_platen_speed`], unless
    /// `allow_dynamic` is set (then only the speed cap applies).
    StrainRate {
        /// Axial strain rate \[1/s\], compression positive.
        rate: f64,
        /// Skip the inertia-number check (for deliberately dynamic runs or fast tests).
        allow_dynamic: bool,
    },
    /// Constant true (logarithmic) strain rate \[1/s\], compression positive: the top platen
    /// moves at `-rate * H` along Z, `H` the current height, so `ln(H0 / H)` grows at `rate`
    /// (the rate other DEM codes and strain-controlled presses with a constant
    /// `d eps / dt` on the current length use). The same checks as
    /// [`AxialControl::StrainRate`], the platen speed estimated from the reference height.
    /// The periodic cell applies it as the velocity gradient `L_zz = -rate`.
    TrueStrainRate {
        /// True axial strain rate \[1/s\], compression positive.
        rate: f64,
        /// Skip the inertia-number check.
        allow_dynamic: bool,
    },
    /// Servo-control the axial stress on the top platen to this target \[Pa\], compression
    /// positive (cyclic tests change it every step). Platen speed capped by
    /// [`ServoConfig::max_platen_speed`].
    Stress {
        /// Target axial effective stress \[Pa\], `>= 0`.
        target: f64,
    },
    /// Platens do not move.
    Fixed,
}

impl AxialControl {
    /// Checks the numbers (target >= 0, rate finite). The quasi-static check needs the
    /// sample and is done by the boundary.
    pub fn validate(&self) -> Result<()> {
        match self {
            AxialControl::Stress { target } => {
                check_target("axial stress", *target)?;
            }
            AxialControl::StrainRate { rate, .. } | AxialControl::TrueStrainRate { rate, .. } => {
                check_param("axial strain rate", *rate, true, "must be finite [1/s]")?;
            }
            AxialControl::Fixed => {}
        }
        Ok(())
    }
}

/// Servo settings shared by all boundaries.
///
/// # Servo law (PFC / YADE style)
/// A boundary face moves along its outward normal at
/// `v = G (sigma_measured - sigma_target)` with gain `G = alpha * A / (k_total * dt)`:
/// `A` \[m^2\] is the face area, `k_total` \[N/m\] the sum of the normal stiffnesses of the
/// contacts the face carries, `dt` the time step. With a rigid face and rigid-backed
/// contacts, one step would then remove the fraction `alpha` of the stress error; the
/// grains behind the contacts are softer than that, so the real correction per step is
/// smaller and `alpha < 1` never overshoots. The periodic cell uses the affine
/// equivalent stiffness `k = (1/V) sum_c K_n (n_a l_a)^2` \[Pa\] per direction `a`.
/// Face speeds are capped by `max_lateral_speed` / `max_platen_speed` (that is also the
/// speed at which a face approaches a loose cloud that it does not touch yet).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoConfig {
    /// Relaxation factor `alpha` in `(0, 1)` \[-\]. Default 0.3: on the 250-grain test
    /// samples a 20 % step of the isotropic target reaches 98 % within 10 steps with
    /// < 0.2 % overshoot (tests `a_20_percent_step_of_the_isotropic_target_...`). Larger
    /// values track a moving target more closely (see the crate docs' knob table) at a
    /// higher risk of overshoot on softer or more inertial samples; PFC and YADE examples
    /// use 0.5 or less.
    pub alpha: f64,
    /// Largest speed of a lateral face \[m/s\], > 0. Default 0.5 m/s.
    pub max_lateral_speed: f64,
    /// Largest speed of the top platen \[m/s\], > 0. Default 0.5 m/s.
    pub max_platen_speed: f64,
    /// Quasi-static cap on the inertia number of a strain-rate control \[-\], > 0.
    /// Default 1e-4 (paper Section 3.1).
    pub max_inertia_number: f64,
    /// Integral action `beta` of the rigid box's lateral stress servos \[-\] per step, in
    /// `[0, 1)`. Default 0: proportional only, the PFC / YADE law above. A proportional
    /// servo lags a face that has to keep moving (the walls of a sample that dilates or
    /// contracts under a fast axial rate) by the error `e = v k dt / (alpha A)` that
    /// drives it at that speed `v`. With `beta > 0` the face moves at `G (e + beta S)`,
    /// `S` the sum of the errors of the steps since the lateral control became a stress
    /// control (held while the face speed is capped), which removes that lag in about
    /// `1 / beta` steps; 0.001–0.01 is a start, larger values overshoot.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub integral_gain: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            alpha: 0.3,
            max_lateral_speed: 0.5,
            max_platen_speed: 0.5,
            max_inertia_number: 1e-4,
            integral_gain: 0.0,
        }
    }
}

impl ServoConfig {
    /// Checks every field. Errors: [`crate::BoundaryError::InvalidParameter`] naming it.
    pub fn validate(&self) -> Result<()> {
        check_param(
            "alpha",
            self.alpha,
            self.alpha > 0.0 && self.alpha < 1.0,
            "servo relaxation factor must be in (0, 1)",
        )?;
        check_param(
            "max_lateral_speed",
            self.max_lateral_speed,
            self.max_lateral_speed > 0.0,
            "must be > 0 [m/s]",
        )?;
        check_param(
            "max_platen_speed",
            self.max_platen_speed,
            self.max_platen_speed > 0.0,
            "must be > 0 [m/s]",
        )?;
        check_param(
            "max_inertia_number",
            self.max_inertia_number,
            self.max_inertia_number > 0.0,
            "must be > 0",
        )?;
        check_param(
            "integral_gain",
            self.integral_gain,
            (0.0..1.0).contains(&self.integral_gain),
            "servo integral action must be in [0, 1) per step",
        )?;
        Ok(())
    }
}

/// How the world's time step is kept below the boundary's limit.
///
/// Either policy leaves a step set with [`dem_core::World::force_time_step`] alone: a
/// forced step (e.g. another code's step, to reproduce its run) is neither lowered nor
/// refused by any boundary. [`dem_core::World::set_time_step`] ends the forcing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub enum TimeStepPolicy {
    /// Before each step, if the neighbour list was rebuilt or a wall contact appeared,
    /// set the world's step to the combined stable estimate (particles and boundary,
    /// safety factor included). The step only changes at those events, deterministically.
    #[default]
    Auto,
    /// Keep the world's step; return [`crate::BoundaryError::UnstableTimeStep`] when it is
    /// above the boundary's limit.
    Check,
}
