//! Pore-fluid laws: the effective fluid bulk modulus K_f behind one trait.
//!
//! A law answers two questions about the pore fluid at an **absolute** pressure p \[Pa\]:
//!
//! * its tangent bulk modulus K_f(p) = -V_f dp/dV_f \[Pa\] ([`FluidModulus::bulk_modulus`]);
//! * its volumetric compression over a pressure increment,
//!   zeta(p, dp) = -ln(V_f(p + dp) / V_f(p)) = integral from p to p + dp of dp'/K_f(p')
//!   ([`FluidModulus::compression`], dimensionless, positive when the fluid is squeezed).
//!
//! The second is what makes the pore-pressure update path independent: the update solves
//! zeta(p, du) = alpha d(eps_v) / n exactly instead of multiplying d(eps_v) by a tangent
//! modulus frozen at the start of the step (see [`crate::PorePressure::update`]).
//!
//! Shipped laws: [`ConstantModulus`] (the paper's K_f, 8e8 to 2e9 Pa) and
//! [`QuasiSaturated`] (water with entrapped air bubbles, Boyle's law, optional Henry's-law
//! dissolution). [`FluidModel`] is the serde-friendly enum of both.

use serde::{Deserialize, Serialize};

use crate::error::{check_absolute_pressure, check_modulus, BiotError, Result};

/// Bulk modulus of pure water at about 20 degC \[Pa\] (2.2 GPa).
pub const WATER_BULK_MODULUS: f64 = 2.2e9;

/// Standard atmospheric pressure \[Pa\] (absolute).
pub const STANDARD_ATMOSPHERE: f64 = 101_325.0;

/// Henry's volumetric coefficient of solubility of air in water at about 20 degC \[-\]
/// (Fredlund & Rahardjo 1993 give about 0.02; 0.0187 at 20 degC is often quoted).
pub const HENRY_AIR_WATER_20C: f64 = 0.02;

/// An effective pore-fluid bulk modulus law K_f.
///
/// All pressures passed to these methods are **absolute** \[Pa\]: atmospheric plus back
/// pressure plus excess pore pressure u; [`crate::PorePressure`] does that conversion. Implementations
/// must return a finite positive modulus for every positive absolute pressure, and a
/// `compression` that is strictly increasing in `dp` and consistent with `bulk_modulus`
/// (its derivative in `dp` is 1 / K_f(p + dp)); the update's root finder relies on both.
pub trait FluidModulus {
    /// Tangent bulk modulus K_f = -V_f dp/dV_f \[Pa\] at absolute pore pressure
    /// `absolute_pressure` \[Pa\].
    ///
    /// # Errors
    /// [`BiotError::NonPositiveAbsolutePressure`] for p <= 0 or NaN, or any error of the law.
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64>;

    /// Volumetric compression zeta = -ln(V_f(p + dp)/V_f(p)) of the fluid \[-\] when its
    /// absolute pressure goes from `absolute_pressure` = p \[Pa\] to p + `dp` \[Pa\]; equal to the
    /// integral of dp'/K_f(p') over that interval. Positive for dp > 0. May return
    /// negative infinity when p + dp = 0 and the fluid then expands without bound (a gas).
    ///
    /// The default implementation integrates 1/[`bulk_modulus`](Self::bulk_modulus) with a
    /// composite 4-point Gauss–Legendre rule on 32 sub-intervals: exact for laws where
    /// 1/K_f is a polynomial of degree up to 7 in p, otherwise an approximation whose error
    /// falls as the 8th power of `dp`. Laws with a closed-form volume (all laws shipped
    /// here) override it.
    ///
    /// # Errors
    /// [`BiotError::NonPositiveAbsolutePressure`] if p <= 0 or p + dp < 0,
    /// [`BiotError::InvalidPressure`] if `dp` is not finite, or an error of the law.
    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        check_interval(absolute_pressure, dp)?;
        if dp == 0.0 {
            return Ok(0.0);
        }
        const SUB: usize = 32;
        // Nodes and weights of the 4-point Gauss–Legendre rule on [-1, 1].
        const X: [f64; 4] = [
            -0.861_136_311_594_052_6,
            -0.339_981_043_584_856_3,
            0.339_981_043_584_856_3,
            0.861_136_311_594_052_6,
        ];
        const W: [f64; 4] = [
            0.347_854_845_137_453_9,
            0.652_145_154_862_546_1,
            0.652_145_154_862_546_1,
            0.347_854_845_137_453_9,
        ];
        let h = dp / SUB as f64;
        let mut sum = 0.0;
        for s in 0..SUB {
            let mid = absolute_pressure + h * (s as f64 + 0.5);
            for (x, w) in X.iter().zip(W.iter()) {
                let k = self.bulk_modulus(mid + 0.5 * h * x)?;
                sum += w / k;
            }
        }
        Ok(0.5 * h * sum)
    }

    /// `Some(K_f)` \[Pa\] if the law does not depend on pressure; the update then uses the
    /// closed form du = (K_f / n) alpha d(eps_v) with no iteration. Default `None`.
    fn constant_modulus(&self) -> Option<f64> {
        None
    }
}

