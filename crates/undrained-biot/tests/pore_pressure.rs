//! Pore-pressure update (Eq. 12–13): the issue's required behaviour, the full Biot
//! modulus, cavitation, errors and checkpoints.

use undrained_biot::{
    biot_modulus, porosity_after_volumetric_strain, skempton_b, BiotError, ConstantModulus,
    FluidModel, PorePressure, PorePressureConfig, QuasiSaturated, QuasiSaturatedConfig,
};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn constant(k: f64) -> PorePressure<ConstantModulus> {
    PorePressure::new(
        PorePressureConfig::default(),
        ConstantModulus::new(k).unwrap(),
    )
    .unwrap()
}

fn bubbly(saturation: f64, henry: f64, back_pressure: f64) -> PorePressure<QuasiSaturated> {
    let config = PorePressureConfig {
        back_pressure,
        ..Default::default()
    };
    let law = QuasiSaturated::new(QuasiSaturatedConfig {
        saturation,
        henry_coefficient: henry,
        reference_pressure: config.reference_absolute_pressure(),
        ..Default::default()
    })
    .unwrap();
    PorePressure::new(config, law).unwrap()
}

#[test]
fn constant_strain_steps_grow_u_linearly_with_slope_kf_over_n() {
    for &(k, n) in &[(8e8, 0.441), (2e9, 0.40), (2.2e9, 0.35)] {
        let mut pore = constant(k);
        let d = 2e-6;
        let slope = k / n;
        let mut worst = 0.0f64;
        for step in 1..=1000 {
            let du = pore.update(d, n).unwrap();
            assert_eq!(du, k / n * d, "every increment is the closed form");
            let expected = slope * d * step as f64;
            worst = worst.max(rel(pore.excess_pressure(), expected));
        }
        assert!(
            worst < 1e-12,
            "K_f={k}, n={n}: worst relative deviation {worst:e}"
        );
        assert!(rel(pore.volumetric_strain(), 1000.0 * d) < 1e-12);
    }
}

#[test]
fn dilating_sample_lowers_u_for_every_law() {
    let laws: Vec<FluidModel> = vec![
        ConstantModulus::new(8e8).unwrap().into(),
        QuasiSaturated::new(QuasiSaturatedConfig::default())
            .unwrap()
            .into(),
        QuasiSaturated::new(QuasiSaturatedConfig {
            saturation: 0.95,
            henry_coefficient: 0.02,
            ..Default::default()
        })
        .unwrap()
        .into(),
    ];
    for law in laws {
        let config = PorePressureConfig {
            back_pressure: 300e3,
            ..Default::default()
        };
        let mut pore = PorePressure::new(config, law).unwrap();
        let mut previous = pore.excess_pressure();
        for _ in 0..200 {
            let du = pore.update(-1e-6, 0.44).unwrap();
            assert!(du < 0.0, "{law:?}: dilation gave du = {du}");
            assert!(pore.excess_pressure() < previous);
            previous = pore.excess_pressure();
        }
        assert!(
            previous < 0.0,
            "u must be negative (suction relative to back pressure)"
        );
    }
}

#[test]
fn stiff_fluid_1e10_at_porosity_0_3_is_exact_linear_and_bounded() {
    // design §13 extreme: the update has no stability limit, so even 1e-4 per step is exact.
    let (k, n) = (1e10, 0.3);
    let config = PorePressureConfig {
        back_pressure: 1e9,
        ..Default::default()
    };
    let mut pore = PorePressure::new(config, ConstantModulus::new(k).unwrap()).unwrap();
    let d = 1e-4;
    for step in 1..=100 {
        pore.update(d, n).unwrap();
        let expected = k / n * d * step as f64;
        assert!(rel(pore.excess_pressure(), expected) < 1e-13);
    }
    // Cyclic loading with zero net strain returns u to zero (no drift, no growth).
    let mut cyclic = constant(k);
    let mut max_u = 0.0f64;
    for cycle in 0..1000 {
        let sign = if cycle % 2 == 0 { 1.0 } else { -1.0 };
        for _ in 0..10 {
            cyclic.update(sign * 1e-7, n).unwrap();
            max_u = max_u.max(cyclic.excess_pressure().abs());
        }
    }
    let amplitude = k / n * 1e-6;
    assert!(rel(max_u, amplitude) < 1e-9, "peak {max_u} vs {amplitude}");
    assert!(cyclic.excess_pressure().abs() < 1e-9 * amplitude);
}

