//! The one-pass preparation (issue 15 item 4) and the early stop of the regula-falsi
//! search, on small samples (a few hundred spheres at 100 kPa).

use boundary_conditions::BoundaryKind;
use triaxial::*;

const P0: f64 = 100e3;

fn spec(kind: BoundaryKind, n: usize) -> SampleSpec {
    let shape = SpecimenShape::Box {
        width_x: 0.04,
        width_y: 0.04,
        height: 0.06,
    };
    let mut s = SampleSpec::new(kind, shape, n, P0);
    s.shear_law = s.shear_law.with_friction(0.5);
    s.shear_law = s.shear_law.with_rolling_friction(0.0);
    s.seed = 3;
    // The interior void ratio, as drained_compare measures it: in a box of a few hundred
    // grains the loose layer along the walls makes the box volume's void ratio hardly
    // depend on the friction.
    s.porosity_measure = PorosityMeasure::MeasurementSphere;
    s
}

fn one_pass(s: &SampleSpec, target: f64) -> (PreparedSample, VoidRatioSearch) {
    let cfg = OnePassConfig::new(target, 0.01, 0.05, 0.5);
    prepare_one_pass_reporting(s, &cfg, |t| eprintln!("  level {t:?}")).unwrap()
}

#[test]
#[ignore = "slow: a one-pass preparation to a tight target"]
fn one_pass_reaches_the_target_within_the_tolerance_with_the_friction_lowered() {
    for (kind, target) in [(BoundaryKind::RigidBox, 0.68)] {
        let sp = spec(kind, 300);
        let mut seen = Vec::new();
        let (s, search) =
            prepare_one_pass_reporting(&sp, &OnePassConfig::new(target, 0.01, 0.05, 0.5), |t| {
                eprintln!("  level {t:?}");
                seen.push(*t)
            })
            .unwrap();
        println!("{kind:?}: {search:?}\n{:?}", s.report);
        assert!(search.converged, "{search:?}");
        assert!(
            (s.report.void_ratio - target).abs() <= 0.01,
            "{:?}",
            s.report
        );
        assert_eq!(search.reached, s.report.void_ratio);
        // Every level is reported as it ends, the friction stays in [mu_min, mu_start],
        // and the sample records the last one.
        assert_eq!(seen, search.trials);
        assert!(
            search.trials.len() >= 2,
            "the start friction alone: {search:?}"
        );
        assert_eq!(search.trials[0].friction, 0.5);
        assert!(search
            .trials
            .iter()
            .all(|t| t.friction >= 0.05 && t.friction <= 0.5));
        assert_eq!(s.spec.preparation_friction, search.friction);
        assert!(search.friction < 0.5);
        // Consolidated with the shearing law, as prepare() leaves a sample.
        assert_eq!(s.world.law(), &sp.shear_law);
        for v in s.report.stresses {
            assert!(((v - P0) / P0).abs() < 0.01, "{v} Pa");
        }
        assert!(s.report.unbalanced < 0.01);
    }
}

#[test]
#[ignore = "slow: three one-pass preparations"]
fn one_pass_stops_at_the_first_level_that_is_within_the_tolerance() {
    // Target: the void ratio the start friction gives from the cloud.
    let sp = spec(BoundaryKind::RigidBox, 300);
    let (first, _) = one_pass(&sp, 5.0);
    let target = first.report.void_ratio;
    let (s, search) = one_pass(&sp, target);
    println!("{search:?}");
    assert!(search.converged);
    assert!((s.report.void_ratio - target).abs() <= 0.01);
    // Every level before the last was outside the band (left early above it, settled
    // above it, or overshot below it); the last one is inside and ends the pass.
    let (last, before) = search.trials.split_last().unwrap();
    assert!((last.void_ratio - target).abs() <= 0.01, "{search:?}");
    assert!(
        before.iter().all(|t| (t.void_ratio - target).abs() > 0.01),
        "{search:?}"
    );
}

#[test]
#[ignore = "slow: two one-pass preparations"]
fn one_pass_is_bitwise_reproducible_with_one_or_two_threads() {
    let sp = spec(BoundaryKind::RigidBox, 200);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| one_pass(&sp, 0.68))
    };
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert_eq!(sa, sb);
    assert_eq!(a.report, b.report);
    assert_eq!(a.world.particles(), b.world.particles());
    assert_eq!(
        serde_json::to_string(&a.boundary).unwrap(),
        serde_json::to_string(&b.boundary).unwrap()
    );
}

#[test]
fn one_pass_out_of_reach_gives_the_closest_sample_and_bad_settings_are_errors() {
    let sp = spec(BoundaryKind::RigidBox, 60);
    // Looser than the start friction gives: the sample of the start friction.
    let (s, search) = one_pass(&sp, 5.0);
    assert!(!search.converged);
    assert_eq!(search.trials.len(), 1);
    assert!(s.report.void_ratio < 5.0 && s.report.void_ratio > 0.3);
    // Denser than the lowest friction gives: down to mu_min, not converged.
    let (s, search) = one_pass(&sp, 0.05);
    assert!(!search.converged, "{search:?}");
    assert_eq!(search.friction, 0.05);
    assert!(s.report.void_ratio > 0.3);
    for bad in [
        OnePassConfig::new(f64::NAN, 0.01, 0.05, 0.5),
        OnePassConfig::new(0.7, 0.0, 0.05, 0.5),
        OnePassConfig::new(0.7, 0.01, 0.6, 0.6),
        OnePassConfig::new(0.7, 0.01, -0.1, 0.6),
        OnePassConfig {
            check_interval: 0,
            ..OnePassConfig::new(0.7, 0.01, 0.05, 0.5)
        },
    ] {
        match prepare_one_pass(&sp, &bad) {
            Err(TriaxialError::InvalidParameter { .. }) => {}
            other => panic!("{bad:?}: {:?}", other.map(|x| x.1)),
        }
    }
    // A step budget too small is the named error, not a panic.
    let mut tiny = sp.clone();
    tiny.max_steps = 2000;
    match prepare_one_pass(&tiny, &OnePassConfig::new(0.7, 0.01, 0.05, 0.5)) {
        Err(TriaxialError::PreparationBudget { steps, .. }) => assert!(steps >= 2000),
        other => panic!("{:?}", other.map(|x| x.1)),
    }
}

#[test]
fn regula_falsi_stops_when_the_first_bracket_end_meets_the_target() {
    // The known bug: the first trial met the target yet the search ran on.
    let sp = spec(BoundaryKind::RigidBox, 60);
    let mut lo = sp.clone();
    lo.preparation_friction = 0.2;
    let e = prepare(&lo).unwrap().report.void_ratio;
    let (s, search) =
        prepare_to_void_ratio(&sp, &VoidRatioTarget::new(e, 0.01, 0.2, 0.4, 4)).unwrap();
    assert!(search.converged);
    assert_eq!(search.trials.len(), 1, "{search:?}");
    assert_eq!(s.report.void_ratio, e);
}
