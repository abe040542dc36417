//! Fluid laws: limits, published formulas, and consistency of the closed-form
//! compression with the tangent modulus.

#![allow(clippy::disallowed_methods)] // powi in expected values and tolerances, not in results

use undrained_biot::{
    ConstantModulus, FluidModulus, QuasiSaturated, QuasiSaturatedConfig, Result,
    HENRY_AIR_WATER_20C, STANDARD_ATMOSPHERE, WATER_BULK_MODULUS,
};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn law(saturation: f64, henry: f64) -> QuasiSaturated {
    QuasiSaturated::new(QuasiSaturatedConfig {
        saturation,
        henry_coefficient: henry,
        ..Default::default()
    })
    .unwrap()
}

/// Uses only `bulk_modulus`, so `compression` is the trait's default quadrature.
struct TangentOnly<L>(L);

impl<L: FluidModulus> FluidModulus for TangentOnly<L> {
    fn bulk_modulus(&self, p: f64) -> Result<f64> {
        self.0.bulk_modulus(p)
    }
}

#[test]
fn quasi_saturated_tends_to_water_modulus_at_full_saturation() {
    let p = STANDARD_ATMOSPHERE;
    // Exactly water at S_r = 1 (no dissolution), at any pressure.
    let water = law(1.0, 0.0);
    for &q in &[1e3, p, 1e6, 1e8] {
        assert_eq!(water.bulk_modulus(q).unwrap(), WATER_BULK_MODULUS);
    }
    // Approach: at the reference pressure the law is Wood's 1/K = S/K_w + (1 - S)/p, so
    // K_w/K_f - 1 = (1 - S)(K_w/p - 1) exactly, which vanishes as S -> 1.
    let mut previous = f64::INFINITY;
    for k in 1..=12 {
        let s = 1.0 - 10f64.powi(-k);
        let kf = law(s, 0.0).bulk_modulus(p).unwrap();
        let excess = WATER_BULK_MODULUS / kf - 1.0;
        let expected = (1.0 - s) * (WATER_BULK_MODULUS / p - 1.0);
        assert!(
            rel(excess, expected) < 1e-9,
            "S={s}: {excess} vs {expected}"
        );
        assert!(excess < previous, "must decrease monotonically towards K_w");
        previous = excess;
    }
    let kf = law(1.0 - 1e-12, 0.0).bulk_modulus(p).unwrap();
    assert!(rel(kf, WATER_BULK_MODULUS) < 3e-8);
    // Even 0.1 % air makes the mixture 20 times softer than water at 1 atm.
    assert!(law(0.999, 0.0).bulk_modulus(p).unwrap() < WATER_BULK_MODULUS / 20.0);
}

#[test]
fn quasi_saturated_matches_fredlund_formula_at_current_saturation() {
    for &(s0, h) in &[(0.9, 0.0), (0.97, HENRY_AIR_WATER_20C), (0.995, 0.01)] {
        let l = law(s0, h);
        for &p in &[3e4, STANDARD_ATMOSPHERE, 2e5, 5e5] {
            if p >= l.dissolution_pressure() {
                continue;
            }
            let s = l.saturation(p).unwrap();
            let fredlund = 1.0 / (s / WATER_BULK_MODULUS + (1.0 - s + h * s) / p);
            let kf = l.bulk_modulus(p).unwrap();
            // Differs only by the documented use of S0 instead of V_w(p) for the dissolved
            // capacity: relative h S0 |p - p_r| / (K_w (V_a + h S0)) to first order.
            let v_air = l.fluid_volume(p).unwrap() * (1.0 - s);
            let bound = 1.05 * h * s0 * (p - STANDARD_ATMOSPHERE).abs()
                / (WATER_BULK_MODULUS * (v_air + h * s0))
                + 1e-13;
            assert!(
                rel(kf, fredlund) < bound,
                "S0={s0}, h={h}, p={p}: {kf} vs {fredlund} (bound {bound:e})"
            );
        }
    }
}

#[test]
fn free_air_obeys_boyle_and_saturation_rises_with_pressure() {
    let s0 = 0.95;
    let l = law(s0, 0.0);
    let pr = STANDARD_ATMOSPHERE;
    let mut last_s = 0.0;
    for &p in &[2e4, 5e4, pr, 2e5, 4e5, 8e5] {
        let s = l.saturation(p).unwrap();
        let v = l.fluid_volume(p).unwrap();
        let air = v * (1.0 - s);
        // p V_air is conserved (isothermal ideal gas).
        assert!(rel(p * air, (1.0 - s0) * pr) < 1e-12, "p={p}");
        assert!(s > last_s, "S_r must rise with pressure");
        last_s = s;
    }
    assert_eq!(l.saturation(pr).unwrap(), s0);
}