#[test]
fn effective_cell_pressure_is_cell_pressure_minus_u() {
    let mut pore = constant(8e8);
    pore.update(1e-4, 0.4).unwrap();
    let u = pore.excess_pressure();
    assert_eq!(pore.effective_cell_pressure(400e3).unwrap(), 400e3 - u);
    assert!(matches!(
        pore.effective_cell_pressure(f64::NAN),
        Err(BiotError::InvalidPressure { .. })
    ));
    // r_u = u / p'_0.
    assert_eq!(pore.pore_pressure_ratio(400e3).unwrap(), u / 400e3);
    assert!(pore.pore_pressure_ratio(0.0).is_err());
}

#[test]
fn full_biot_modulus_reduces_to_paper_and_matches_hand_value() {
    assert_eq!(biot_modulus(2e9, 0.4, 1.0, None).unwrap(), 2e9 / 0.4);
    // Water in quartz sand: 1/M = 0.4/2.2e9 + 0.6/3.7e10.
    let m = biot_modulus(2.2e9, 0.4, 1.0, Some(3.7e10)).unwrap();
    let hand = 1.0 / (0.4 / 2.2e9 + 0.6 / 3.7e10);
    assert!(rel(m, hand) < 1e-15);
    assert!(m < 2.2e9 / 0.4, "grain compressibility softens M");
    // K_s -> infinity recovers K_f / n.
    let m_stiff = biot_modulus(2.2e9, 0.4, 1.0, Some(1e30)).unwrap();
    assert!(rel(m_stiff, 2.2e9 / 0.4) < 1e-12);
    // The state uses it: du = alpha M d(eps_v).
    let config = PorePressureConfig {
        grain_bulk_modulus: Some(3.7e10),
        alpha_biot: 0.9,
        ..Default::default()
    };
    let mut pore = PorePressure::new(config, ConstantModulus::water()).unwrap();
    let du = pore.update(1e-5, 0.4).unwrap();
    let m = biot_modulus(2.2e9, 0.4, 0.9, Some(3.7e10)).unwrap();
    assert!(rel(du, 0.9 * m * 1e-5) < 1e-14);
    assert!(rel(pore.volumetric_stiffness(0.4).unwrap(), 0.9 * m) < 1e-15);
    // alpha below n with compressible grains is unphysical.
    assert!(matches!(
        pore.update(1e-5, 0.95),
        Err(BiotError::InvalidBiotCoefficient { .. })
    ));
}

#[test]
fn skempton_b_is_classical_formula() {
    // B = 1 / (1 + n K_d / K_f) for alpha = 1, incompressible grains.
    let (kd, kf, n) = (1.0e8, 2.2e9, 0.44);
    let b = skempton_b(kd, kf, n, 1.0, None).unwrap();
    assert!(rel(b, 1.0 / (1.0 + n * kd / kf)) < 1e-15);
    assert!(
        b > 0.95 && b < 1.0,
        "saturated sand has B close to 1, got {b}"
    );
    // The paper's 8e8 Pa gives a lower B.
    assert!(skempton_b(kd, 8e8, n, 1.0, None).unwrap() < b);
}

#[test]
fn porosity_after_strain_conserves_grain_volume() {
    let n0 = 0.441;
    for &eps in &[-0.1, -1e-3, 0.0, 1e-3, 0.05, 0.2] {
        let n = porosity_after_volumetric_strain(n0, eps).unwrap();
        // Grain volume (1 - n) V is constant: (1 - n)(1 - eps) = 1 - n0.
        assert!(rel((1.0 - n) * (1.0 - eps), 1.0 - n0) < 1e-14, "eps={eps}");
        assert_eq!(eps > 0.0, n < n0);
    }
    assert!(matches!(
        porosity_after_volumetric_strain(n0, 0.5),
        Err(BiotError::InvalidPorosity { .. })
    ));
    assert!(matches!(
        porosity_after_volumetric_strain(n0, 1.0),
        Err(BiotError::StrainTooLarge { .. })
    ));
    assert!(porosity_after_volumetric_strain(n0, f64::NAN).is_err());
}