/// Validates the arguments of [`FluidModulus::compression`].
pub(crate) fn check_interval(absolute_pressure: f64, dp: f64) -> Result<()> {
    if !(absolute_pressure > 0.0 && absolute_pressure.is_finite()) {
        return Err(BiotError::NonPositiveAbsolutePressure { absolute_pressure });
    }
    if !dp.is_finite() {
        return Err(BiotError::InvalidPressure {
            name: "pressure increment dp",
            value: dp,
            requirement: "must be finite",
        });
    }
    let end = absolute_pressure + dp;
    if end < 0.0 {
        return Err(BiotError::NonPositiveAbsolutePressure {
            absolute_pressure: end,
        });
    }
    Ok(())
}

/// A pressure-independent effective fluid bulk modulus K_f \[Pa\].
///
/// This is the paper's model: K_f between 8e8 Pa (best fit to the Toyoura undrained data,
/// "effective" modulus of a not perfectly saturated fluid) and 2e9 Pa (close to water,
/// nearly constant volume). The fluid is a linear spring in pressure, so
/// zeta = dp / K_f exactly and the pore-pressure update needs no iteration.
///
/// Serialised as `{"bulk_modulus": 8e8}`; deserialisation validates the value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ConstantModulusConfig", into = "ConstantModulusConfig")]
pub struct ConstantModulus {
    bulk_modulus: f64,
}

/// Plain-data form of [`ConstantModulus`] (what serde reads and writes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantModulusConfig {
    /// Effective fluid bulk modulus K_f \[Pa\], finite and positive.
    pub bulk_modulus: f64,
}

impl ConstantModulus {
    /// A constant law with K_f = `bulk_modulus` \[Pa\].
    ///
    /// # Errors
    /// [`BiotError::InvalidBulkModulus`] unless 0 < K_f < infinity.
    pub fn new(bulk_modulus: f64) -> Result<Self> {
        check_modulus("fluid bulk modulus", bulk_modulus)?;
        Ok(Self { bulk_modulus })
    }

    /// Pure water, K_f = [`WATER_BULK_MODULUS`] = 2.2e9 Pa.
    pub fn water() -> Self {
        Self {
            bulk_modulus: WATER_BULK_MODULUS,
        }
    }

    /// The modulus K_f \[Pa\].
    pub fn value(&self) -> f64 {
        self.bulk_modulus
    }
}

impl TryFrom<ConstantModulusConfig> for ConstantModulus {
    type Error = BiotError;
    fn try_from(c: ConstantModulusConfig) -> Result<Self> {
        Self::new(c.bulk_modulus)
    }
}

impl From<ConstantModulus> for ConstantModulusConfig {
    fn from(c: ConstantModulus) -> Self {
        Self {
            bulk_modulus: c.bulk_modulus,
        }
    }
}

impl FluidModulus for ConstantModulus {
    /// Returns K_f whatever the pressure (the pressure is still validated).
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64> {
        if !(absolute_pressure > 0.0 && absolute_pressure.is_finite()) {
            return Err(BiotError::NonPositiveAbsolutePressure { absolute_pressure });
        }
        Ok(self.bulk_modulus)
    }

    /// zeta = dp / K_f, exact.
    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        check_interval(absolute_pressure, dp)?;
        Ok(dp / self.bulk_modulus)
    }

    fn constant_modulus(&self) -> Option<f64> {
        Some(self.bulk_modulus)
    }
}

