//! Preparation and protocol behaviour on small samples (a few hundred spheres at 100 kPa).

use boundary_conditions::BoundaryKind;
use std::sync::OnceLock;
use triaxial::*;
use undrained_biot::PorePressureConfig;

const P0: f64 = 100e3;

fn spec(kind: BoundaryKind, n: usize) -> SampleSpec {
    let shape = SpecimenShape::Box {
        width_x: 0.04,
        width_y: 0.04,
        height: 0.06,
    };
    let mut s = SampleSpec::new(kind, shape, n, P0);
    s.preparation_friction = 0.3;
    // No rolling resistance in these short tests (the paper's mu_r = 0.38 is the default).
    s.shear_law = s.shear_law.with_friction(0.5);
    s.shear_law = s.shear_law.with_rolling_friction(0.0);
    s.seed = 3;
    s
}

fn periodic() -> &'static PreparedSample {
    static S: OnceLock<PreparedSample> = OnceLock::new();
    S.get_or_init(|| prepare(&spec(BoundaryKind::PeriodicCell, 300)).expect("periodic sample"))
}

fn rigid() -> &'static PreparedSample {
    static S: OnceLock<PreparedSample> = OnceLock::new();
    S.get_or_init(|| prepare(&spec(BoundaryKind::RigidBox, 300)).expect("rigid sample"))
}

/// A rate whose inertia number at P0 is `i` for this sample.
fn rate_for(s: &PreparedSample, i: f64) -> f64 {
    let p = s.world.particles();
    let d = p.mean_diameter();
    i / (d * (2650.0f64 / P0).sqrt())
}

fn drained(s: &PreparedSample, eps: f64) -> MonotonicConfig {
    let mut c = MonotonicConfig::drained(P0, rate_for(s, 5e-4), eps);
    c.records.interval = 200;
    // Twice... five times the paper's cap, to keep the suite short: warn, do not stop.
    c.quasi_static.max_inertia_number = 1e-3;
    c
}

fn biot(kf: f64) -> Drainage {
    Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: kf },
        config: PorePressureConfig::default(),
        source: VolumeSource::Boundary,
    }
}

fn at(r: &TestResult, eps: f64) -> &Record {
    r.records
        .iter()
        .find(|x| x.eps_a >= eps)
        .expect("strain reached")
}

#[test]
fn consolidation_reaches_the_target_stress_within_1_percent_on_every_face() {
    for s in [periodic(), rigid()] {
        for v in s.report.stresses {
            assert!(((v - P0) / P0).abs() < 0.01, "{v} Pa vs {P0} Pa");
        }
        assert!(s.report.unbalanced < 0.01);
        assert!(
            s.report.void_ratio > 0.4 && s.report.void_ratio < 1.0,
            "{:?}",
            s.report
        );
        println!("{:?}", s.report);
    }
}

#[test]
fn same_seed_gives_the_same_sample_bitwise_and_another_seed_does_not() {
    let mut sp = spec(BoundaryKind::RigidBox, 60);
    let a = generate_cloud(&sp).unwrap();
    let b = generate_cloud(&sp).unwrap();
    assert_eq!(a, b);
    for i in 0..a.radii.len() {
        for j in 0..i {
            let d = a.positions[i] - a.positions[j];
            assert!(d.norm() > a.radii[i] + a.radii[j], "overlap {i} {j}");
        }
    }
    let pa = prepare(&sp).unwrap();
    let pb = prepare(&sp).unwrap();
    assert_eq!(pa.world.particles(), pb.world.particles());
    assert_eq!(pa.report, pb.report);
    sp.seed += 1;
    assert_ne!(generate_cloud(&sp).unwrap().positions, a.positions);
}

#[test]
fn measurement_sphere_counts_periodic_images_and_leaves_out_the_loose_wall_layer() {
    // Periodic cell: the image-aware measurement equals a brute-force one over the 27
    // replicas of every grain in an open space.
    let s = periodic();
    let sphere = specimen_measurement_sphere(&s.world, &s.boundary).unwrap();
    let cell = match s.world.domain() {
        dem_core::Domain::Periodic(c) => c.clone(),
        dem_core::Domain::Open => panic!("periodic sample on an open domain"),
    };
    let p = s.world.particles();
    let (mut x, mut r) = (Vec::new(), Vec::new());
    for (xi, &ri) in p.position.iter().zip(&p.radius) {
        let home = xi - cell.shift(cell.wrap_image(xi));
        for k in 0..27i32 {
            x.push(home + cell.shift([k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1]));
            r.push(ri);
        }
    }
    let brute = granular_stats::porosity_in_sphere(&x, &r, &sphere).unwrap();
    let measured = porosity_in_measurement_sphere(&s.world, &s.boundary).unwrap();
    assert_eq!(s.report.measurement_sphere, Some(measured));
    assert!(
        (measured.solid_volume - brute.solid_volume).abs() <= 1e-12 * brute.solid_volume,
        "{measured:?} vs {brute:?}"
    );
    assert_eq!(measured.n_intersecting, brute.n_intersecting);
    // The default measure of the walled boundaries is their volume (the paper's).
    assert_eq!(s.report.porosity, s.report.boundary_porosity);
    // Rigid box: grains cannot fill the space along a flat wall, so the box volume counts a
    // looser layer that the interior sphere mostly leaves out.
    let b = rigid();
    let inner = b
        .report
        .measurement_sphere
        .expect("measured for every boundary");
    let e_box = b.report.boundary_porosity / (1.0 - b.report.boundary_porosity);
    println!(
        "rigid box: e {e_box:.4} from the box, {:.4} in the sphere",
        inner.void_ratio
    );
    assert!(inner.void_ratio < e_box - 0.02, "{inner:?} vs e {e_box}");
    // Chosen as the sample's porosity, the sphere's is what the report gives.
    let mut sp = spec(BoundaryKind::RigidBox, 60);
    sp.porosity_measure = PorosityMeasure::MeasurementSphere;
    let small = prepare(&sp).unwrap();
    let m = small.report.measurement_sphere.unwrap();
    assert_eq!(small.report.porosity, m.porosity);
    assert_eq!(small.report.void_ratio, m.porosity / (1.0 - m.porosity));
    assert!(small.report.porosity < small.report.boundary_porosity);
}