#[test]
fn cavitation_is_refused_and_leaves_state_unchanged() {
    // Pure water, no back pressure: absolute pressure starts at 101325 Pa.
    let mut pore = constant(2.2e9);
    pore.update(-1e-5, 0.4).unwrap(); // u = -55 kPa, still above 0 absolute
    let before = pore.clone();
    let err = pore.update(-1e-5, 0.4).unwrap_err();
    match err {
        BiotError::Cavitation {
            absolute_pressure,
            limit,
            ..
        } => {
            assert!(absolute_pressure <= limit);
            assert_eq!(limit, 0.0);
        }
        other => panic!("expected cavitation, got {other:?}"),
    }
    assert_eq!(pore, before, "a refused update must not change the state");
    // Same for the pressure-dependent law with a vapour-pressure limit on pure water.
    let config = PorePressureConfig {
        min_absolute_pressure: 2.3e3,
        ..Default::default()
    };
    let water = QuasiSaturated::new(QuasiSaturatedConfig {
        saturation: 1.0,
        ..Default::default()
    })
    .unwrap();
    let mut pore = PorePressure::new(config, water).unwrap();
    let before = pore.clone();
    assert!(matches!(
        pore.update(-1e-4, 0.4),
        Err(BiotError::Cavitation { .. })
    ));
    assert_eq!(pore, before);
}

#[test]
fn bubbles_prevent_negative_absolute_pressure_under_any_dilation() {
    // With free air the exact update lets the bubbles expand (Boyle) instead of
    // cavitating: a huge dilation brings p close to, never below, zero.
    let mut pore = bubbly(0.99, 0.0, 0.0);
    pore.update(-0.2, 0.44).unwrap();
    let p = pore.absolute_pressure();
    assert!(p > 0.0 && p < 101_325.0 * 0.1, "p = {p}");
    // Explicit Euler with the frozen tangent would have gone negative:
    let k0 = 1.0 / (0.99 / 2.2e9 + 0.01 / 101_325.0);
    assert!(101_325.0 - k0 / 0.44 * 0.2 < 0.0);
}

#[test]
fn quasi_saturated_increment_matches_second_order_expansion() {
    use undrained_biot::FluidModulus;
    // dp/dzeta = K_f(p) with zeta = alpha d(eps_v)/n, so
    // dp = K zeta + K K' zeta^2 / 2 + O(zeta^3), K' = dK_f/dp.
    let pore = bubbly(0.98, 0.0, 200e3);
    let n = 0.44;
    let p0 = pore.absolute_pressure();
    let law = pore.fluid();
    let k = law.bulk_modulus(p0).unwrap();
    let h = 10.0;
    let dk = (law.bulk_modulus(p0 + h).unwrap() - law.bulk_modulus(p0 - h).unwrap()) / (2.0 * h);
    for &d in &[1e-9, -1e-9, 1e-7, -1e-7] {
        let mut p = pore.clone();
        let du = p.update(d, n).unwrap();
        let z = d / n;
        let first = k * z;
        let second = first + 0.5 * k * dk * z * z;
        assert!(
            rel(du, first) < 3e-5 * (d.abs() / 1e-7),
            "first order, d={d}"
        );
        assert!(rel(du, second) < 1e-9, "d={d}: {du} vs {second}");
    }
}