/// Plain-data parameters of [`QuasiSaturated`] (what serde reads and writes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuasiSaturatedConfig {
    /// Bulk modulus of the water K_w \[Pa\]; default [`WATER_BULK_MODULUS`] (2.2e9 Pa).
    pub water_bulk_modulus: f64,
    /// Degree of saturation S_r0 = V_water / V_voids at `reference_pressure` \[-\], in (0, 1].
    /// Default 0.99.
    pub saturation: f64,
    /// Absolute pressure \[Pa\] at which `saturation` holds; default [`STANDARD_ATMOSPHERE`].
    /// To start a test at a back pressure of 200 kPa with a measured S_r, set
    /// 101325 + 200e3.
    pub reference_pressure: f64,
    /// Henry's volumetric coefficient of solubility h \[-\] in [0, 1); default 0 (no
    /// dissolution: the free air only follows Boyle's law). About 0.02 for air in water at
    /// 20 degC ([`HENRY_AIR_WATER_20C`]); with h > 0 dissolution is assumed instantaneous
    /// (equilibrium), which overstates it over the minutes of a triaxial test.
    pub henry_coefficient: f64,
}

impl Default for QuasiSaturatedConfig {
    fn default() -> Self {
        Self {
            water_bulk_modulus: WATER_BULK_MODULUS,
            saturation: 0.99,
            reference_pressure: STANDARD_ATMOSPHERE,
            henry_coefficient: 0.0,
        }
    }
}

/// Quasi-saturated pore fluid: water with entrapped air bubbles (no capillary effect).
///
/// # Law
///
/// Volumes are per unit pore volume at the reference state (S_r0 at absolute pressure p_r);
/// p is the absolute pore pressure, the same in water and bubbles (surface tension of the
/// bubbles neglected: "quasi-saturated with only entrapped bubbles", paper Section 4.1).
///
/// * water, constant bulk modulus K_w: V_w(p) = S_r0 exp(-(p - p_r)/K_w);
/// * air, isothermal ideal gas (Boyle): the air content A = (1 - S_r0 + h S_r0) p_r is
///   conserved; with Henry's law a volume h V_w0 of it (measured at the current pressure)
///   is dissolved, so the free air is V_a(p) = max(0, A/p - h S_r0). Above the
///   dissolution pressure p_d = A / (h S_r0) all air is dissolved and the fluid is water;
///   when the pressure drops again the air comes out of solution (equilibrium, reversible).
///   The dissolved volume uses the reference water volume S_r0 instead of V_w(p): the
///   relative error is (p - p_r)/K_w, below 1e-3 up to 2 MPa;
/// * current degree of saturation S_r(p) = V_w / (V_w + V_a): it rises as the bubbles
///   compress, so K_f is *not* evaluated at a fixed S_r.
///
/// Differentiating V_f = V_w + V_a gives the tangent modulus
///
/// 1/K_f = S_r/K_w + (1 - S_r + h S_r0 / V_f)/p ≈ S_r/K_w + (1 - S_r + h S_r)/p,
///
/// which is Fredlund's (1976) compressibility of an air–water mixture (Fredlund, D. G.,
/// "Density and compressibility characteristics of air–water mixtures", Can. Geotech. J.
/// 13(4), 386–396; also Fredlund & Rahardjo 1993, *Soil Mechanics for Unsaturated Soils*,
/// Wiley). With h = 0 it is the volume-weighted compressibility of a bubbly mixture used in
/// Wood's sound-speed law (Wood, A. B., 1930, *A Textbook of Sound*), with the isothermal
/// gas modulus K_air = p. At S_r0 = 1 and h = 0 it is exactly K_w.
///
/// `compression` integrates this law in closed form (the volumes above), written so that
/// small pressure increments keep full relative precision.
///
/// Not modelled: surface tension (bubble overpressure 2 gamma / r), temperature change,
/// time-dependent dissolution, water vapour; a dry or unsaturated soil with continuous air
/// and suction is outside this law.
///
/// ```
/// use undrained_biot::{FluidModulus, QuasiSaturated, QuasiSaturatedConfig};
/// # fn main() -> Result<(), undrained_biot::BiotError> {
/// // 1 % air by pore volume at one atmosphere.
/// let law = QuasiSaturated::new(QuasiSaturatedConfig { saturation: 0.99, ..Default::default() })?;
/// let k = law.bulk_modulus(101_325.0)?;
/// let wood = 1.0 / (0.99 / 2.2e9 + 0.01 / 101_325.0); // about 1.0e7 Pa, not 2.2e9
/// assert!((k - wood).abs() < 1e-9 * wood);
/// // Doubling the pressure halves the bubbles (Boyle), so saturation and K_f rise.
/// assert!(law.saturation(202_650.0)? > 0.994);
/// assert!(law.bulk_modulus(202_650.0)? > 1.9 * k);
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "QuasiSaturatedConfig", into = "QuasiSaturatedConfig")]
pub struct QuasiSaturated {
    config: QuasiSaturatedConfig,
    /// Conserved air content A = (1 - S_r0 + h S_r0) p_r \[Pa x reference pore volume\].
    air_content: f64,
    /// Pressure above which all air is dissolved \[Pa\]; infinity when h = 0.
    dissolution_pressure: f64,
}

