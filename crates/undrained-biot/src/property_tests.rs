//! Property tests of the pore-pressure update (proptest). A unit-test module so that it
//! can use the `strategies` module, which is compiled for `cfg(test)` or the `proptest`
//! feature only.

use crate::strategies::{constant_modulus, porosity, quasi_saturated, strain_increments};
use crate::{BiotError, FluidModel, PorePressure, PorePressureConfig};
use proptest::prelude::*;

fn config_for(law: &FluidModel) -> PorePressureConfig {
    // Start the quasi-saturated laws at their own reference pressure.
    match law {
        FluidModel::QuasiSaturated(q) => PorePressureConfig {
            back_pressure: q.config().reference_pressure - 101_325.0,
            ..Default::default()
        },
        FluidModel::Constant(_) => PorePressureConfig {
            back_pressure: 1e8,
            ..Default::default()
        },
    }
}

fn any_law() -> impl Strategy<Value = FluidModel> {
    prop_oneof![
        constant_modulus().prop_map(FluidModel::from),
        quasi_saturated().prop_map(FluidModel::from),
    ]
}

/// Splits `total` into positive fractions `w / sum(w)`.
fn split(total: f64, weights: &[f64]) -> Vec<f64> {
    let sum: f64 = weights.iter().sum();
    weights.iter().map(|w| total * w / sum).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn constant_law_u_is_independent_of_how_the_strain_is_split(
        law in constant_modulus(),
        n in porosity(),
        total in -1e-3f64..1e-3,
        weights in proptest::collection::vec(0.01f64..1.0, 1..50),
    ) {
        let config = PorePressureConfig { back_pressure: 1e8, ..Default::default() };
        let mut one = PorePressure::new(config, law).unwrap();
        one.update(total, n).unwrap();
        let mut many = PorePressure::new(config, law).unwrap();
        for d in split(total, &weights) {
            many.update(d, n).unwrap();
        }
        let (a, b) = (one.excess_pressure(), many.excess_pressure());
        prop_assert!((a - b).abs() <= 1e-13 * weights.len() as f64 * a.abs() + 1e-300,
            "{a} vs {b}");
    }

    #[test]
    fn quasi_saturated_u_is_independent_of_how_the_strain_is_split(
        law in quasi_saturated(),
        n in porosity(),
        total in -3e-3f64..3e-3,
        weights in proptest::collection::vec(0.01f64..1.0, 1..50),
    ) {
        let law = FluidModel::from(law);
        let config = config_for(&law);
        let mut one = PorePressure::new(config, law).unwrap();
        let r1 = one.update(total, n);
        let mut many = PorePressure::new(config, law).unwrap();
        let mut r2 = Ok(0.0);
        for d in split(total, &weights) {
            r2 = many.update(d, n);
            if r2.is_err() { break; }
        }
        // A monotone path cavitates in pieces exactly when it does in one step.
        prop_assert_eq!(r1.is_ok(), r2.is_ok(), "{:?} vs {:?}", r1, r2);
        if r1.is_ok() {
            let (a, b) = (one.absolute_pressure(), many.absolute_pressure());
            prop_assert!((a - b).abs() <= 1e-12 * weights.len() as f64 * a, "{} vs {}", a, b);
        }
    }

    #[test]
    fn du_is_monotonic_in_d_eps_v_and_has_its_sign(
        law in any_law(),
        n in porosity(),
        history in strain_increments(0..20),
        d1 in -1e-3f64..1e-3,
        d2 in -1e-3f64..1e-3,
    ) {
        let mut pore = PorePressure::new(config_for(&law), law).unwrap();
        for d in history {
            if pore.update(d, n).is_err() { return Ok(()); }
        }
        let (lo, hi) = if d1 <= d2 { (d1, d2) } else { (d2, d1) };
        let (mut a, mut b) = (pore.clone(), pore.clone());
        if let (Ok(du_lo), Ok(du_hi)) = (a.update(lo, n), b.update(hi, n)) {
            prop_assert!(du_lo <= du_hi, "d={lo} -> {du_lo}, d={hi} -> {du_hi}");
            prop_assert!(a.excess_pressure() <= b.excess_pressure());
            prop_assert_eq!(du_lo > 0.0, lo > 0.0);
            prop_assert_eq!(du_hi < 0.0, hi < 0.0);
        }
    }

    #[test]
    fn update_never_yields_nan_and_only_fails_by_cavitation(
        law in any_law(),
        n in porosity(),
        steps in proptest::collection::vec(-2e-3f64..2e-3, 1..100),
    ) {
        let mut pore = PorePressure::new(config_for(&law), law).unwrap();
        for d in steps {
            let before = pore.clone();
            match pore.update(d, n) {
                Ok(du) => {
                    prop_assert!(du.is_finite());
                    prop_assert!(pore.excess_pressure().is_finite());
                    prop_assert!(pore.absolute_pressure() > 0.0);
                    prop_assert!(pore.tangent_fluid_modulus().unwrap() > 0.0);
                }
                Err(BiotError::Cavitation { .. }) => prop_assert_eq!(&pore, &before),
                Err(other) => prop_assert!(false, "unexpected error {:?}", other),
            }
        }
    }
}
