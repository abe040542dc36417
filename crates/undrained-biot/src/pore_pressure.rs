//! The excess pore-pressure state and its update (paper Eq. 12–13, design §7).

use serde::{Deserialize, Serialize};

use crate::error::{check_finite_pressure, check_modulus, check_porosity, BiotError, Result};
use crate::fluid::{FluidModel, FluidModulus, STANDARD_ATMOSPHERE};

/// Parameters of the pore-pressure coupling (plain data, serde).
///
/// JSON with every field (all optional, defaults shown):
/// `{"alpha_biot": 1.0, "grain_bulk_modulus": null, "atmospheric_pressure": 101325.0,
///   "back_pressure": 0.0, "min_absolute_pressure": 0.0}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PorePressureConfig {
    /// Biot coefficient alpha \[-\], in (0, 1]; default 1 (the paper's value).
    pub alpha_biot: f64,
    /// Bulk modulus of the solid grains K_s \[Pa\]; `None` (default, the paper's assumption)
    /// means incompressible grains, so the Biot modulus is M = K_f / n. With `Some(K_s)`
    /// the full Biot modulus 1/M = n/K_f + (alpha - n)/K_s is used (quartz: about 3.7e10 Pa).
    pub grain_bulk_modulus: Option<f64>,
    /// Atmospheric pressure \[Pa, absolute\]; default 101325 Pa.
    pub atmospheric_pressure: f64,
    /// Back pressure \[Pa, gauge\] applied to the pore fluid before shearing; default 0.
    /// The pore pressure at u = 0 is atmospheric + back pressure (absolute); only
    /// pressure-dependent laws (air bubbles) and the cavitation check see it.
    pub back_pressure: f64,
    /// Cavitation limit \[Pa, absolute\]: an update that would bring the absolute pore
    /// pressure to or below it is refused with [`BiotError::Cavitation`]. Default 0; the
    /// vapour pressure of water (about 2.3e3 Pa at 20 degC) is the physical choice.
    pub min_absolute_pressure: f64,
}

impl Default for PorePressureConfig {
    fn default() -> Self {
        Self {
            alpha_biot: 1.0,
            grain_bulk_modulus: None,
            atmospheric_pressure: STANDARD_ATMOSPHERE,
            back_pressure: 0.0,
            min_absolute_pressure: 0.0,
        }
    }
}

impl PorePressureConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`BiotError::InvalidBiotCoefficient`] unless 0 < alpha <= 1;
    /// [`BiotError::InvalidBulkModulus`] for a non-positive or non-finite K_s;
    /// [`BiotError::InvalidPressure`] for a non-positive atmospheric pressure, a non-finite
    /// back pressure, a negative or non-finite cavitation limit, or a reference pressure
    /// (atmospheric + back) not above the cavitation limit.
    pub fn validate(&self) -> Result<()> {
        let a = self.alpha_biot;
        if !(a > 0.0 && a <= 1.0) {
            return Err(BiotError::InvalidBiotCoefficient {
                alpha: a,
                porosity: f64::NAN,
            });
        }
        if let Some(ks) = self.grain_bulk_modulus {
            check_modulus("grain bulk modulus", ks)?;
        }
        crate::error::check_absolute_pressure("atmospheric pressure", self.atmospheric_pressure)?;
        check_finite_pressure("back pressure", self.back_pressure)?;
        let m = self.min_absolute_pressure;
        if !(m.is_finite() && m >= 0.0) {
            return Err(BiotError::InvalidPressure {
                name: "min absolute pressure",
                value: m,
                requirement: "cavitation limit must be finite and >= 0 (absolute)",
            });
        }
        let p_ref = self.reference_absolute_pressure();
        if !is_above(p_ref, m) {
            return Err(BiotError::InvalidPressure {
                name: "atmospheric + back pressure",
                value: p_ref,
                requirement: "initial absolute pore pressure must exceed the cavitation limit",
            });
        }
        Ok(())
    }

    /// Absolute pore pressure at u = 0 \[Pa\]: atmospheric + back pressure.
    pub fn reference_absolute_pressure(&self) -> f64 {
        self.atmospheric_pressure + self.back_pressure
    }
}