impl QuasiSaturated {
    /// Builds the law from its parameters.
    ///
    /// # Errors
    /// [`BiotError::InvalidBulkModulus`] for K_w, [`BiotError::InvalidSaturation`],
    /// [`BiotError::InvalidPressure`] for the reference pressure,
    /// [`BiotError::InvalidHenryCoefficient`].
    pub fn new(config: QuasiSaturatedConfig) -> Result<Self> {
        check_modulus("water bulk modulus", config.water_bulk_modulus)?;
        let s = config.saturation;
        if !(s > 0.0 && s <= 1.0) {
            return Err(BiotError::InvalidSaturation { saturation: s });
        }
        check_absolute_pressure("reference pressure", config.reference_pressure)?;
        let h = config.henry_coefficient;
        if !(0.0..1.0).contains(&h) {
            return Err(BiotError::InvalidHenryCoefficient { henry: h });
        }
        let air_content = ((1.0 - s) + h * s) * config.reference_pressure;
        let dissolution_pressure = if h > 0.0 {
            air_content / (h * s)
        } else {
            f64::INFINITY
        };
        Ok(Self {
            config,
            air_content,
            dissolution_pressure,
        })
    }

    /// The parameters.
    pub fn config(&self) -> &QuasiSaturatedConfig {
        &self.config
    }

    /// Absolute pressure \[Pa\] above which all air is dissolved (infinity if h = 0).
    pub fn dissolution_pressure(&self) -> f64 {
        self.dissolution_pressure
    }

    /// Water volume per unit reference pore volume \[-\] at absolute pressure p \[Pa\].
    fn water_volume(&self, p: f64) -> f64 {
        let c = &self.config;
        c.saturation * (-(p - c.reference_pressure) / c.water_bulk_modulus).exp()
    }

    /// Free-air volume per unit reference pore volume \[-\] at absolute pressure p \[Pa\].
    fn free_air_volume(&self, p: f64) -> f64 {
        if p >= self.dissolution_pressure || self.air_content == 0.0 {
            0.0
        } else {
            // A/p - h S0 written as A (p_d - p)/(p p_d) so it reaches exactly 0 at p_d.
            if self.dissolution_pressure.is_finite() {
                self.air_content * (self.dissolution_pressure - p) / (p * self.dissolution_pressure)
            } else {
                self.air_content / p
            }
        }
    }

    /// Degree of saturation S_r = V_w / (V_w + V_a) \[-\] at absolute pore pressure
    /// `absolute_pressure` \[Pa\] (Boyle's law compresses the bubbles, so S_r rises with p).
    ///
    /// # Errors
    /// [`BiotError::NonPositiveAbsolutePressure`] for p <= 0 or NaN.
    pub fn saturation(&self, absolute_pressure: f64) -> Result<f64> {
        check_positive_pressure(absolute_pressure)?;
        let w = self.water_volume(absolute_pressure);
        Ok(w / (w + self.free_air_volume(absolute_pressure)))
    }

    /// Pore-fluid volume V_w + V_a per unit reference pore volume \[-\] at absolute pressure
    /// `absolute_pressure` \[Pa\].
    ///
    /// # Errors
    /// [`BiotError::NonPositiveAbsolutePressure`] for p <= 0 or NaN.
    pub fn fluid_volume(&self, absolute_pressure: f64) -> Result<f64> {
        check_positive_pressure(absolute_pressure)?;
        Ok(self.water_volume(absolute_pressure) + self.free_air_volume(absolute_pressure))
    }
}

fn check_positive_pressure(absolute_pressure: f64) -> Result<()> {
    if absolute_pressure > 0.0 && absolute_pressure.is_finite() {
        Ok(())
    } else {
        Err(BiotError::NonPositiveAbsolutePressure { absolute_pressure })
    }
}