#[test]
#[ignore = "slow: two preparations"]
fn rolling_friction_during_compaction_gives_a_looser_sample() {
    // The paper sets the porosity with both coefficients: rolling resistance lets a packing
    // hold open arches that sliding friction alone lets collapse.
    let mut sp = spec(BoundaryKind::PeriodicCell, 300);
    sp.preparation_rolling_friction = 0.3;
    let rolling = prepare(&sp).unwrap();
    let plain = periodic();
    println!(
        "e {:.4} with mu_r 0.3, {:.4} without",
        rolling.report.void_ratio, plain.report.void_ratio
    );
    // Measured: 0.7204 vs 0.7017 on this 300-grain cell at 100 kPa.
    assert!(rolling.report.void_ratio > plain.report.void_ratio + 0.01);
    // The shearing law is restored after compaction.
    assert_eq!(rolling.world.law(), &sp.shear_law);
}

#[test]
#[ignore = "slow: a void-ratio search of several preparations"]
fn void_ratio_search_reaches_the_target_within_0_01() {
    let sp = spec(BoundaryKind::PeriodicCell, 300);
    let target = 0.695;
    let mut seen = Vec::new();
    let (sample, search) = prepare_to_void_ratio_reporting(
        &sp,
        &VoidRatioTarget::new(target, 0.01, 0.1, 0.6, 8),
        |t| seen.push(*t),
    )
    .unwrap();
    println!("{search:?}");
    // Every trial is reported as it ends, in the search's order.
    assert_eq!(seen, search.trials);
    assert!(search.converged);
    assert!(
        search.trials.len() > 2,
        "the bracket ends alone were not enough: {search:?}"
    );
    assert!((sample.report.void_ratio - target).abs() <= 0.01);
    assert_eq!(search.reached, sample.report.void_ratio);
    // The void ratio grows with the preparation friction (the premise of the search).
    let (lo, hi) = (search.trials[0], search.trials[1]);
    assert!(lo.void_ratio < hi.void_ratio);
    // An unreachable target is an error naming both ends (a small rigid sample: cheap).
    let small = spec(BoundaryKind::RigidBox, 60);
    match prepare_to_void_ratio(&small, &VoidRatioTarget::new(5.0, 0.01, 0.2, 0.4, 4)) {
        Err(TriaxialError::VoidRatioUnreachable { e_low, e_high, .. }) => {
            assert!(
                e_low < 5.0 && e_high < 5.0 && e_low > 0.3,
                "{e_low} {e_high}"
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn drained_deviator_rises_lateral_stress_holds_and_the_sample_contracts_first() {
    for s in [periodic(), rigid()] {
        let r = s.run_monotonic(&drained(s, 0.01)).unwrap();
        assert_eq!(r.stop, StopReason::TargetStrain);
        let first = &r.records[0];
        assert!(first.q.abs() < 0.02 * P0, "q starts at {} Pa", first.q);
        let q1 = at(&r, 0.001).q;
        let q5 = at(&r, 0.005).q;
        assert!(
            q1 > 0.05 * P0 && q5 > q1,
            "{}: q {q1} then {q5}",
            r.boundary
        );
        let mut worst: f64 = 0.0;
        for x in &r.records[1..] {
            worst = worst.max(((x.s_r - P0) / P0).abs());
            assert_eq!(x.u, 0.0);
        }
        assert!(
            worst < 0.03,
            "{}: lateral stress off by {worst}",
            r.boundary
        );
        // The particle strain fit (Eq. 9-11) follows the boundary's axial strain (measured:
        // 10.5 % high in the periodic cell at 1 % strain on this 300-grain sample, within 1 %
        // on the 400-grain drained_compare sample at 0.6 %).
        let last = r.records.last().unwrap();
        let tol = 0.15;
        assert!(
            ((last.eps_a_fit - last.eps_a) / last.eps_a).abs() < tol,
            "{}: fit {} vs boundary {}",
            r.boundary,
            last.eps_a_fit,
            last.eps_a
        );
        // Contraction first: eps_v > 0 at small strain.
        let ev = at(&r, 0.002).eps_v;
        assert!(ev > 0.0, "{}: eps_v = {ev} at 0.2 %", r.boundary);
        // The convex hull of the grain centres: the cell's volume in the periodic cell; in
        // the rigid box it starts at 0 and follows the box volume, loosely on 300 grains at
        // 1 % (measured:
        // box 0.24 %, hull 0.69 %; on the 400- and 1000-grain drained_compare samples at
        // 5 %: box -3.68 / -2.38 %, hull -3.41 / -2.52 %).
        if r.boundary == "PeriodicCell" {
            assert!(r.records.iter().all(|x| x.eps_v_hull == x.eps_v));
        } else {
            assert_eq!(first.eps_v_hull, 0.0);
            assert!(
                (last.eps_v_hull - last.eps_v).abs() < 6e-3,
                "hull {} vs box {}",
                last.eps_v_hull,
                last.eps_v
            );
        }
        // Walls and the cell measure their lateral stress on the grains.
        assert!(r.records.iter().all(|x| x.s_r_grains == x.s_r));
        println!(
            "{}: q(0.1%) {q1:.0} q(0.5%) {q5:.0} eps_v(0.2%) {ev:.2e} lateral {worst:.4} I {:e}",
            r.boundary, r.max_inertia_number
        );
    }
}

#[test]
fn drained_run_is_identical_with_1_and_2_threads() {
    let s = rigid();
    let cfg = drained(s, 0.002);
    let run = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| s.run_monotonic(&cfg).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert!(a.records.len() > 5);
    assert_eq!(to_csv(&a.records, &[]), to_csv(&b.records, &[]));
}

#[test]
fn record_and_fit_intervals_change_the_records_not_the_drained_trajectory() {
    let s = rigid();
    let base = drained(s, 0.002);
    let reference = s.run_monotonic(&base).unwrap();
    // The columns of the strain fit, which integrates the fitted rate over its interval.
    let fit_columns: Vec<usize> = COLUMNS
        .iter()
        .skip(1)
        .enumerate()
        .filter(|(_, (name, _))| name.ends_with("_fit") || name.starts_with("strain_"))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(fit_columns.len(), 11);
    let without_fit = |r: &Record| {
        let mut v = r.values();
        for &k in &fit_columns {
            v[k] = 0.0;
        }
        v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    };
    // Records four times as often: the reference's records are among them, bit for bit
    // (the first and the last are taken at the start and at the end anyway), but for the
    // inertia number, measured from the strain rate over the interval since the previous
    // record.
    let inertia = COLUMNS
        .iter()
        .skip(1)
        .position(|(n, _)| *n == "inertia")
        .unwrap();
    let mut dense = base.clone();
    dense.records.interval = base.records.interval / 4;
    let d = s.run_monotonic(&dense).unwrap();
    assert!(d.records.len() > 3 * reference.records.len());
    for r in &reference.records {
        let same = d
            .records
            .iter()
            .find(|x| x.step == r.step)
            .expect("a common step");
        let (mut a, mut b) = (same.values(), r.values());
        assert!(
            (a[inertia] - b[inertia]).abs() <= 1e-3 * b[inertia].abs().max(1e-9) || r.step == 0
        );
        a[inertia] = 0.0;
        b[inertia] = 0.0;
        assert_eq!(a, b, "step {}", r.step);
    }
    // A strain fit every step or every 50 steps: every other column the same bits, the
    // fitted axial strain apart by no more than the axial strain of one fit interval (the
    // rectangle rule's start-up, the longer of the two intervals).
    let (first, last) = (&reference.records[0], reference.records.last().unwrap());
    let per_step = last.eps_a / (last.step - first.step) as f64;
    let one_interval = |k: u64| k.max(base.records.fit_interval) as f64 * per_step;
    for k in [1, 50] {
        let mut c = base.clone();
        c.records.fit_interval = k;
        let f = s.run_monotonic(&c).unwrap();
        assert_eq!(f.records.len(), reference.records.len());
        for (a, b) in f.records.iter().zip(&reference.records) {
            assert_eq!(
                without_fit(a),
                without_fit(b),
                "fit every {k}: step {}",
                a.step
            );
            assert!(
                (a.eps_a_fit - b.eps_a_fit).abs() <= one_interval(k),
                "fit every {k}: eps_a_fit {} against {} at eps_a {} (one interval {})",
                a.eps_a_fit,
                b.eps_a_fit,
                b.eps_a,
                one_interval(k)
            );
        }
    }
}

#[test]
fn undrained_with_zero_fluid_modulus_equals_the_drained_test_bitwise() {
    let s = periodic();
    let d = s.run_monotonic(&drained(s, 0.002)).unwrap();
    let mut c = drained(s, 0.002);
    c.drainage = biot(0.0);
    let u = s.run_monotonic(&c).unwrap();
    assert_eq!(to_csv(&d.records, &[]), to_csv(&u.records, &[]));
}

#[test]
fn undrained_with_stiff_fluid_approaches_the_constant_volume_test() {
    let s = periodic();
    let eps = 0.004;
    let mut cv = drained(s, eps);
    cv.drainage = Drainage::ConstantVolume;
    let cv = s.run_monotonic(&cv).unwrap();
    let mut stiff = drained(s, eps);
    stiff.drainage = biot(2e9);
    let stiff = s.run_monotonic(&stiff).unwrap();
    let mut soft = drained(s, eps);
    soft.drainage = biot(2e8);
    let soft = s.run_monotonic(&soft).unwrap();
    let (a, b, c) = (
        at(&cv, eps * 0.99),
        at(&stiff, eps * 0.99),
        at(&soft, eps * 0.99),
    );
    println!("cv: q {} u {} ev {}", a.q, a.u, a.eps_v);
    println!("2e9: q {} u {} ev {}", b.q, b.u, b.eps_v);
    println!("2e8: q {} u {} ev {}", c.q, c.u, c.eps_v);
    assert!(
        b.eps_v.abs() < 1e-4,
        "stiff fluid keeps the volume: {}",
        b.eps_v
    );
    let scale = a.q.abs().max(a.u.abs());
    assert!((b.q - a.q).abs() < 0.1 * scale, "q {} vs {}", b.q, a.q);
    assert!((b.u - a.u).abs() < 0.1 * scale, "u {} vs {}", b.u, a.u);
    // A soft fluid lets the sample change volume more.
    assert!(c.eps_v.abs() > b.eps_v.abs());
    // Total lateral stress s_r + u stays at the cell pressure, up to the servo lag: the
    // lateral servo trails the motion by about rate dt / alpha in strain, which a fluid of
    // modulus K_f turns into (K_f / n) times that in pressure (6 % here at K_f = 2e9 Pa,
    // I = 5e-4; it scales with the rate).
    for (r, tol) in [(b, 0.1), (c, 0.03)] {
        assert!(
            ((r.s_r + r.u - P0) / P0).abs() < tol,
            "s_r + u = {}",
            r.s_r + r.u
        );
    }
}

#[test]
fn cyclic_deviator_follows_the_amplitude_and_the_stop_criteria_fire() {
    let s = periodic();
    let csr = 0.1;
    let period = 0.02;
    let mut c = CyclicConfig::new(P0, csr, period, 1.0, Drainage::Drained);
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    let r = s.run_cyclic(&c).unwrap();
    assert_eq!(r.stop, StopReason::Cycles);
    let q_amp = 2.0 * csr * s.report.stresses.iter().sum::<f64>() / 4.0;
    let (qmax, qmin) = r
        .records
        .iter()
        .fold((f64::MIN, f64::MAX), |(a, b), x| (a.max(x.q), b.min(x.q)));
    println!("q in [{qmin}, {qmax}] for amplitude {q_amp}");
    assert!(
        (qmax - q_amp).abs() < 0.1 * q_amp,
        "max q {qmax} vs {q_amp}"
    );
    assert!(
        (qmin + q_amp).abs() < 0.1 * q_amp,
        "min q {qmin} vs {}",
        -q_amp
    );
    let last = r.records.last().unwrap();
    assert!(last.cycle >= 1.0 && last.cycle < 1.05);

    // Constant-volume cyclic at a large CSR: the pore pressure ratio stop fires.
    let mut c = CyclicConfig::new(P0, 0.4, period, 20.0, Drainage::ConstantVolume);
    c.records.interval = 100;
    c.max_pore_pressure_ratio = 0.3;
    let r = s.run_cyclic(&c).unwrap();
    assert_eq!(
        r.stop,
        StopReason::PorePressureRatio,
        "{:?}",
        r.records.last()
    );
    assert!(r.records.last().unwrap().r_u >= 0.3);

    // Drained at a large CSR with a tight strain limit: the double-amplitude stop fires.
    let mut c = CyclicConfig::new(P0, 0.4, period, 20.0, Drainage::Drained);
    c.records.interval = 100;
    c.max_double_amplitude = 0.002;
    let r = s.run_cyclic(&c).unwrap();
    assert_eq!(r.stop, StopReason::DoubleAmplitude);
}

#[test]
fn a_saved_sample_reloads_to_the_same_state_and_the_same_test() {
    let s = periodic();
    let dir = std::env::temp_dir().join(format!("triaxial-test-{}", std::process::id()));
    let path = dir.join("sample.json");
    s.save(&path).unwrap();
    let back = PreparedSample::load(&path).unwrap();
    assert_eq!(back.world.particles(), s.world.particles());
    assert_eq!(back.spec, s.spec);
    let cfg = drained(s, 0.001);
    let a = s.run_monotonic(&cfg).unwrap();
    let b = back.run_monotonic(&cfg).unwrap();
    // dem-core checkpoints carry the last step's contact forces, so even the first record
    // (Z_mech counts force-bearing contacts) is the same bits.
    for (k, (x, y)) in a.records.iter().zip(&b.records).enumerate() {
        if x != y {
            let d: Vec<_> = COLUMNS[1..]
                .iter()
                .zip(x.values().iter().zip(y.values()))
                .filter(|(_, (p, q))| **p != *q)
                .map(|(c, (p, q))| (c.0, *p, q))
                .collect();
            panic!("record {k} differs: {d:?}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn records_write_to_csv_with_units_and_parse_back() {
    let s = periodic();
    let r = s.run_monotonic(&drained(s, 0.0005)).unwrap();
    let dir = std::env::temp_dir().join(format!("triaxial-csv-{}", std::process::id()));
    let path = dir.join("drained.csv");
    write_csv_file(&path, &r.records, &["drained test".into()]).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.lines().nth(1).unwrap().contains("q[Pa]"));
    let back = read_csv_file(&path).unwrap();
    assert_eq!(back, r.records);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn quasi_static_error_policy_stops_a_fast_test_and_warn_policy_reports_it() {
    let s = periodic();
    let mut c = drained(s, 0.001);
    c.axial_strain_rate = rate_for(s, 5e-3);
    c.quasi_static.policy = InertiaPolicy::Error;
    assert!(matches!(
        s.run_monotonic(&c),
        Err(TriaxialError::NotQuasiStatic { inertia_number, .. }) if inertia_number > 4e-3
    ));
    c.quasi_static.policy = InertiaPolicy::Warn;
    let r = s.run_monotonic(&c).unwrap();
    assert!(r.records_above_inertia_cap > 0 && !r.warnings.is_empty());
    assert!(r.max_inertia_number > 1e-3);
}

#[test]
fn limit_rate_policy_keeps_the_inertia_number_at_the_cap_as_the_effective_stress_falls() {
    // Constant volume on the medium-dense cell: u builds and p' falls (measured at a fixed
    // rate: 31 kPa at 0.085 %, 7.6 kPa at 0.127 %, then liquefied near 1 kPa), so a rate that
    // starts at I = 5e-4 ends above the cap of 1e-3.
    let s = periodic();
    let mut c = drained(s, 0.0012);
    c.drainage = Drainage::ConstantVolume;
    let fixed = s.run_monotonic(&c).unwrap();
    assert!(
        fixed.max_inertia_number > 1.4e-3,
        "{}",
        fixed.max_inertia_number
    );
    c.quasi_static.policy = InertiaPolicy::LimitRate;
    let limited = s.run_monotonic(&c).unwrap();
    assert_eq!(limited.stop, StopReason::TargetStrain);
    let p_end = limited.records.last().unwrap().p_eff;
    println!(
        "max I {:.2e} fixed, {:.2e} limited; {} vs {} steps; p' at the end {p_end:.0} Pa",
        fixed.max_inertia_number,
        limited.max_inertia_number,
        fixed.records.last().unwrap().step - fixed.records[0].step,
        limited.records.last().unwrap().step - limited.records[0].step,
    );
    // The rate follows p' step by step, but a record's I is the mean rate over its interval
    // at the record's p', a little behind a falling p' (measured: 1.08e-3 against 1.52e-3 at
    // the fixed rate).
    assert!(
        limited.max_inertia_number < 1.1e-3,
        "{}",
        limited.max_inertia_number
    );
    // Never faster than configured: where p' is high both runs are the same test.
    assert_eq!(limited.records[1].values(), fixed.records[1].values());
    assert!(limited.records.len() > fixed.records.len());
    assert!(limited.warnings.iter().any(|w| w.contains("LimitRate")));
    // A stress-controlled (cyclic) test has no strain rate to lower.
    let mut cy = CyclicConfig::new(P0, 0.1, 0.02, 1.0, Drainage::Drained);
    cy.quasi_static.policy = InertiaPolicy::LimitRate;
    assert!(matches!(
        s.run_cyclic(&cy),
        Err(TriaxialError::Unsupported { what, .. }) if what.contains("LimitRate")
    ));
}

#[test]
fn bad_input_and_mismatched_shapes_are_errors_naming_the_value() {
    let s = periodic();
    let mut c = drained(s, 0.001);
    c.cell_pressure = -5.0;
    assert!(matches!(
        s.run_monotonic(&c),
        Err(TriaxialError::InvalidParameter { name: "cell_pressure", value, .. }) if value == -5.0
    ));
    let mut c = drained(s, 0.001);
    c.target_axial_strain = -0.01;
    assert!(s.run_monotonic(&c).is_err());
    // A box shape on the membrane (the membrane path itself is tested in tests/membrane.rs).
    let sp = spec(BoundaryKind::FlexibleMembrane, 100);
    assert!(matches!(
        prepare(&sp),
        Err(TriaxialError::InvalidParameter {
            name: "shape (box)",
            ..
        })
    ));
    let mut sp = spec(BoundaryKind::RigidBox, 100);
    sp.cloud_solid_fraction = 0.5;
    assert!(matches!(
        prepare(&sp),
        Err(TriaxialError::InvalidParameter {
            name: "cloud_solid_fraction",
            ..
        })
    ));
    for bad in [-0.1, f64::NAN] {
        let mut sp = spec(BoundaryKind::RigidBox, 100);
        sp.preparation_rolling_friction = bad;
        assert!(matches!(
            prepare(&sp),
            Err(TriaxialError::InvalidParameter {
                name: "preparation_rolling_friction",
                ..
            })
        ));
    }
}

#[test]
fn biot_pore_pressure_follows_k_f_over_n_times_the_chosen_volumetric_strain() {
    let s = periodic();
    let kf = 2e8;
    // VolumeSource::StrainFit is not tested here: on this sample its feedback drifts to
    // cavitation (see the VolumeSource docs).
    {
        let source = VolumeSource::Boundary;
        let mut c = drained(s, 0.002);
        c.drainage = Drainage::Biot {
            fluid: Fluid::Constant { bulk_modulus: kf },
            config: PorePressureConfig::default(),
            source,
        };
        let r = s.run_monotonic(&c).unwrap();
        let last = r.records.last().unwrap();
        let ev = match source {
            VolumeSource::Boundary => last.eps_v,
            VolumeSource::StrainFit => last.eps_v_fit,
        };
        // du = (K_f / n) d eps_v with n nearly constant over 0.2 % strain; the strain-fit
        // source is updated every fit_interval steps, so it may trail by one interval.
        let expect = kf / last.porosity * ev;
        println!("{source:?}: u {} vs K_f/n eps_v {expect}", last.u);
        assert!(last.u != 0.0);
        assert!(
            (last.u - expect).abs() < 0.02 * expect.abs() + 50.0,
            "{source:?}: {} vs {expect}",
            last.u
        );
    }
}

#[test]
fn strain_fit_source_updates_the_pore_pressure_once_per_fit_interval() {
    // With the fitted volume the Biot coupling runs at the fits: u moves only on steps
    // k apart (the coupling interval of `fit_interval`), and at every fit that sees a
    // volume change; with the boundary's volume it moves every step.
    let s = rigid();
    for (source, k) in [(VolumeSource::StrainFit, 7u64), (VolumeSource::Boundary, 7)] {
        let mut c = drained(s, 0.0004);
        c.drainage = Drainage::Biot {
            fluid: Fluid::Constant { bulk_modulus: 2e8 },
            config: PorePressureConfig {
                back_pressure: 300e3,
                ..Default::default()
            },
            source,
        };
        c.records.interval = 1;
        c.records.fit_interval = k;
        let r = s.run_monotonic(&c).unwrap();
        let moved: Vec<u64> = r
            .records
            .windows(2)
            .filter(|w| w[1].u.to_bits() != w[0].u.to_bits())
            .map(|w| w[1].step)
            .collect();
        let steps = r.records.len() as u64 - 1;
        match source {
            VolumeSource::StrainFit => {
                assert!(
                    moved.windows(2).all(|m| (m[1] - m[0]) % k == 0),
                    "u moved between fits: {moved:?}"
                );
                assert!(
                    moved.len() as u64 >= steps / k - 2,
                    "{} moves in {steps} steps",
                    moved.len()
                );
            }
            VolumeSource::Boundary => {
                assert!(
                    moved.len() as u64 > steps - steps / 10,
                    "{} moves",
                    moved.len()
                );
            }
        }
    }
}

#[test]
fn biot_cyclic_builds_pore_pressure_until_a_stop_fires() {
    let s = periodic();
    let drainage = Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: 8e8 },
        config: PorePressureConfig {
            back_pressure: 200e3,
            ..Default::default()
        },
        source: VolumeSource::Boundary,
    };
    let mut c = CyclicConfig::new(P0, 0.25, 0.02, 10.0, drainage);
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    let r = s.run_cyclic(&c).unwrap();
    let last = r.records.last().unwrap();
    println!(
        "stop {:?} at cycle {} r_u {} eps_a {}",
        r.stop, last.cycle, last.r_u, last.eps_a
    );
    assert!(matches!(
        r.stop,
        StopReason::PorePressureRatio | StopReason::DoubleAmplitude
    ));
    assert!(last.cycle < 10.0);
    // The total lateral stress stays at the cell pressure while u builds up.
    for x in &r.records {
        assert!(
            ((x.s_r + x.u - P0) / P0).abs() < 0.1,
            "s_r + u = {} at cycle {}",
            x.s_r + x.u,
            x.cycle
        );
    }
}

#[test]
#[ignore = "slow: an undrained test run to cavitation"]
fn an_undrained_test_reaching_cavitation_stops_there_with_its_records_as_the_result() {
    // A dense sample (compacted frictionless) dilates once sheared; with a stiff fluid at
    // atmospheric pressure (no back pressure) u = (K_f/n) eps_v then falls below -101 kPa
    // within a few 1e-5 of volumetric strain.
    let mut dense = spec(BoundaryKind::PeriodicCell, 300);
    dense.preparation_friction = 0.0;
    dense.shear_law = dense.shear_law.with_rolling_friction(0.1);
    let s = &prepare(&dense).unwrap();
    let mut c = drained(s, 0.03);
    c.drainage = biot(2e9);
    let r = s.run_monotonic(&c).unwrap();
    let last = r.records.last().unwrap();
    println!(
        "cavitation at eps_a {} after {} records: u {} Pa",
        last.eps_a,
        r.records.len(),
        last.u
    );
    assert_eq!(r.stop, StopReason::Cavitation);
    assert!(
        last.eps_a < 0.03,
        "stopped before the target: {}",
        last.eps_a
    );
    // The refused update leaves the last admissible pressure: above the limit (0 Pa
    // absolute), and within one step's increment of it.
    let absolute = PorePressureConfig::default().atmospheric_pressure + last.u;
    assert!(absolute > 0.0, "absolute pore pressure {absolute} Pa");
    assert!(last.u < -0.5 * PorePressureConfig::default().atmospheric_pressure);
    // The records are those of the same test with a back pressure up to the stop.
    let mut bp = c.clone();
    bp.drainage = Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: 2e9 },
        config: PorePressureConfig {
            back_pressure: 1e9,
            ..PorePressureConfig::default()
        },
        source: VolumeSource::Boundary,
    };
    bp.target_axial_strain = last.eps_a;
    let far = s.run_monotonic(&bp).unwrap();
    for (a, b) in r.records.iter().zip(&far.records).take(r.records.len() - 1) {
        assert_eq!(a.values(), b.values(), "record at step {}", a.step);
    }
}

#[test]
fn an_error_after_the_first_record_carries_every_record_made_before_it() {
    let s = rigid();
    let mut c = drained(s, 0.01);
    c.max_steps = 1000;
    let e = s.run_monotonic(&c).unwrap_err();
    assert!(
        matches!(
            e.root(),
            TriaxialError::StepBudget {
                max_steps: 1000,
                ..
            }
        ),
        "{e}"
    );
    // The start and one record every 200 steps.
    assert_eq!(e.records().len(), 6, "{e}");
    // The message names what the wrapper adds, the cause comes as its source: printed as a
    // chain, each part once.
    assert_eq!(e.to_string(), "test stopped after 6 records");
    let chain = error_chain(&e);
    let cause = e.root().to_string();
    assert_eq!(chain, format!("test stopped after 6 records: {cause}"));
    assert_eq!(chain.matches("step budget").count(), 1, "{chain}");
    let full = s.run_monotonic(&drained(s, 0.01)).unwrap();
    assert_eq!(e.records(), &full.records[..6]);
    // An error before any step stays bare.
    let mut bad = drained(s, 0.01);
    bad.cell_pressure = -1.0;
    let e = s.run_monotonic(&bad).unwrap_err();
    assert!(e.records().is_empty() && std::ptr::eq(e.root(), &e));
}

#[test]
#[ignore = "slow: four preparations"]
fn consolidation_at_10_kpa_and_at_10_mpa_reaches_the_target_stress_on_the_box_and_the_cell() {
    for kind in [BoundaryKind::RigidBox, BoundaryKind::PeriodicCell] {
        for p in [10e3, 10e6] {
            let base = spec(kind, 250);
            // As `SampleSpec::new` makes it at this stress (the servo caps scale below
            // 100 kPa), with the test's material.
            let s = SampleSpec {
                cell_pressure: p,
                servo: SampleSpec::new(kind, base.shape, 250, p).servo,
                ..base
            };
            let t = std::time::Instant::now();
            let r = prepare(&s);
            match &r {
                Ok(x) => println!(
                    "{kind:?} at {p} Pa: e {:.3}, {} + {} steps, {:.1} s, stresses {:?}",
                    x.report.void_ratio,
                    x.report.compaction_steps,
                    x.report.consolidation_steps,
                    t.elapsed().as_secs_f64(),
                    x.report.stresses
                ),
                Err(e) => println!("{kind:?} at {p} Pa: {e}"),
            }
            let x = r.unwrap();
            for v in x.report.stresses {
                assert!(((v - p) / p).abs() < 0.01, "{kind:?}: {v} Pa vs {p} Pa");
            }
            assert!(x.report.unbalanced < 0.01);
        }
    }
}

#[test]
fn a_periodic_cell_too_narrow_for_its_grains_is_refused_before_any_work_with_the_remedy() {
    let s = spec(BoundaryKind::PeriodicCell, 20);
    match prepare(&s) {
        Err(TriaxialError::InvalidParameter { name, reason, .. }) => {
            assert_eq!(name, "shape (periodic cell width)");
            assert!(
                reason.contains("more grains") && reason.contains("skin"),
                "{reason}"
            );
        }
        Err(e) => panic!("expected the width check, got {e}"),
        Ok(_) => panic!("a cell narrower than the minimum image was prepared"),
    }
    // The suite's own periodic sample passes it.
    assert!(spec(BoundaryKind::PeriodicCell, 300).validate().is_ok());
}

#[test]
fn a_test_at_another_cell_pressure_than_the_consolidation_is_refused_unless_asked_for() {
    let s = rigid();
    let mut c = drained(s, 0.0005);
    c.cell_pressure = 0.5 * P0;
    match s.run_monotonic(&c) {
        Err(TriaxialError::CellPressureMismatch {
            test,
            consolidation,
        }) => assert_eq!((test, consolidation), (0.5 * P0, P0)),
        other => panic!("expected CellPressureMismatch, got {other:?}"),
    }
    let mut cyc = CyclicConfig::new(2.0 * P0, 0.1, 0.01, 1.0, Drainage::Drained);
    cyc.records.interval = 200;
    assert!(matches!(
        s.run_cyclic(&cyc),
        Err(TriaxialError::CellPressureMismatch { .. })
    ));
    // Asked for: the box unloads the sample to half its consolidation stress, and the
    // lateral stress the test records follows the new cell pressure.
    c.other_cell_pressure = true;
    let r = s.run_monotonic(&c).expect("runs at 50 kPa");
    let last = r.records.last().unwrap();
    assert!(
        (last.s_r / (0.5 * P0) - 1.0).abs() < 0.05,
        "s_r {}",
        last.s_r
    );
}

#[test]
fn the_test_step_follows_its_safety_factor_and_halves_the_steps_to_a_strain_when_doubled() {
    let s = rigid();
    let base = s.run_monotonic(&drained(s, 0.002)).unwrap();
    let mut c = drained(s, 0.002);
    c.time_step_safety = Some(1.6);
    let fast = s.run_monotonic(&c).unwrap();
    let (a, b) = (base.records.last().unwrap(), fast.records.last().unwrap());
    let dt_ratio = b.dt / a.dt;
    assert!((dt_ratio - 2.0).abs() < 0.1, "step ratio {dt_ratio}");
    let steps = |r: &TestResult| r.records.last().unwrap().step - r.records[0].step;
    let steps_ratio = steps(&fast) as f64 / steps(&base) as f64;
    assert!(
        (steps_ratio - 0.5).abs() < 0.05,
        "steps ratio {steps_ratio}"
    );
    // Same strain, same sample: the deviator barely moves with the step size.
    let dq = (b.q - a.q).abs() / a.q;
    assert!(dq < 0.03, "q {} against {}", b.q, a.q);
    for bad in [0.0, -1.0, MAX_TEST_SAFETY_FACTOR * 1.01, f64::NAN] {
        c.time_step_safety = Some(bad);
        match s.run_monotonic(&c) {
            Err(TriaxialError::InvalidParameter { name, .. }) => {
                assert_eq!(name, "time_step_safety")
            }
            other => panic!("{bad}: {:?}", other.map(|r| r.records.len())),
        }
    }
}

#[test]
fn a_wider_verlet_skin_lists_more_pairs_so_the_step_shortens_and_the_default_is_half_a_radius() {
    let s = rigid();
    let mut c = drained(s, 0.002);
    let default = s.run_monotonic(&c).unwrap();
    c.skin_radii = Some(0.5);
    let half = s.run_monotonic(&c).unwrap();
    assert_eq!(
        format!("{:?}", default.records),
        format!("{:?}", half.records),
        "0.5 r_min is the sample's own skin: the same bits"
    );
    // Every listed pair counts in the grains' step estimate (touching or not), so the
    // step falls as the skin widens and the steps to the same strain rise with it.
    let shearing = |r: &TestResult| {
        let l = r.records.last().unwrap();
        (l.dt, (l.step - r.records[0].step) as f64)
    };
    let mut last = (f64::INFINITY, 0.0);
    for skin in [0.1, 1.0, 3.0] {
        c.skin_radii = Some(skin);
        let (dt, steps) = shearing(&s.run_monotonic(&c).unwrap());
        assert!(
            dt < last.0 && steps > last.1,
            "skin {skin}: dt {dt}, {steps} steps"
        );
        let (dt0, steps0) = shearing(&default);
        let ratio = (steps / steps0) * (dt / dt0);
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "skin {skin}: steps x dt ratio {ratio}"
        );
        last = (dt, steps);
    }
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        c.skin_radii = Some(bad);
        match s.run_monotonic(&c) {
            Err(TriaxialError::InvalidParameter { name, .. }) => assert_eq!(name, "skin_radii"),
            other => panic!("{bad}: {:?}", other.map(|r| r.records.len())),
        }
    }
}

/// A dense 300-grain box at 400 kPa with the paper's law (rolling resistance on): the
/// presets' small scene. Lighter samples (the 100 kPa ones above, no rolling resistance)
/// stick and slip within 1 % of strain, so their peak says nothing of the rate.
fn dense() -> &'static PreparedSample {
    static S: OnceLock<PreparedSample> = OnceLock::new();
    S.get_or_init(|| {
        let shape = SpecimenShape::Box {
            width_x: 0.04,
            width_y: 0.04,
            height: 0.06,
        };
        let mut sp = SampleSpec::new(BoundaryKind::RigidBox, shape, 300, 400e3);
        sp.preparation_friction = 0.1;
        sp.seed = 3;
        prepare(&sp).expect("dense sample")
    })
}