/// Biot modulus M \[Pa\] from the fluid modulus K_f \[Pa\], porosity n \[-\], Biot coefficient
/// alpha \[-\] and grain modulus K_s \[Pa\] (`None` = incompressible grains):
/// 1/M = n/K_f + (alpha - n)/K_s, which is M = K_f / n for incompressible grains (the
/// paper's M). The paper's Eq. 12, (1/M) du/dt = alpha d(eps_v)/dt, then reads
/// du = M alpha d(eps_v).
///
/// # Errors
/// [`BiotError::InvalidBulkModulus`], [`BiotError::InvalidPorosity`],
/// [`BiotError::InvalidBiotCoefficient`] (also when K_s is finite and alpha < n).
pub fn biot_modulus(
    fluid_bulk_modulus: f64,
    porosity: f64,
    alpha_biot: f64,
    grain_bulk_modulus: Option<f64>,
) -> Result<f64> {
    check_modulus("fluid bulk modulus", fluid_bulk_modulus)?;
    check_porosity(porosity)?;
    check_alpha(alpha_biot, porosity, grain_bulk_modulus)?;
    Ok(match grain_bulk_modulus {
        None => fluid_bulk_modulus / porosity,
        Some(ks) => {
            check_modulus("grain bulk modulus", ks)?;
            1.0 / (porosity / fluid_bulk_modulus + (alpha_biot - porosity) / ks)
        }
    })
}

/// `value > limit`, false when either is NaN (spelled out so NaN handling is explicit).
fn is_above(value: f64, limit: f64) -> bool {
    matches!(value.partial_cmp(&limit), Some(std::cmp::Ordering::Greater))
}

fn check_alpha(alpha: f64, porosity: f64, grain_bulk_modulus: Option<f64>) -> Result<()> {
    let bad_range = !(alpha > 0.0 && alpha <= 1.0);
    let bad_vs_n = grain_bulk_modulus.is_some() && alpha < porosity;
    if bad_range || bad_vs_n {
        Err(BiotError::InvalidBiotCoefficient { alpha, porosity })
    } else {
        Ok(())
    }
}

/// Skempton's B = du / d(sigma) \[-\] for an isotropic total-stress increment on a sample
/// whose skeleton has drained bulk modulus `drained_bulk_modulus` \[Pa\], with the paper's
/// coupling (pore pressure du = alpha M d(eps_v), effective stress sigma - u):
/// B = alpha M / (K_d + alpha M). For alpha = 1 and incompressible grains this is the
/// classical B = 1 / (1 + n K_d / K_f). Useful to check a K_f choice against a lab B-value.
///
/// # Errors
/// As [`biot_modulus`], plus [`BiotError::InvalidBulkModulus`] for K_d.
pub fn skempton_b(
    drained_bulk_modulus: f64,
    fluid_bulk_modulus: f64,
    porosity: f64,
    alpha_biot: f64,
    grain_bulk_modulus: Option<f64>,
) -> Result<f64> {
    check_modulus("drained bulk modulus", drained_bulk_modulus)?;
    let m = biot_modulus(fluid_bulk_modulus, porosity, alpha_biot, grain_bulk_modulus)?;
    let am = alpha_biot * m;
    Ok(am / (drained_bulk_modulus + am))
}

/// Porosity n \[-\] after a volumetric strain eps_v \[-\] (compression positive,
/// eps_v = -(V - V0)/V0) from an initial porosity `initial_porosity` n0, with
/// incompressible grains: n = 1 - (1 - n0)/(1 - eps_v).
///
/// # Errors
/// [`BiotError::InvalidPorosity`] for n0 outside (0, 1) or if the compression closes all
/// voids (the result is then reported as the rejected porosity);
/// [`BiotError::NonFiniteStrain`]; [`BiotError::StrainTooLarge`] for eps_v >= 1.
pub fn porosity_after_volumetric_strain(initial_porosity: f64, eps_v: f64) -> Result<f64> {
    check_porosity(initial_porosity)?;
    if !eps_v.is_finite() {
        return Err(BiotError::NonFiniteStrain {
            name: "eps_v",
            value: eps_v,
        });
    }
    if eps_v >= 1.0 {
        return Err(BiotError::StrainTooLarge { eps_v });
    }
    // n = (n0 - eps_v)/(1 - eps_v): same value, no cancellation near n = 1.
    let n = (initial_porosity - eps_v) / (1.0 - eps_v);
    check_porosity(n)
}