impl TryFrom<QuasiSaturatedConfig> for QuasiSaturated {
    type Error = BiotError;
    fn try_from(c: QuasiSaturatedConfig) -> Result<Self> {
        Self::new(c)
    }
}

impl From<QuasiSaturated> for QuasiSaturatedConfig {
    fn from(q: QuasiSaturated) -> Self {
        q.config
    }
}

impl FluidModulus for QuasiSaturated {
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64> {
        check_positive_pressure(absolute_pressure)?;
        let p = absolute_pressure;
        let w = self.water_volume(p);
        let a = self.free_air_volume(p);
        // -dV/dp: water term, plus A/p^2 for the free air (zero once all air is dissolved).
        let air_term = if a > 0.0 {
            self.air_content / (p * p)
        } else {
            0.0
        };
        let compressibility = (w / self.config.water_bulk_modulus + air_term) / (w + a);
        Ok(1.0 / compressibility)
    }

    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        check_interval(absolute_pressure, dp)?;
        if dp == 0.0 {
            return Ok(0.0);
        }
        let p0 = absolute_pressure;
        let p1 = p0 + dp;
        let w0 = self.water_volume(p0);
        let v0 = w0 + self.free_air_volume(p0);
        if p1 == 0.0 {
            // Free air expands without bound as p -> 0; pure water stays finite.
            return Ok(if self.air_content > 0.0 {
                f64::NEG_INFINITY
            } else {
                -(w0 * (-dp / self.config.water_bulk_modulus).exp_m1() / v0).ln_1p()
            });
        }
        // Volume change written from differences, never as V(p1) - V(p0), so that a
        // 1e-9 strain increment keeps its relative precision.
        let dw = w0 * (-dp / self.config.water_bulk_modulus).exp_m1();
        let da = if self.air_content == 0.0 {
            0.0
        } else {
            let pd = self.dissolution_pressure;
            let below0 = p0 < pd;
            let below1 = p1 < pd;
            match (below0, below1) {
                (true, true) => -self.air_content * dp / (p0 * p1),
                (false, false) => 0.0,
                // Crossing p_d: the free air at the lower end is all there is.
                (true, false) => -self.free_air_volume(p0),
                (false, true) => self.free_air_volume(p1),
            }
        };
        Ok(-((dw + da) / v0).ln_1p())
    }
}

/// One of the shipped fluid laws, for configuration files.
///
/// JSON: `{"law": "constant", "bulk_modulus": 8e8}` or
/// `{"law": "quasi_saturated", "saturation": 0.98}` (missing fields take their defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum FluidModel {
    /// [`ConstantModulus`].
    Constant(ConstantModulus),
    /// [`QuasiSaturated`].
    QuasiSaturated(QuasiSaturated),
}

impl From<ConstantModulus> for FluidModel {
    fn from(m: ConstantModulus) -> Self {
        Self::Constant(m)
    }
}

impl From<QuasiSaturated> for FluidModel {
    fn from(m: QuasiSaturated) -> Self {
        Self::QuasiSaturated(m)
    }
}

impl FluidModulus for FluidModel {
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64> {
        match self {
            Self::Constant(m) => m.bulk_modulus(absolute_pressure),
            Self::QuasiSaturated(m) => m.bulk_modulus(absolute_pressure),
        }
    }

    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        match self {
            Self::Constant(m) => m.compression(absolute_pressure, dp),
            Self::QuasiSaturated(m) => m.compression(absolute_pressure, dp),
        }
    }

    fn constant_modulus(&self) -> Option<f64> {
        match self {
            Self::Constant(m) => m.constant_modulus(),
            Self::QuasiSaturated(m) => m.constant_modulus(),
        }
    }
}

impl<T: FluidModulus + ?Sized> FluidModulus for &T {
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64> {
        (**self).bulk_modulus(absolute_pressure)
    }
    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        (**self).compression(absolute_pressure, dp)
    }
    fn constant_modulus(&self) -> Option<f64> {
        (**self).constant_modulus()
    }
}

impl<T: FluidModulus + ?Sized> FluidModulus for Box<T> {
    fn bulk_modulus(&self, absolute_pressure: f64) -> Result<f64> {
        (**self).bulk_modulus(absolute_pressure)
    }
    fn compression(&self, absolute_pressure: f64, dp: f64) -> Result<f64> {
        (**self).compression(absolute_pressure, dp)
    }
    fn constant_modulus(&self) -> Option<f64> {
        (**self).constant_modulus()
    }
}
