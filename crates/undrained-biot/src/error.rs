//! The crate's error type.
//!
//! Every variant names the offending value so that a failing run says what to change.
//! Nothing in this crate panics on user input, clamps silently or lets a NaN through:
//! a bad input returns one of these errors and leaves any state unchanged.

use thiserror::Error;

/// Everything that can go wrong in `undrained-biot`.
///
/// Pressures are in Pa, strains are dimensionless; the sign conventions are those of the
/// crate root (compression positive).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum BiotError {
    /// The porosity n must lie in the open interval (0, 1).
    ///
    /// Fix: pass the *current* porosity n = V_voids / V_total of the sample (for example
    /// from `granular-stats`, or [`crate::porosity_after_volumetric_strain`]), not the void
    /// ratio e = n / (1 - n) and not a percentage.
    #[error("porosity {porosity} is outside the open interval (0, 1); pass n = V_voids/V_total, not the void ratio or a percentage")]
    InvalidPorosity {
        /// The rejected porosity \[-\].
        porosity: f64,
    },

    /// A bulk modulus (fluid, water, grain or the result of a fluid law) is NaN, infinite,
    /// zero or negative.
    ///
    /// Fix: give a finite positive modulus in Pa (water: 2.2e9 Pa; the paper's effective
    /// fluid moduli: 8e8 to 2e9 Pa; quartz grains: about 3.7e10 Pa). For incompressible
    /// grains leave `grain_bulk_modulus` as `None` instead of passing infinity.
    #[error("{name} = {value} Pa is not a finite positive bulk modulus")]
    InvalidBulkModulus {
        /// Which modulus (for example `"fluid bulk modulus"`).
        name: &'static str,
        /// The rejected value \[Pa\].
        value: f64,
    },

    /// A strain increment or strain is NaN or infinite.
    ///
    /// Fix: check the volumetric strain measurement upstream (a degenerate strain fit or a
    /// zero reference volume gives NaN); the increment is d(eps_v) = -dV / V, compression
    /// positive, dimensionless.
    #[error("{name} = {value} is not a finite strain")]
    NonFiniteStrain {
        /// Which strain (for example `"d_eps_v"`).
        name: &'static str,
        /// The rejected value \[-\].
        value: f64,
    },

    /// A volumetric strain of 1 or more would mean a sample of zero or negative volume.
    ///
    /// Fix: eps_v = -(V - V0)/V0 must stay below 1; check the reference volume.
    #[error("volumetric strain {eps_v} >= 1 would leave the sample with no volume")]
    StrainTooLarge {
        /// The rejected volumetric strain \[-\].
        eps_v: f64,
    },

    /// The degree of saturation must lie in (0, 1].
    ///
    /// Fix: pass S_r = V_water / V_voids as a fraction (0.98, not 98). S_r = 1 is pure water;
    /// a dry sample (S_r = 0) is drained for all practical purposes and needs no pore-pressure model.
    #[error(
        "degree of saturation {saturation} is outside (0, 1]; pass a fraction, not a percentage"
    )]
    InvalidSaturation {
        /// The rejected degree of saturation \[-\].
        saturation: f64,
    },

    /// Henry's volumetric coefficient of solubility must lie in [0, 1).
    ///
    /// Fix: use 0 to ignore dissolution (free bubbles only, Boyle's law) or about 0.02 for
    /// air in water at 20 degC (Fredlund & Rahardjo 1993).
    #[error("Henry's coefficient of solubility {henry} is outside [0, 1); air in water at 20 degC is about 0.02")]
    InvalidHenryCoefficient {
        /// The rejected coefficient \[-\].
        henry: f64,
    },

    /// The Biot coefficient must lie in (0, 1], and at least equal the porosity when the
    /// grains are compressible (otherwise the Biot modulus 1/M = n/K_f + (alpha - n)/K_s
    /// could become negative, which no real material does).
    ///
    /// Fix: use alpha_Biot = 1 (the paper's value, incompressible grains) or
    /// alpha = 1 - K_drained/K_s with K_s the grain bulk modulus.
    #[error("Biot coefficient {alpha} is invalid (need 0 < alpha <= 1, and alpha >= porosity {porosity} when grains are compressible)")]
    InvalidBiotCoefficient {
        /// The rejected Biot coefficient \[-\].
        alpha: f64,
        /// The porosity it was checked against \[-\] (NaN when only the range was checked).
        porosity: f64,
    },

    /// A pressure or stress input is NaN/infinite, or an absolute pressure that must be
    /// positive is not.
    ///
    /// Fix: give stresses in Pa, compression positive; absolute pressures (atmospheric,
    /// reference pressure of a fluid law) must be positive (101325 Pa at sea level).
    #[error("{name} = {value} Pa is invalid ({requirement})")]
    InvalidPressure {
        /// Which pressure or stress.
        name: &'static str,
        /// The rejected value \[Pa\].
        value: f64,
        /// What was required of it.
        requirement: &'static str,
    },

    /// The absolute pore pressure would reach or fall below the configured minimum
    /// (cavitation). The model does not represent cavitation: the update is refused and the
    /// state is left exactly as it was before the call.
    ///
    /// Fix: this is a physical limit, not a numerical one. Real tests avoid it with a back
    /// pressure (raise `back_pressure`); a dilating dense sample with a stiff fluid reaches
    /// it quickly. If the run should continue at constant pore pressure (drained from then
    /// on), switch the boundary to drained when this error appears.
    #[error("absolute pore pressure would fall to {absolute_pressure} Pa (excess u = {excess_pressure} Pa), not above the cavitation limit {limit} Pa; the update was refused and the state left unchanged")]
    Cavitation {
        /// Absolute pore pressure the update would have produced (or an upper bound of it) \[Pa\].
        absolute_pressure: f64,
        /// Excess pore pressure it corresponds to \[Pa\].
        excess_pressure: f64,
        /// The configured minimum absolute pressure \[Pa\].
        limit: f64,
    },

    /// A fluid law was evaluated at an absolute pressure that is not positive.
    ///
    /// Fix: callers inside this crate never do this; if you call a [`crate::FluidModulus`]
    /// directly, pass absolute pressure (atmospheric + back pressure + u), not gauge pressure.
    #[error("fluid law evaluated at absolute pressure {absolute_pressure} Pa; it must be positive (pass absolute, not gauge, pressure)")]
    NonPositiveAbsolutePressure {
        /// The rejected absolute pressure \[Pa\].
        absolute_pressure: f64,
    },

    /// A fluid law returned a NaN compression (or a non-finite, non-positive modulus, which
    /// is reported as [`BiotError::InvalidBulkModulus`]).
    ///
    /// Fix: this comes from a user [`crate::FluidModulus`]; make `compression` return a
    /// finite value (or negative infinity at p + dp = 0 for a gas) for every valid interval.
    #[error("fluid law returned {quantity} = {value} at absolute pressure {absolute_pressure} Pa")]
    InvalidLawOutput {
        /// What the law returned (for example `"compression"`).
        quantity: &'static str,
        /// The returned value.
        value: f64,
        /// The absolute pressure at the start of the interval \[Pa\].
        absolute_pressure: f64,
    },

    /// The implicit pressure update did not converge. With the laws shipped here this has
    /// not been observed; a user law whose `compression` is not monotonic can cause it.
    ///
    /// Fix: check that your `FluidModulus::compression` is strictly increasing in `dp` and
    /// consistent with `bulk_modulus`; use smaller strain increments.
    #[error("pore-pressure solve did not converge after {iterations} iterations (last bracket [{lower}, {upper}] Pa)")]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Lower end of the final bracket on the pressure increment \[Pa\].
        lower: f64,
        /// Upper end of the final bracket on the pressure increment \[Pa\].
        upper: f64,
    },

    /// Input slices of the stability helper have different lengths or are empty.
    ///
    /// Fix: pass one nodal area vector and one nodal mass per boundary node.
    #[error("{area_vectors} nodal area vectors but {masses} nodal masses (need the same non-zero number)")]
    LengthMismatch {
        /// Number of area vectors given.
        area_vectors: usize,
        /// Number of masses given.
        masses: usize,
    },

    /// A geometric or inertial input of the stability helper is invalid.
    ///
    /// Fix: masses \[kg\] and the sample volume \[m^3\] must be finite and positive, area
    /// vectors \[m^2\] and time steps \[s\] finite (time steps positive).
    #[error("{name}[{index}] = {value} is invalid ({requirement})")]
    InvalidInput {
        /// Which input.
        name: &'static str,
        /// Index in the slice (0 for scalars).
        index: usize,
        /// The rejected value.
        value: f64,
        /// What was required of it.
        requirement: &'static str,
    },
}

/// Shorthand for `Result<T, BiotError>`.
pub type Result<T> = std::result::Result<T, BiotError>;

/// Checks that a bulk modulus is finite and positive.
pub(crate) fn check_modulus(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(BiotError::InvalidBulkModulus { name, value })
    }
}

/// Checks that a porosity lies in (0, 1).
pub(crate) fn check_porosity(porosity: f64) -> Result<f64> {
    if porosity > 0.0 && porosity < 1.0 {
        Ok(porosity)
    } else {
        Err(BiotError::InvalidPorosity { porosity })
    }
}

/// Checks that a stress or gauge pressure is finite.
pub(crate) fn check_finite_pressure(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(BiotError::InvalidPressure {
            name,
            value,
            requirement: "must be finite",
        })
    }
}

/// Checks that an absolute pressure is finite and positive.
pub(crate) fn check_absolute_pressure(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(BiotError::InvalidPressure {
            name,
            value,
            requirement: "absolute pressure must be finite and positive",
        })
    }
}