/// Excess pore pressure of an undrained sample and its update from the volumetric strain.
///
/// u \[Pa\] is the excess pore pressure: positive when the sample tends to contract, zero at
/// the start of shearing. The absolute pore pressure is atmospheric + back pressure + u.
///
/// The update (paper Eq. 12, with M = K_f / n) is
/// du = (K_f / n) alpha_Biot d(eps_v), eps_v compression positive, and the membrane (or the
/// lateral stress target of a rigid or periodic boundary) receives the effective cell
/// pressure sigma_c' = sigma_c - u (Eq. 13, [`effective_cell_pressure`](Self::effective_cell_pressure)).
///
/// # How one step is computed
///
/// * Constant K_f ([`FluidModulus::constant_modulus`] is `Some`): the closed form above,
///   three floating-point operations, exact to round-off; there is no stability limit on the size of d(eps_v) because
///   nothing is iterated (K_f = 1e10 Pa at n = 0.3 is as exact as 1e8 Pa).
/// * Pressure-dependent K_f: the step solves, at the porosity n given for that step,
///   zeta(p, du) + beta du = alpha d(eps_v) / n, beta = (alpha - n)/(n K_s),
///   where zeta is the exact fluid compression ([`FluidModulus::compression`]). This is
///   the integral of Eq. 12 over the step, not an explicit Euler step with K_f frozen, so
///   the result does not depend on how a strain path is cut into steps (at fixed n) and an
///   air-bearing fluid can never be driven to negative absolute pressure by a large
///   dilation. A safeguarded Newton iteration on a bracket, started from the explicit
///   (tangent) predictor, needs about 5 to 7 law evaluations per DEM-size step (tested:
///   at most 10, also across the dissolution kink of the Henry law).
///
/// The stability concern of a stiff fluid is therefore not this update but the
/// mechanical system it feeds: see [`crate::stability`].
///
/// An update that fails (bad input, cavitation) leaves the state untouched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound(
    serialize = "F: Serialize + Clone",
    deserialize = "F: Deserialize<'de> + FluidModulus"
))]
#[serde(
    try_from = "PorePressureCheckpoint<F>",
    into = "PorePressureCheckpoint<F>"
)]
pub struct PorePressure<F = FluidModel> {
    config: PorePressureConfig,
    fluid: F,
    excess_pressure: f64,
    volumetric_strain: f64,
}

/// Serialised form of [`PorePressure`]: configuration, fluid law and state, for checkpoints.
///
/// A resumed run continues bitwise only if the format reads every `f64` back exactly: with
/// `serde_json` enable its `float_roundtrip` feature (its default parser can be off by one
/// ulp, which this crate's checkpoint test caught); binary formats are exact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PorePressureCheckpoint<F> {
    /// Coupling parameters.
    pub config: PorePressureConfig,
    /// Fluid law.
    pub fluid: F,
    /// Excess pore pressure u \[Pa\].
    pub excess_pressure: f64,
    /// Accumulated volumetric strain \[-\], compression positive.
    pub volumetric_strain: f64,
}

impl<F: FluidModulus> TryFrom<PorePressureCheckpoint<F>> for PorePressure<F> {
    type Error = BiotError;
    fn try_from(c: PorePressureCheckpoint<F>) -> Result<Self> {
        let mut s = Self::new(c.config, c.fluid)?;
        check_finite_pressure("excess pore pressure", c.excess_pressure)?;
        if !c.volumetric_strain.is_finite() {
            return Err(BiotError::NonFiniteStrain {
                name: "volumetric strain",
                value: c.volumetric_strain,
            });
        }
        let p = s.config.reference_absolute_pressure() + c.excess_pressure;
        if !is_above(p, s.config.min_absolute_pressure) {
            return Err(BiotError::Cavitation {
                absolute_pressure: p,
                excess_pressure: c.excess_pressure,
                limit: s.config.min_absolute_pressure,
            });
        }
        s.excess_pressure = c.excess_pressure;
        s.volumetric_strain = c.volumetric_strain;
        Ok(s)
    }
}

impl<F: Clone> From<PorePressure<F>> for PorePressureCheckpoint<F> {
    fn from(s: PorePressure<F>) -> Self {
        Self {
            config: s.config,
            fluid: s.fluid,
            excess_pressure: s.excess_pressure,
            volumetric_strain: s.volumetric_strain,
        }
    }
}

/// Largest number of root-finder iterations before [`BiotError::NoConvergence`].
const MAX_ITERATIONS: usize = 200;

