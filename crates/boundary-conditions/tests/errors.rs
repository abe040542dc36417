//! Bad input returns an error naming the bad value (no panic, no silent clamp).

use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::*;
use dem_core::{Domain, RollingResistanceLinear, Vec3, World, WorldConfig};

type Law = RollingResistanceLinear;

fn small_world(periodic: bool) -> (World<Law>, CloudSpec) {
    let spec = CloudSpec::for_solid_fraction(40, 2e-3, 3e-3, 0.15, 1.0, 3, periodic);
    let p = testing::random_cloud(&spec).unwrap();
    let d = if periodic {
        testing::periodic_domain(&spec).unwrap()
    } else {
        Domain::Open
    };
    (
        World::new(p, d, Law::default(), WorldConfig::default()).unwrap(),
        spec,
    )
}

fn rigid() -> (World<Law>, RigidBox<Law>) {
    let (w, spec) = small_world(false);
    let b = RigidBox::new(&w, RigidBoxConfig::new(spec.lo, spec.hi)).unwrap();
    (w, b)
}

#[test]
fn negative_or_nan_stress_targets_are_rejected_with_their_value() {
    let (_, mut b) = rigid();
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        match b.set_lateral_control(LateralControl::Stress { target: bad }) {
            Err(BoundaryError::InvalidStressTarget { value, .. }) => {
                assert!(value.is_nan() && bad.is_nan() || value == bad)
            }
            other => panic!("expected InvalidStressTarget, got {other:?}"),
        }
        assert!(matches!(
            b.set_axial_control(AxialControl::Stress { target: bad }),
            Err(BoundaryError::InvalidStressTarget { .. })
        ));
        assert!(b.set_isotropic_target(bad).is_err());
    }
    // The control in force is unchanged by a rejected one.
    assert_eq!(b.lateral_control(), LateralControl::Fixed);
}

#[test]
fn zero_size_or_inverted_box_is_rejected() {
    let (w, spec) = small_world(false);
    let mut hi = spec.hi;
    hi.y = spec.lo.y;
    match RigidBox::new(&w, RigidBoxConfig::new(spec.lo, hi)) {
        Err(BoundaryError::ZeroSize { axis: 1, value }) => assert_eq!(value, 0.0),
        other => panic!("expected ZeroSize, got {:?}", other.err()),
    }
    let mut lo = spec.lo;
    lo.z = spec.hi.z + 1e-3;
    assert!(matches!(
        RigidBox::new(&w, RigidBoxConfig::new(lo, spec.hi)),
        Err(BoundaryError::ZeroSize { axis: 2, .. })
    ));
    // A box that does not contain the grains.
    let small = RigidBoxConfig::new(spec.lo, spec.lo + (spec.hi - spec.lo) * 0.5);
    assert!(matches!(
        RigidBox::new(&w, small),
        Err(BoundaryError::ParticleOutside { .. })
    ));
}

#[test]
fn axial_rate_above_the_quasi_static_cap_is_rejected_unless_forced() {
    let (_, mut b) = rigid();
    b.set_lateral_control(LateralControl::Stress { target: 100e3 })
        .unwrap();
    // d_mean = 5 mm, rho = 2650, p' = 100 kPa: I = rate * 5e-3 * 0.1628; the cap 1e-4
    // allows about 0.12 1/s.
    match b.set_axial_control(AxialControl::StrainRate {
        rate: 1.0,
        allow_dynamic: false,
    }) {
        Err(BoundaryError::RateAboveQuasiStaticCap {
            rate,
            inertia_number,
            cap,
            ..
        }) => {
            assert_eq!(rate, 1.0);
            assert_eq!(cap, 1e-4);
            assert!(
                inertia_number > 7e-4 && inertia_number < 9e-4,
                "{inertia_number}"
            );
        }
        other => panic!("expected RateAboveQuasiStaticCap, got {other:?}"),
    }
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.05,
        allow_dynamic: false,
    })
    .unwrap();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 1.0,
        allow_dynamic: true,
    })
    .unwrap();
    // Without a confinement the inertia number is undefined.
    b.set_lateral_control(LateralControl::Fixed).unwrap();
    assert!(matches!(
        b.set_axial_control(AxialControl::StrainRate {
            rate: 0.01,
            allow_dynamic: false
        }),
        Err(BoundaryError::NoConfinement { .. })
    ));
    // Even forced, the platen speed cap (0.5 m/s) holds: rate x H0 above it is an error.
    assert!(matches!(
        b.set_axial_control(AxialControl::StrainRate {
            rate: 1e4,
            allow_dynamic: true
        }),
        Err(BoundaryError::PlatenSpeedAboveCap { .. })
    ));
    assert!(b
        .set_axial_control(AxialControl::StrainRate {
            rate: f64::NAN,
            allow_dynamic: true
        })
        .is_err());
}