#[test]
fn henry_dissolution_saturates_the_fluid_at_the_predicted_pressure() {
    // All air dissolves when A/p = h S0: p_d = p_r (1 - S0 + h S0)/(h S0).
    let (s0, h) = (0.99, HENRY_AIR_WATER_20C);
    let l = law(s0, h);
    let pr = STANDARD_ATMOSPHERE;
    let pd = pr * (1.0 - s0 + h * s0) / (h * s0);
    assert!(rel(l.dissolution_pressure(), pd) < 1e-14);
    assert_eq!(l.saturation(pd).unwrap(), 1.0);
    assert_eq!(l.bulk_modulus(pd * 1.01).unwrap(), WATER_BULK_MODULUS);
    assert!(l.saturation(pd * 0.99).unwrap() < 1.0);
    assert!(l.bulk_modulus(pd * 0.99).unwrap() < WATER_BULK_MODULUS / 10.0);
    // Dissolution makes the mixture more compressible than free air alone below p_d.
    let boyle = law(s0, 0.0);
    assert!(l.bulk_modulus(pr).unwrap() < boyle.bulk_modulus(pr).unwrap());
}

#[test]
fn closed_form_compression_equals_integral_of_inverse_tangent_modulus() {
    // The default trait method integrates 1/K_f numerically (Gauss–Legendre): it must agree
    // with the closed-form volumes wherever 1/K_f is smooth.
    for &(s0, h) in &[
        (0.9, 0.0),
        (0.99, 0.0),
        (0.98, HENRY_AIR_WATER_20C),
        (1.0, 0.0),
    ] {
        let l = law(s0, h);
        let numeric = TangentOnly(l);
        for &(p, dp) in &[
            (1e5f64, 1e3f64),
            (1e5, -5e4),
            (3e5, 1e5),
            (2e4, 1.0),
            (5e5, -1e5),
        ] {
            let crosses = (p.min(p + dp)..=p.max(p + dp)).contains(&l.dissolution_pressure());
            if crosses {
                continue;
            }
            let exact = l.compression(p, dp).unwrap();
            let approx = numeric.compression(p, dp).unwrap();
            assert!(
                rel(exact, approx) < 1e-10,
                "S0={s0}, h={h}, p={p}, dp={dp}: {exact} vs {approx}"
            );
        }
    }
}

#[test]
fn compression_is_minus_log_of_volume_ratio_also_across_dissolution() {
    let l = law(0.99, HENRY_AIR_WATER_20C);
    let pd = l.dissolution_pressure();
    for &(p, p1) in &[
        (1e5, 2.5e5),
        (2.5e5, 1e5),
        (pd * 0.999, pd * 1.001),
        (1e5, 1e6),
    ] {
        let zeta = l.compression(p, p1 - p).unwrap();
        let from_volumes = -(l.fluid_volume(p1).unwrap() / l.fluid_volume(p).unwrap()).ln();
        // The reference loses ~1e-16 absolute to cancellation in the volume ratio.
        assert!(
            (zeta - from_volumes).abs() < 1e-12 * from_volumes.abs() + 1e-15,
            "p={p} -> {p1}: {zeta} vs {from_volumes}"
        );
    }
}

#[test]
fn tiny_pressure_increments_keep_relative_precision() {
    // A DEM step changes u by millipascals: zeta must still be dp/K_f(p + dp/2) (midpoint
    // rule, third-order error ~1e-20 here) to round-off, with no cancellation loss.
    for &(s0, h) in &[(0.99, 0.0), (0.98, HENRY_AIR_WATER_20C), (1.0, 0.0)] {
        let l = law(s0, h);
        let p = 2e5;
        for &dp in &[1e-3, -1e-3, 1e-6] {
            let k = l.bulk_modulus(p + 0.5 * dp).unwrap();
            let zeta = l.compression(p, dp).unwrap();
            assert!(
                rel(zeta, dp / k) < 1e-12,
                "S0={s0}, dp={dp}: {zeta} vs {}",
                dp / k
            );
        }
    }
}

#[test]
fn default_quadrature_is_exact_for_polynomial_compliance() {
    // 1/K = a + b p + c p^3 integrates exactly with 4-point Gauss–Legendre.
    struct Cubic;
    impl FluidModulus for Cubic {
        fn bulk_modulus(&self, p: f64) -> Result<f64> {
            Ok(1.0 / (1e-9 + 1e-15 * p + 1e-27 * p * p * p))
        }
    }
    let (p, dp) = (1e5, 4e5);
    let q = |x: f64| 1e-9 * x + 0.5e-15 * x * x + 0.25e-27 * x.powi(4);
    let exact = q(p + dp) - q(p);
    assert!(rel(Cubic.compression(p, dp).unwrap(), exact) < 1e-13);
}