impl<F: FluidModulus> PorePressure<F> {
    /// A state at u = 0 with the given coupling parameters and fluid law.
    ///
    /// # Errors
    /// Any error of [`PorePressureConfig::validate`], or of the fluid law at the reference
    /// pressure (atmospheric + back pressure).
    pub fn new(config: PorePressureConfig, fluid: F) -> Result<Self> {
        config.validate()?;
        check_modulus(
            "fluid bulk modulus (from the law)",
            fluid.bulk_modulus(config.reference_absolute_pressure())?,
        )?;
        Ok(Self {
            config,
            fluid,
            excess_pressure: 0.0,
            volumetric_strain: 0.0,
        })
    }

    /// Advances the state by a volumetric strain increment `d_eps_v` \[-\] (compression
    /// positive: d(eps_v) = -dV/V) at the current porosity `porosity` n \[-\], and returns the
    /// pore-pressure increment du \[Pa\].
    ///
    /// Constant K_f: du = (K_f / n) alpha d(eps_v) exactly (or alpha d(eps_v) M with the full
    /// Biot modulus when K_s is set). Pressure-dependent K_f: the exact integral over the
    /// step (see the type's docs).
    ///
    /// # Errors
    /// [`BiotError::NonFiniteStrain`], [`BiotError::InvalidPorosity`],
    /// [`BiotError::InvalidBiotCoefficient`] (alpha < n with compressible grains),
    /// [`BiotError::Cavitation`] if the absolute pressure would not stay above the limit,
    /// errors of the fluid law, [`BiotError::NoConvergence`] (not observed with the shipped
    /// laws). On error the state is unchanged.
    pub fn update(&mut self, d_eps_v: f64, porosity: f64) -> Result<f64> {
        if !d_eps_v.is_finite() {
            return Err(BiotError::NonFiniteStrain {
                name: "d_eps_v",
                value: d_eps_v,
            });
        }
        let n = check_porosity(porosity)?;
        let alpha = self.config.alpha_biot;
        check_alpha(alpha, n, self.config.grain_bulk_modulus)?;
        let du = if d_eps_v == 0.0 {
            0.0
        } else if let Some(kf) = self.fluid.constant_modulus() {
            match self.config.grain_bulk_modulus {
                // The paper's Eq. 12 as written, M = K_f / n.
                None => kf / n * alpha * d_eps_v,
                Some(ks) => alpha * d_eps_v / (n / kf + (alpha - n) / ks),
            }
        } else {
            self.solve_increment(d_eps_v, n)?
        };
        let u_new = self.excess_pressure + du;
        let p_new = self.absolute_pressure_at(u_new);
        if !is_above(p_new, self.config.min_absolute_pressure) || !u_new.is_finite() {
            return Err(BiotError::Cavitation {
                absolute_pressure: p_new,
                excess_pressure: u_new,
                limit: self.config.min_absolute_pressure,
            });
        }
        self.excess_pressure = u_new;
        self.volumetric_strain += d_eps_v;
        Ok(du)
    }

    /// Advances the state to the accumulated volumetric strain `volumetric_strain` eps_v \[-\]
    /// (compression positive, eps_v = -(V - V0)/V0, the same reference as all previous
    /// calls) at porosity `porosity` \[-\], and returns du \[Pa\]. Convenient when the boundary
    /// reports eps_v rather than its increment; afterwards
    /// [`volumetric_strain`](Self::volumetric_strain) equals the argument exactly.
    ///
    /// # Errors
    /// As [`update`](Self::update); [`BiotError::NonFiniteStrain`] for a NaN or infinite eps_v.
    pub fn update_to_strain(&mut self, volumetric_strain: f64, porosity: f64) -> Result<f64> {
        if !volumetric_strain.is_finite() {
            return Err(BiotError::NonFiniteStrain {
                name: "volumetric strain",
                value: volumetric_strain,
            });
        }
        let du = self.update(volumetric_strain - self.volumetric_strain, porosity)?;
        self.volumetric_strain = volumetric_strain;
        Ok(du)
    }

