//! proptest strategies other crates' tests can reuse: cloud specs (random packings) and
//! boundary controls. Enabled by the `proptest` feature.

use crate::control::{AxialControl, LateralControl};
use crate::testing::CloudSpec;
use proptest::prelude::*;

/// Cloud specs of `2..max_n` spheres, radii 1–3 mm with a size ratio up to 2, expected
/// solid fraction 0.02–0.15 (always placeable), aspect 0.8–1.6, open or periodic.
pub fn cloud_spec(max_n: usize) -> impl Strategy<Value = CloudSpec> {
    (
        2..max_n.max(3),
        1e-3..3e-3f64,
        1.0..2.0f64,
        0.02..0.15f64,
        0.8..1.6f64,
        any::<u64>(),
        any::<bool>(),
    )
        .prop_map(|(n, r_min, ratio, phi, aspect, seed, periodic)| {
            CloudSpec::for_solid_fraction(n, r_min, r_min * ratio, phi, aspect, seed, periodic)
        })
}

/// Valid lateral controls (stress targets 0–1 MPa).
pub fn lateral_control() -> impl Strategy<Value = LateralControl> {
    prop_oneof![
        (0.0..1e6f64).prop_map(|target| LateralControl::Stress { target }),
        Just(LateralControl::ConstantVolume),
        Just(LateralControl::Fixed),
    ]
}

/// Valid axial controls: stress targets 0–1 MPa, or dynamic-allowed strain rates within
/// ±`max_rate` \[1/s\].
pub fn axial_control(max_rate: f64) -> impl Strategy<Value = AxialControl> {
    prop_oneof![
        (0.0..1e6f64).prop_map(|target| AxialControl::Stress { target }),
        (-max_rate..max_rate).prop_map(|rate| AxialControl::StrainRate {
            rate,
            allow_dynamic: true
        }),
        Just(AxialControl::Fixed),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::servo_speed;
    use crate::testing::random_cloud;
    use crate::{Boundary, RigidBox, RigidBoxConfig};
    use dem_core::{Domain, Particles, RollingResistanceLinear, Vec3, World, WorldConfig};

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Random clouds are contact-free, inside their region, and the same for a seed.
        #[test]
        fn random_cloud_is_contact_free_inside_and_reproducible(spec in cloud_spec(60)) {
            let p = random_cloud(&spec).unwrap();
            prop_assert_eq!(p.len(), spec.n);
            let size = spec.hi - spec.lo;
            for i in 0..p.len() {
                let (x, r) = (p.position[i], p.radius[i]);
                prop_assert!(r >= spec.r_min && r <= spec.r_max);
                for a in 0..3 {
                    let m = if spec.periodic { 0.0 } else { r };
                    prop_assert!(x[a] >= spec.lo[a] + m && x[a] <= spec.hi[a] - m);
                }
                for j in 0..i {
                    let mut d = x - p.position[j];
                    if spec.periodic {
                        for a in 0..3 {
                            d[a] -= size[a] * (d[a] / size[a]).round();
                        }
                    }
                    prop_assert!(d.norm() > r + p.radius[j]);
                }
            }
            let q = random_cloud(&spec).unwrap();
            prop_assert_eq!(p.position, q.position);
        }

        /// The servo never exceeds its cap, always moves towards the target, and when not
        /// saturated removes exactly the fraction alpha of the error against the stiffness.
        #[test]
        fn servo_speed_is_capped_signed_and_relaxes_by_alpha(
            measured in 0.0..1e6f64, target in 0.0..1e6f64, area in 1e-4..1e-1f64,
            k in 0.0..1e9f64, dt in 1e-8..1e-5f64, alpha in 0.01..0.99f64, cap in 1e-3..10.0f64,
        ) {
            let (v, sat) = servo_speed(measured, target, area, k, dt, alpha, cap);
            prop_assert!(v.abs() <= cap);
            let err = measured - target;
            prop_assert!(v * err >= 0.0);
            if !sat && k > 0.0 && err != 0.0 {
                let relieved = k * v * dt / area;
                prop_assert!((relieved - alpha * err).abs() <= 1e-9 * err.abs());
            }
        }

        /// Constant-volume mode keeps the box volume to round-off for any axial history.
        #[test]
        fn constant_volume_box_keeps_its_volume_for_any_axial_rates(
            rates in proptest::collection::vec(-5.0..5.0f64, 1..6),
        ) {
            let p = Particles::new(vec![Vec3::new(0.01, 0.01, 0.015)], vec![1e-3], 2650.0).unwrap();
            let law = RollingResistanceLinear::default();
            let mut w = World::new(p, Domain::Open, law, WorldConfig::default()).unwrap();
            let (lo, hi) = (Vec3::zeros(), Vec3::new(0.02, 0.02, 0.03));
            let mut b = RigidBox::new(&w, RigidBoxConfig::new(lo, hi)).unwrap();
            b.set_lateral_control(LateralControl::ConstantVolume).unwrap();
            let v0 = b.state().volume;
            for rate in rates {
                b.set_axial_control(AxialControl::StrainRate { rate, allow_dynamic: true }).unwrap();
                for _ in 0..50 {
                    b.step(&mut w).unwrap();
                }
                prop_assert!((b.state().volume / v0 - 1.0).abs() < 1e-12);
            }
        }
    }
}