#[test]
fn invalid_inputs_return_errors_naming_the_value() {
    let mut pore = constant(8e8);
    for &n in &[0.0, 1.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
        let e = pore.update(1e-6, n).unwrap_err();
        assert!(matches!(e, BiotError::InvalidPorosity { .. }), "n={n}");
        assert!(e.to_string().contains(&format!("{n}")), "{e}");
    }
    for &d in &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            pore.update(d, 0.4),
            Err(BiotError::NonFiniteStrain { .. })
        ));
    }
    assert_eq!(pore.excess_pressure(), 0.0, "failed updates change nothing");
    for &k in &[0.0, -1e9, f64::NAN, f64::INFINITY] {
        let e = ConstantModulus::new(k).unwrap_err();
        assert!(matches!(e, BiotError::InvalidBulkModulus { .. }));
        assert!(e.to_string().contains(&format!("{k}")));
    }
    for &s in &[0.0, -0.5, 1.0001, f64::NAN, 98.0] {
        let e = QuasiSaturated::new(QuasiSaturatedConfig {
            saturation: s,
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(e, BiotError::InvalidSaturation { .. }), "S={s}");
    }
    for &h in &[-0.01, 1.0, f64::NAN] {
        assert!(matches!(
            QuasiSaturated::new(QuasiSaturatedConfig {
                henry_coefficient: h,
                ..Default::default()
            }),
            Err(BiotError::InvalidHenryCoefficient { .. })
        ));
    }
    assert!(matches!(
        QuasiSaturated::new(QuasiSaturatedConfig {
            water_bulk_modulus: -2.2e9,
            ..Default::default()
        }),
        Err(BiotError::InvalidBulkModulus { .. })
    ));
    assert!(QuasiSaturated::new(QuasiSaturatedConfig {
        reference_pressure: 0.0,
        ..Default::default()
    })
    .is_err());
    let bad_configs = [
        PorePressureConfig {
            alpha_biot: 0.0,
            ..Default::default()
        },
        PorePressureConfig {
            alpha_biot: 1.1,
            ..Default::default()
        },
        PorePressureConfig {
            grain_bulk_modulus: Some(-1.0),
            ..Default::default()
        },
        PorePressureConfig {
            atmospheric_pressure: 0.0,
            ..Default::default()
        },
        PorePressureConfig {
            back_pressure: f64::NAN,
            ..Default::default()
        },
        PorePressureConfig {
            back_pressure: -101_325.0,
            ..Default::default()
        },
        PorePressureConfig {
            min_absolute_pressure: -1.0,
            ..Default::default()
        },
    ];
    for c in bad_configs {
        assert!(
            PorePressure::new(c, ConstantModulus::water()).is_err(),
            "{c:?} must be rejected"
        );
    }
}