    /// Solves zeta(p0, dp) + beta dp = alpha d_eps_v / n for dp (pressure-dependent law).
    fn solve_increment(&self, d_eps_v: f64, n: f64) -> Result<f64> {
        let alpha = self.config.alpha_biot;
        let beta = match self.config.grain_bulk_modulus {
            None => 0.0,
            Some(ks) => (alpha - n) / (n * ks),
        };
        let target = alpha * d_eps_v / n;
        let p0 = self.absolute_pressure();
        let g = |dp: f64| -> Result<f64> {
            let zeta = self.fluid.compression(p0, dp)?;
            if zeta.is_nan() {
                return Err(BiotError::InvalidLawOutput {
                    quantity: "compression",
                    value: zeta,
                    absolute_pressure: p0,
                });
            }
            Ok(zeta + beta * dp - target)
        };
        let slope = |dp: f64| -> Result<f64> {
            let k = self.fluid.bulk_modulus(p0 + dp)?;
            check_modulus("fluid bulk modulus (from the law)", k)?;
            Ok(1.0 / k + beta)
        };
        // Explicit (tangent) predictor: Eq. 12 with K_f frozen at the start of the step.
        let slope0 = slope(0.0)?;
        let predictor = target / slope0;
        // Bracket [lo, hi] with g(lo) < 0 <= g(hi) (g is increasing), and a start point x
        // whose residual g(x) is already known, so no evaluation is repeated.
        let (mut lo, mut hi, mut x, mut gx);
        if target > 0.0 {
            let g_pred = g(predictor)?;
            (x, gx) = (predictor, g_pred);
            if g_pred >= 0.0 {
                (lo, hi) = (0.0, predictor);
            } else {
                // The predictor undershoots (convex compression, or round-off for a linear
                // law): widen the bracket upward by a multiple of the Newton correction, not
                // by doubling the predictor, so Newton stays inside a tight bracket.
                lo = predictor;
                let mut width =
                    2.0 * (-g_pred / slope(predictor)?).max(4.0 * f64::EPSILON * predictor.abs());
                let mut grow = 0;
                loop {
                    hi = predictor + width;
                    if !hi.is_finite() || grow > MAX_ITERATIONS {
                        return Err(BiotError::NoConvergence {
                            iterations: grow,
                            lower: lo,
                            upper: hi,
                        });
                    }
                    if g(hi)? >= 0.0 {
                        break;
                    }
                    width *= 2.0;
                    grow += 1;
                }
            }
        } else {
            hi = 0.0;
            let limit = self.config.min_absolute_pressure;
            let d_min = limit - p0;
            // Residual at the predictor, when it lies above the cavitation limit.
            let g_pred = if predictor > d_min {
                Some(g(predictor)?)
            } else {
                None
            };
            match g_pred {
                // The root lies in (predictor, 0], above the cavitation limit.
                Some(gp) if gp < 0.0 => {
                    lo = predictor;
                    (x, gx) = (predictor, gp);
                }
                _ => {
                    let g_min = g(d_min)?;
                    if g_min >= 0.0 {
                        // The solution lies at or below the cavitation limit.
                        return Err(BiotError::Cavitation {
                            absolute_pressure: limit,
                            excess_pressure: self.excess_pressure + d_min,
                            limit,
                        });
                    }
                    lo = d_min;
                    match g_pred {
                        // g(predictor) >= 0: the root is in (d_min, predictor], usually
                        // within round-off of the predictor (linear law, pure water).
                        Some(gp) => {
                            hi = predictor;
                            (x, gx) = (predictor, gp);
                        }
                        None => {
                            x = lo + 0.5 * (hi - lo);
                            gx = g(x)?;
                        }
                    }
                }
            }
        }
        // Safeguarded Newton on the bracket, starting from the predictor when it is usable:
        // for the strain increments of a DEM step it is already within ~1e-6 of the root,
        // and one Newton correction then suffices.
        let (mut x_prev, mut slope_prev) = (0.0, slope0);
        for _ in 0..MAX_ITERATIONS {
            if gx == 0.0 {
                return Ok(x);
            }
            if gx < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let s = if p0 + x > 0.0 { slope(x)? } else { f64::NAN };
            let step = gx / s;
            let tol = 4.0 * f64::EPSILON * x.abs();
            // Converged: the Newton correction is at round-off level (test this before the
            // bracket safeguard, which would otherwise bisect away from a root at x).
            if step.abs() <= tol {
                return Ok(x - step);
            }
            let mut next = x - step;
            let newton_inside = next > lo && next < hi;
            if newton_inside && step.abs() <= 1e-3 * x.abs() && x != x_prev {
                // Newton's error after this correction is about (g''/2g') step^2; g'' is
                // estimated from the slopes at the last two iterates. Accept when that is
                // below round-off, saving one more pair of law evaluations.
                let curvature = ((s - slope_prev) / (x - x_prev)).abs();
                if curvature / (2.0 * s) * step * step <= tol {
                    return Ok(next);
                }
            }
            if !newton_inside {
                next = lo + 0.5 * (hi - lo);
            }
            if hi - lo <= 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) {
                return Ok(next);
            }
            (x_prev, slope_prev) = (x, s);
            x = next;
            gx = g(x)?;
        }
        Err(BiotError::NoConvergence {
            iterations: MAX_ITERATIONS,
            lower: lo,
            upper: hi,
        })
    }

    /// Excess pore pressure u \[Pa\] (positive when the sample tended to contract).
    pub fn excess_pressure(&self) -> f64 {
        self.excess_pressure
    }

    /// Absolute pore pressure \[Pa\]: atmospheric + back pressure + u.
    pub fn absolute_pressure(&self) -> f64 {
        self.absolute_pressure_at(self.excess_pressure)
    }

    fn absolute_pressure_at(&self, u: f64) -> f64 {
        self.config.reference_absolute_pressure() + u
    }

    /// Sum of all accepted strain increments \[-\] (compression positive).
    pub fn volumetric_strain(&self) -> f64 {
        self.volumetric_strain
    }

    /// Effective cell pressure sigma_c' = sigma_c - u \[Pa\] (Eq. 13) for a total cell
    /// pressure `cell_pressure` sigma_c \[Pa, compression positive\]. This is what the
    /// membrane (or a lateral stress servo) must apply to the skeleton.
    ///
    /// # Errors
    /// [`BiotError::InvalidPressure`] if `cell_pressure` is not finite.
    pub fn effective_cell_pressure(&self, cell_pressure: f64) -> Result<f64> {
        check_finite_pressure("cell pressure", cell_pressure)?;
        Ok(cell_pressure - self.excess_pressure)
    }

    /// Pore-pressure ratio r_u = u / p'_0 \[-\] for the initial mean effective stress
    /// `initial_mean_effective_stress` p'_0 \[Pa\] (liquefaction criterion of cyclic tests,
    /// r_u >= 0.95).
    ///
    /// # Errors
    /// [`BiotError::InvalidPressure`] unless p'_0 is finite and positive.
    pub fn pore_pressure_ratio(&self, initial_mean_effective_stress: f64) -> Result<f64> {
        let p0 = initial_mean_effective_stress;
        if !(p0.is_finite() && p0 > 0.0) {
            return Err(BiotError::InvalidPressure {
                name: "initial mean effective stress",
                value: p0,
                requirement: "must be finite and positive",
            });
        }
        Ok(self.excess_pressure / p0)
    }

    /// Tangent fluid modulus K_f \[Pa\] at the current absolute pore pressure.
    ///
    /// # Errors
    /// Errors of the fluid law.
    pub fn tangent_fluid_modulus(&self) -> Result<f64> {
        self.fluid.bulk_modulus(self.absolute_pressure())
    }

    /// Tangent Biot modulus M \[Pa\] at the current pressure and porosity `porosity` \[-\]
    /// (see [`biot_modulus`]).
    ///
    /// # Errors
    /// As [`biot_modulus`].
    pub fn tangent_biot_modulus(&self, porosity: f64) -> Result<f64> {
        biot_modulus(
            self.tangent_fluid_modulus()?,
            porosity,
            self.config.alpha_biot,
            self.config.grain_bulk_modulus,
        )
    }

    /// Tangent volumetric stiffness du/d(eps_v) = alpha M \[Pa\] that the pore fluid adds to
    /// the sample at porosity `porosity` \[-\]; the input of
    /// [`crate::stability::fluid_coupling_eigenvalue`].
    ///
    /// # Errors
    /// As [`biot_modulus`].
    pub fn volumetric_stiffness(&self, porosity: f64) -> Result<f64> {
        Ok(self.config.alpha_biot * self.tangent_biot_modulus(porosity)?)
    }

    /// The coupling parameters.
    pub fn config(&self) -> &PorePressureConfig {
        &self.config
    }

    /// The fluid law.
    pub fn fluid(&self) -> &F {
        &self.fluid
    }
}