#[test]
fn constant_law_compression_is_linear_and_pressure_independent() {
    let c = ConstantModulus::new(8e8).unwrap();
    assert_eq!(c.compression(1e5, 4e5).unwrap(), 4e5 / 8e8);
    assert_eq!(c.bulk_modulus(1e3).unwrap(), c.bulk_modulus(1e7).unwrap());
    assert!(
        c.bulk_modulus(-1.0).is_err(),
        "absolute pressure must be positive"
    );
    assert!(
        c.compression(1e5, -2e5).is_err(),
        "interval may not end below zero"
    );
    assert!(c.compression(1e5, f64::NAN).is_err());
}

#[test]
fn gas_compression_diverges_at_zero_pressure_but_never_nan() {
    let l = law(0.99, 0.0);
    let z = l.compression(1e5, -1e5).unwrap();
    assert_eq!(z, f64::NEG_INFINITY);
    let water = law(1.0, 0.0);
    let zw = water.compression(1e5, -1e5).unwrap();
    assert!(zw.is_finite() && zw < 0.0);
    assert!(rel(zw, -1e5 / WATER_BULK_MODULUS) < 1e-10);
}

#[test]
fn saturated_water_with_dissolved_air_releases_bubbles_only_on_unloading() {
    use undrained_biot::{PorePressure, PorePressureConfig};
    // S_r0 = 1 with air dissolved at p_r (h > 0): compression sees pure water, a pressure
    // drop below p_r brings air out of solution.
    let l = law(1.0, HENRY_AIR_WATER_20C);
    let pr = STANDARD_ATMOSPHERE;
    assert_eq!(l.dissolution_pressure(), pr);
    assert_eq!(l.bulk_modulus(2.0 * pr).unwrap(), WATER_BULK_MODULUS);
    let s_half = l.saturation(0.5 * pr).unwrap();
    // Free air at p_r/2: A/p - h = h (p_r/p - 1) = h, water V_w = exp(+p_r/(2 K_w)).
    let water_volume = (0.5 * pr / WATER_BULK_MODULUS).exp();
    assert!(rel(1.0 / s_half - 1.0, HENRY_AIR_WATER_20C / water_volume) < 1e-12);
    // A dilation that would cavitate pure water (K_w/n * 1e-4 = 550 kPa > 1 atm) is taken
    // up by the released bubbles.
    let mut pore = PorePressure::new(PorePressureConfig::default(), l).unwrap();
    let du = pore.update(-1e-4, 0.4).unwrap();
    assert!(du < 0.0 && pore.absolute_pressure() > 0.0);
    assert!(pore.absolute_pressure() < pr);
    let mut water = PorePressure::new(PorePressureConfig::default(), law(1.0, 0.0)).unwrap();
    assert!(water.update(-1e-4, 0.4).is_err(), "pure water cavitates");
}

#[test]
fn boxed_user_law_drives_the_update_like_the_concrete_law() {
    use undrained_biot::{PorePressure, PorePressureConfig};
    let concrete = law(0.97, 0.0);
    let boxed: Box<dyn FluidModulus> = Box::new(concrete);
    let mut a = PorePressure::new(PorePressureConfig::default(), concrete).unwrap();
    let mut b = PorePressure::new(PorePressureConfig::default(), boxed).unwrap();
    for i in 0..100 {
        let d = 1e-5 * ((i as f64) * 0.3).sin();
        assert_eq!(
            a.update(d, 0.4).unwrap().to_bits(),
            b.update(d, 0.4).unwrap().to_bits()
        );
    }
}

#[test]
fn a_user_law_returning_nan_is_reported_not_propagated() {
    use undrained_biot::{BiotError, PorePressure, PorePressureConfig};
    struct Broken;
    impl FluidModulus for Broken {
        fn bulk_modulus(&self, _p: f64) -> Result<f64> {
            Ok(1e8)
        }
        fn compression(&self, _p: f64, _dp: f64) -> Result<f64> {
            Ok(f64::NAN)
        }
    }
    let mut pore = PorePressure::new(PorePressureConfig::default(), Broken).unwrap();
    for d in [1e-5, -1e-5] {
        let e = pore.update(d, 0.4).unwrap_err();
        assert!(matches!(e, BiotError::InvalidLawOutput { .. }), "{e:?}");
    }
    assert_eq!(pore.excess_pressure(), 0.0);
    struct NegativeModulus;
    impl FluidModulus for NegativeModulus {
        fn bulk_modulus(&self, _p: f64) -> Result<f64> {
            Ok(-1e8)
        }
    }
    assert!(matches!(
        PorePressure::new(PorePressureConfig::default(), NegativeModulus),
        Err(BiotError::InvalidBulkModulus { .. })
    ));
}