#[test]
fn periodic_boundary_rejects_open_domain_and_rigid_box_rejects_periodic() {
    let (open, _) = small_world(false);
    assert!(matches!(
        PeriodicBoundary::new(&open, PeriodicConfig::default()),
        Err(BoundaryError::DomainMismatch(_))
    ));
    let (per, spec) = small_world(true);
    assert!(matches!(
        RigidBox::new(&per, RigidBoxConfig::new(spec.lo, spec.hi)),
        Err(BoundaryError::DomainMismatch(_))
    ));
    let cfg = PeriodicConfig {
        affine_interval: 0,
        ..Default::default()
    };
    assert!(PeriodicBoundary::new(&per, cfg).is_err());
}

#[test]
fn bad_servo_and_friction_settings_are_rejected() {
    let (w, spec) = small_world(false);
    for alpha in [0.0, 1.0, -0.1, f64::NAN] {
        let mut cfg = RigidBoxConfig::new(spec.lo, spec.hi);
        cfg.servo.alpha = alpha;
        match RigidBox::new(&w, cfg) {
            Err(BoundaryError::InvalidParameter { name, .. }) => assert_eq!(name, "alpha"),
            other => panic!("alpha {alpha}: {:?}", other.err()),
        }
    }
    let mut cfg = RigidBoxConfig::new(spec.lo, spec.hi);
    cfg.platen_friction = -0.2;
    assert!(RigidBox::new(&w, cfg).is_err());
    let mut cfg = RigidBoxConfig::new(spec.lo, spec.hi);
    cfg.servo.max_platen_speed = 0.0;
    assert!(RigidBox::new(&w, cfg).is_err());
}

#[test]
fn a_time_step_above_the_wall_limit_is_an_error_under_check_lowered_under_auto_and_kept_when_forced(
) {
    // One sphere touching the bottom platen. With mu_r = 0 the wall (K = E pi r, half the
    // stiffness of a same-size pair) raises both the translational and the rotational
    // stiffness by 1.5x over dem-core's one assumed contact, so the limit drops by sqrt(1.5).
    let r = 3e-3;
    let p =
        dem_core::Particles::new(vec![Vec3::new(0.01, 0.01, 0.999 * r)], vec![r], 2650.0).unwrap();
    let law = Law {
        mu_r: 0.0,
        ..Default::default()
    };
    let mut w = World::new(p, Domain::Open, law, WorldConfig::default()).unwrap();
    let (lo, hi) = (Vec3::zeros(), Vec3::new(0.02, 0.02, 0.02));
    let mut cfg = RigidBoxConfig::new(lo, hi);
    cfg.time_step = TimeStepPolicy::Check;
    let mut b = RigidBox::new(&w, cfg).unwrap();
    let limit = b.stable_time_step(&w);
    let ratio = limit / w.stable_time_step();
    assert!(
        (ratio - 1.5f64.sqrt().recip()).abs() < 1e-12,
        "ratio {ratio}"
    );
    w.set_time_step(limit * 1.01).unwrap();
    match b.step(&mut w) {
        Err(BoundaryError::UnstableTimeStep {
            requested,
            limit: l,
        }) => {
            assert!(requested > l);
            assert!((l - limit).abs() < 1e-12 * limit);
        }
        other => panic!("expected UnstableTimeStep, got {other:?}"),
    }
    // Under the Auto policy the same step is lowered to the limit instead.
    let mut b2 = RigidBox::new(&w, RigidBoxConfig::new(lo, hi)).unwrap();
    b2.step(&mut w).unwrap();
    assert!((w.time_step() - limit).abs() < 1e-12 * limit);
    // A forced step is the caller's word: kept by both policies, step after step.
    let forced = limit * 1.01;
    w.force_time_step(forced).unwrap();
    b.step(&mut w).unwrap();
    b2.step(&mut w).unwrap();
    assert_eq!(w.time_step(), forced);
    assert!(w.time_step_is_forced());
}

#[test]
fn compaction_with_zero_target_or_zero_budget_is_an_error() {
    let (mut w, mut b) = rigid();
    let mut cfg = CompactionConfig::new(0.0);
    assert!(matches!(
        compact_isotropic(&mut b, &mut w, &cfg),
        Err(BoundaryError::InvalidStressTarget { .. })
    ));
    cfg = CompactionConfig::new(100e3);
    cfg.max_steps = 100;
    match compact_isotropic(&mut b, &mut w, &cfg) {
        Err(BoundaryError::NotConverged { steps, target, .. }) => {
            assert_eq!(steps, 100);
            assert_eq!(target, 100e3);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    for bad in [0.0, -1e-4, f64::NAN] {
        cfg = CompactionConfig::new(100e3);
        cfg.volume_tolerance = Some(bad);
        assert!(matches!(
            compact_isotropic(&mut b, &mut w, &cfg),
            Err(BoundaryError::InvalidParameter {
                name: "volume_tolerance",
                ..
            })
        ));
    }
    // A volume criterion no moving sample can meet keeps the compaction going; the error
    // reports the last volume change.
    cfg = CompactionConfig::new(100e3);
    cfg.volume_tolerance = Some(1e-300);
    cfg.max_steps = 300;
    match compact_isotropic(&mut b, &mut w, &cfg) {
        Err(BoundaryError::NotConverged { volume_change, .. }) => {
            assert!(volume_change > 1e-300, "{volume_change}")
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}