#[test]
fn config_and_laws_round_trip_through_json_and_validate() {
    let json = r#"{"alpha_biot": 1.0, "back_pressure": 200000.0}"#;
    let c: PorePressureConfig = serde_json::from_str(json).unwrap();
    assert_eq!(c.back_pressure, 200e3);
    assert_eq!(c.atmospheric_pressure, 101_325.0);
    assert!(serde_json::from_str::<PorePressureConfig>(r#"{"alpha": 1.0}"#).is_err());

    let law: FluidModel =
        serde_json::from_str(r#"{"law": "constant", "bulk_modulus": 8e8}"#).unwrap();
    assert_eq!(
        law,
        FluidModel::Constant(ConstantModulus::new(8e8).unwrap())
    );
    let law: FluidModel =
        serde_json::from_str(r#"{"law": "quasi_saturated", "saturation": 0.97}"#).unwrap();
    match law {
        FluidModel::QuasiSaturated(q) => assert_eq!(q.config().saturation, 0.97),
        other => panic!("{other:?}"),
    }
    // Validation runs on deserialisation.
    assert!(
        serde_json::from_str::<FluidModel>(r#"{"law": "constant", "bulk_modulus": -1}"#).is_err()
    );
    assert!(
        serde_json::from_str::<FluidModel>(r#"{"law": "quasi_saturated", "saturation": 1.5}"#)
            .is_err()
    );
    let round: FluidModel = serde_json::from_str(&serde_json::to_string(&law).unwrap()).unwrap();
    assert_eq!(round, law);
}

#[test]
fn checkpoint_resume_continues_bitwise() {
    let law: FluidModel = QuasiSaturated::new(QuasiSaturatedConfig {
        saturation: 0.985,
        henry_coefficient: 0.02,
        ..Default::default()
    })
    .unwrap()
    .into();
    let config = PorePressureConfig {
        back_pressure: 100e3,
        ..Default::default()
    };
    let steps: Vec<f64> = (0..400)
        .map(|i| 3e-6 * ((i as f64) * 0.37).sin() + 5e-7)
        .collect();
    let mut straight = PorePressure::new(config, law).unwrap();
    for &d in &steps {
        straight.update(d, 0.44).unwrap();
    }
    let mut first = PorePressure::new(config, law).unwrap();
    for &d in &steps[..150] {
        first.update(d, 0.44).unwrap();
    }
    let saved = serde_json::to_string(&first).unwrap();
    let mut resumed: PorePressure = serde_json::from_str(&saved).unwrap();
    assert_eq!(resumed, first);
    for &d in &steps[150..] {
        resumed.update(d, 0.44).unwrap();
    }
    assert_eq!(
        resumed.excess_pressure().to_bits(),
        straight.excess_pressure().to_bits()
    );
    // A checkpoint whose state violates the cavitation limit is rejected.
    let bad = saved.replace(
        &format!("\"excess_pressure\":{}", first.excess_pressure()),
        "\"excess_pressure\":-1e9",
    );
    assert_ne!(bad, saved);
    assert!(serde_json::from_str::<PorePressure>(&bad).is_err());
}

#[test]
fn pressure_dependent_update_needs_few_law_evaluations() {
    use std::cell::Cell;
    use undrained_biot::{FluidModulus, Result};
    /// Counts calls of the wrapped law.
    struct Counting<'a>(QuasiSaturated, &'a Cell<usize>);
    impl FluidModulus for Counting<'_> {
        fn bulk_modulus(&self, p: f64) -> Result<f64> {
            self.1.set(self.1.get() + 1);
            self.0.bulk_modulus(p)
        }
        fn compression(&self, p: f64, dp: f64) -> Result<f64> {
            self.1.set(self.1.get() + 1);
            self.0.compression(p, dp)
        }
    }
    let calls = Cell::new(0);
    let law = QuasiSaturated::new(QuasiSaturatedConfig {
        saturation: 0.99,
        henry_coefficient: 0.02,
        ..Default::default()
    })
    .unwrap();
    let mut pore = PorePressure::new(PorePressureConfig::default(), Counting(law, &calls)).unwrap();
    let (mut worst, mut total, mut crossed) = (0, 0, false);
    let pd = law.dissolution_pressure();
    for i in 0..2000 {
        let d = 5e-6 * (((i as f64) * 0.05).sin() + 0.6);
        let below = pore.absolute_pressure() < pd;
        calls.set(0);
        pore.update(d, 0.44).unwrap();
        crossed |= below != (pore.absolute_pressure() < pd);
        worst = worst.max(calls.get());
        total += calls.get();
    }
    // The run crosses the dissolution pressure, where the tangent has a kink.
    assert!(crossed, "the path must cross p_d = {pd}");
    let mean = total as f64 / 2000.0;
    assert!(mean <= 8.0, "mean {mean} law evaluations per update");
    assert!(worst <= 10, "worst {worst} law evaluations per update");
}

#[test]
fn update_to_accumulated_strain_matches_incremental_updates() {
    let mut by_increment = bubbly(0.98, 0.0, 100e3);
    let mut by_total = by_increment.clone();
    let mut eps = 0.0;
    for i in 0..500 {
        let d = 2e-6 * ((i as f64) * 0.1).cos();
        by_increment.update(d, 0.42).unwrap();
        eps += d;
        by_total.update_to_strain(eps, 0.42).unwrap();
        assert_eq!(by_total.volumetric_strain(), eps);
    }
    let (a, b) = (by_increment.excess_pressure(), by_total.excess_pressure());
    assert!((a - b).abs() < 1e-9 * a.abs().max(1.0), "{a} vs {b}");
    assert!(by_total.update_to_strain(f64::NAN, 0.42).is_err());
}