/// A drained test of the dense sample to `eps` at inertia number `i` and safety factor `f`.
fn dense_test(i: f64, f: f64, eps: f64) -> TestResult {
    let s = dense();
    let d = s.world.particles().mean_diameter();
    let mut c = MonotonicConfig::drained(400e3, i / (d * (2650.0f64 / 400e3).sqrt()), eps);
    c.records.interval = 200;
    c.quasi_static.max_inertia_number = 1.5 * i;
    c.time_step_safety = Some(f);
    s.run_monotonic(&c).unwrap()
}

fn shearing_steps(r: &TestResult) -> u64 {
    r.records.last().unwrap().step - r.records[0].step
}

#[test]
fn a_fast_preset_test_stays_within_the_documented_error_of_a_converged_one_on_the_same_sample() {
    // docs/speed-accuracy.md, "Presets": Fast within 5 % of Converged in q_peak and 1 degree
    // in phi' (here to 2 %, past the peak at about 1 %).
    let run = |p: Preset| {
        let v = p.values();
        let s = dense();
        assert_eq!(
            p.strain_rate(s.world.particles().mean_diameter(), 2650.0, 400e3),
            v.inertia / (s.world.particles().mean_diameter() * (2650.0f64 / 400e3).sqrt())
        );
        dense_test(v.inertia, v.time_step_safety, 0.02)
    };
    let (fast, converged) = (run(Preset::Fast), run(Preset::Converged));
    // 1 / (I factor): 6 x 2 = 12 times fewer steps.
    let speed_up = shearing_steps(&converged) as f64 / shearing_steps(&fast) as f64;
    assert!((speed_up - 12.0).abs() < 1.0, "{speed_up}");
    let c = Comparison::of(&converged.records, &fast.records).unwrap();
    let peak = Summary::of(&converged.records).unwrap().eps_a_peak;
    assert!(
        peak > 0.002 && peak < 0.018,
        "the peak at {peak} is inside the test"
    );
    assert!(c.q_peak_pct.abs() < 5.0, "{c:?}");
    assert!(c.phi_peak_deg.abs() < 1.0, "{c:?}");
    assert!(c.eps_v_end.abs() < 0.5, "{c:?}");
}

#[test]
#[ignore = "slow: three 300-grain tests at the converged rate or below (2-5 min)"]
fn halving_either_knob_of_the_converged_preset_moves_q_peak_by_under_one_percent() {
    let v = Preset::Converged.values();
    let converged = dense_test(v.inertia, v.time_step_safety, 0.02);
    for (i, f) in [
        (0.5 * v.inertia, v.time_step_safety),
        (v.inertia, 0.5 * v.time_step_safety),
    ] {
        let r = dense_test(i, f, 0.02);
        let c = Comparison::of(&converged.records, &r.records).unwrap();
        eprintln!(
            "I {i:e}, factor {f}: q_peak {:+.2} %, phi' {:+.2} deg",
            c.q_peak_pct, c.phi_peak_deg
        );
        assert!(c.q_peak_pct.abs() < 1.0, "I {i}, factor {f}: {c:?}");
    }
}
