//! The FlexibleMembrane path on a small cylinder (250 grains at 100 kPa): preparation,
//! drained and undrained-Biot shearing, the refused combinations, membrane VTK.
//! One prepared sample and one drained reference run per test binary (OnceLock): the
//! shorter runs (2 threads, K_f = 0, a reloaded sample) are compared with the start of
//! the reference, so the binary pays for one drained run to 0.6 % instead of four.

#![allow(clippy::disallowed_methods)] // powi in expected values and tolerances, not in results

use boundary_conditions::BoundaryKind;
use std::sync::OnceLock;
use triaxial::*;
use undrained_biot::PorePressureConfig;

const P0: f64 = 100e3;

fn spec(seed: u64) -> SampleSpec {
    spec_n(seed, 250)
}

fn spec_n(seed: u64, n: usize) -> SampleSpec {
    let shape = SpecimenShape::Cylinder {
        diameter: 0.04,
        height: 0.06,
    };
    let mut s = SampleSpec::new(BoundaryKind::FlexibleMembrane, shape, n, P0);
    s.preparation_friction = 0.3;
    s.shear_law = s.shear_law.with_friction(0.5);
    s.shear_law = s.shear_law.with_rolling_friction(0.0);
    s.seed = seed;
    s
}

fn sample() -> &'static PreparedSample {
    static S: OnceLock<PreparedSample> = OnceLock::new();
    S.get_or_init(|| {
        let t = std::time::Instant::now();
        let s = prepare(&spec(3)).expect("membrane sample");
        eprintln!(
            "prepared in {:.1} s: {:?}",
            t.elapsed().as_secs_f64(),
            s.report
        );
        s
    })
}

/// The drained reference: 1 thread, to 0.6 % axial strain, a membrane VTK snapshot at 0.3 %.
fn reference() -> &'static TestResult {
    static R: OnceLock<TestResult> = OnceLock::new();
    R.get_or_init(|| {
        let s = sample();
        let mut cfg = drained(s, 0.006);
        cfg.vtk_at = vec![0.003];
        run_threads(s, &cfg, 1)
    })
}

/// `short`'s records equal the reference's at the same steps, bit for bit (its final record,
/// written at the stop between two intervals, has no partner and is left out).
fn assert_same_start(short: &TestResult, what: &str) {
    let long = reference();
    let mut compared = 0;
    for x in &short.records {
        match long.records.iter().find(|y| y.step == x.step) {
            Some(y) => {
                assert_eq!(x.values(), y.values(), "{what}: record at step {}", x.step);
                compared += 1;
            }
            None => assert_eq!(
                x.step,
                short.records.last().unwrap().step,
                "{what}: step {} missing from the reference",
                x.step
            ),
        }
    }
    assert!(compared > 3, "{what}: only {compared} records compared");
}

fn rate_for(s: &PreparedSample, i: f64) -> f64 {
    let p = s.world.particles();
    let d = p.mean_diameter();
    i / (d * (2650.0f64 / P0).sqrt())
}

fn drained(s: &PreparedSample, eps: f64) -> MonotonicConfig {
    let mut c = MonotonicConfig::drained(P0, rate_for(s, 5e-4), eps);
    c.records.interval = 200;
    c.quasi_static.max_inertia_number = 1e-3;
    c
}

fn biot(kf: f64, source: VolumeSource) -> Drainage {
    Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: kf },
        config: PorePressureConfig::default(),
        source,
    }
}

fn at(r: &TestResult, eps: f64) -> &Record {
    r.records
        .iter()
        .find(|x| x.eps_a >= eps)
        .expect("strain reached")
}

#[test]
#[ignore = "slow: a second membrane preparation"]
fn membrane_preparation_is_bitwise_reproducible_with_the_same_seed() {
    // A smaller cylinder than the shared sample (same code path, a third of the cost).
    let sp = spec_n(5, 100);
    let a = prepare(&sp).unwrap();
    let b = prepare(&sp).unwrap();
    assert_eq!(a.world.particles(), b.world.particles());
    assert_eq!(a.report, b.report);
    let (ma, mb) = (
        a.boundary.membrane().unwrap().membrane().unwrap(),
        b.boundary.membrane().unwrap().membrane().unwrap(),
    );
    assert_eq!(ma.positions(), mb.positions());
}

#[test]
fn after_consolidation_the_lateral_stress_is_the_cell_pressure_and_the_platens_within_10_percent() {
    let s = sample();
    let r = &s.report;
    // The membrane's lateral stress is its cell pressure: exact.
    assert_eq!(r.stresses[0], P0);
    assert_eq!(r.stresses[1], P0);
    let tol = s.spec.membrane.stress_tolerance;
    for v in &r.stresses[2..] {
        assert!(((v - P0) / P0).abs() <= tol, "platen {v} Pa vs {P0} Pa");
    }
    assert!(r.unbalanced < s.spec.unbalanced_tolerance);
    // Porosity in the 95 % measurement sphere (design §8) is the sample's porosity.
    let m = r
        .measurement_sphere
        .expect("membrane sample measures in the sphere");
    let d = s.boundary.as_dyn().state().lateral_size[0];
    assert!((m.sphere_volume - std::f64::consts::PI / 6.0 * (0.95 * d).powi(3)).abs() < 1e-12);
    assert_eq!(r.porosity, m.porosity);
    assert!(r.void_ratio > 0.4 && r.void_ratio < 1.2, "{r:?}");
    // The Eq. 8 volume includes the wall layer of looser packing, so it is more porous.
    assert!(
        r.boundary_porosity > r.porosity - 0.02,
        "boundary {} sphere {}",
        r.boundary_porosity,
        r.porosity
    );
    eprintln!("{r:?}");
}

fn run_threads(s: &PreparedSample, cfg: &MonotonicConfig, n: usize) -> TestResult {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(|| s.run_monotonic(cfg).unwrap())
}

#[test]
fn drained_on_the_membrane_q_rises_lateral_holds_contracts_first_and_1_and_2_threads_agree() {
    let s = sample();
    let r = reference();
    let two = run_threads(s, &drained(s, 0.002), 2);
    assert_same_start(&two, "2 threads");
    assert_eq!(r.stop, StopReason::TargetStrain);
    assert_eq!(r.boundary, "FlexibleMembrane");
    let first = &r.records[0];
    assert!(first.q.abs() < 0.1 * P0, "q starts at {} Pa", first.q);
    let q1 = at(r, 0.001).q;
    let q5 = at(r, 0.005).q;
    assert!(q1 > 0.05 * P0 && q5 > q1, "q {q1} then {q5}");
    for x in &r.records {
        // Drained: the membrane carries the cell pressure exactly, no pore pressure.
        assert_eq!(x.s_r, P0);
        assert_eq!(x.u, 0.0);
        assert!(x.q_top.is_finite() && x.q_bottom.is_finite());
    }
    let ev = at(r, 0.002).eps_v;
    assert!(ev > 0.0, "eps_v = {ev} at 0.2 %");
    // The laboratory latex adds little to the confinement the grains carry: a few percent
    // from its stretch into the surface voids, tens of pascals from its hoop at 0.6 %
    // (measured: 103.2 to 103.6 kPa over the run).
    let (lo, hi) = r
        .records
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
            (lo.min(x.s_r_grains), hi.max(x.s_r_grains))
        });
    eprintln!("lateral stress on the grains {lo:.0} to {hi:.0} Pa");
    assert!(
        lo > 0.97 * P0 && hi < 1.05 * P0,
        "s_r_grains {lo} to {hi} Pa"
    );
    // The VTK snapshot carries the membrane mesh.
    assert_eq!(r.vtk.len(), 1);
    let text = r.vtk[0].membrane.as_ref().expect("membrane mesh");
    let mesh = vtk::parse_polydata(text).unwrap();
    let m = s.boundary.membrane().unwrap().membrane().unwrap();
    assert_eq!(mesh.points.len(), m.n_nodes());
    assert_eq!(mesh.triangles.len(), m.n_triangles());
    eprintln!(
        "q(0.1%) {q1:.0} q(0.5%) {q5:.0} eps_v(0.2%) {ev:.2e}, last q_top {} q_bottom {}",
        r.records.last().unwrap().q_top,
        r.records.last().unwrap().q_bottom
    );
}

#[test]
fn undrained_biot_with_zero_fluid_modulus_equals_drained_on_the_membrane() {
    let s = sample();
    let mut c = drained(s, 0.002);
    c.drainage = biot(0.0, VolumeSource::Boundary);
    let u = run_threads(s, &c, 1);
    assert_same_start(&u, "K_f = 0");
}

#[test]
fn undrained_biot_on_the_membrane_sets_the_cell_pressure_to_sigma_c_minus_u() {
    let s = sample();
    // Soft enough that u stays below sigma_c in 0.2 % (no clamped target).
    let kf = 2e7;
    for source in [VolumeSource::Boundary, VolumeSource::StrainFit] {
        let mut c = drained(s, 0.002);
        c.drainage = biot(kf, source);
        let r = s.run_monotonic(&c).unwrap();
        for x in &r.records[1..] {
            // The membrane pressure is the effective cell pressure of the step before the
            // record; u changes little within one step.
            let rel = (x.s_r - (P0 - x.u)).abs() / P0;
            assert!(
                rel < 0.01,
                "{source:?}: s_r {} vs sigma_c - u {}",
                x.s_r,
                P0 - x.u
            );
            let eps = match source {
                VolumeSource::Boundary => x.eps_v,
                VolumeSource::StrainFit => x.eps_v_fit,
            };
            let n = x.porosity;
            let expect = kf / n * eps;
            assert!(
                (x.u - expect).abs() <= 0.05 * expect.abs() + 50.0,
                "{source:?}: u {} vs K_f/n eps_v {expect}",
                x.u
            );
        }
        let last = r.records.last().unwrap();
        assert!(last.u.abs() > 0.0);
        eprintln!("{source:?}: u {} eps_v {} q {}", last.u, last.eps_v, last.q);
    }
}

#[test]
#[ignore = "slow: two membrane tests"]
fn a_saved_membrane_sample_reloads_and_gives_the_same_test_bitwise() {
    let s = sample();
    let dir = std::env::temp_dir().join(format!("triaxial-membrane-{}", std::process::id()));
    let path = dir.join("membrane_sample.json");
    s.save(&path).unwrap();
    let back = PreparedSample::load(&path).unwrap();
    assert_eq!(back.world.particles(), s.world.particles());
    assert_eq!(back.report, s.report);
    let (m0, m1) = (
        s.boundary.membrane().unwrap(),
        back.boundary.membrane().unwrap(),
    );
    assert_eq!(
        m0.membrane().unwrap().positions(),
        m1.membrane().unwrap().positions()
    );
    // The reference ran on 1 thread; so does this one (the 2-thread agreement is tested
    // on its own).
    let r1 = run_threads(&back, &drained(&back, 0.002), 1);
    assert_same_start(&r1, "reloaded sample");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn constant_volume_is_refused_on_the_membrane_naming_why() {
    let s = sample();
    let mut c = drained(s, 0.002);
    c.drainage = Drainage::ConstantVolume;
    let e = s.run_monotonic(&c).unwrap_err();
    assert!(
        matches!(e, TriaxialError::Unsupported { .. }) && e.to_string().contains("Drainage::Biot"),
        "{e}"
    );
    // A membrane needs a cylinder, a cylinder needs the membrane.
    let mut b = spec(3);
    b.shape = SpecimenShape::Box {
        width_x: 0.04,
        width_y: 0.04,
        height: 0.06,
    };
    assert!(matches!(
        prepare(&b),
        Err(TriaxialError::InvalidParameter {
            name: "shape (box)",
            ..
        })
    ));
    let mut m = spec(3);
    m.membrane.row_diameters = -1.0;
    assert!(matches!(
        prepare(&m),
        Err(TriaxialError::InvalidParameter {
            name: "membrane.row_diameters",
            ..
        })
    ));
}

#[test]
#[ignore = "slow: a cyclic membrane test"]
fn cyclic_on_the_membrane_follows_the_amplitude_and_the_pore_pressure_stop_fires() {
    let s = sample();
    let (csr, period) = (0.1, 0.01);
    let mut c = CyclicConfig::new(P0, csr, period, 1.0, Drainage::Drained);
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    let r = s.run_cyclic(&c).unwrap();
    assert_eq!(r.stop, StopReason::Cycles);
    let p0 = s.report.stresses.iter().sum::<f64>() / 4.0;
    let q_amp = 2.0 * csr * p0;
    let (qmax, qmin) = r
        .records
        .iter()
        .fold((f64::MIN, f64::MAX), |(a, b), x| (a.max(x.q), b.min(x.q)));
    let (tmax, tmin) = r.records.iter().fold((f64::MIN, f64::MAX), |(a, b), x| {
        (a.max(x.q_top), b.min(x.q_top))
    });
    eprintln!("membrane cyclic: q in [{qmin:.0}, {qmax:.0}], q_top in [{tmin:.0}, {tmax:.0}] for amplitude {q_amp:.0}");
    // The servo cycles the top platen's stress about its consolidated value; on the
    // membrane the bottom platen ends the consolidation a few percent off the top one
    // (tolerance 10 %) and that difference changes during the cycle, so the servoed
    // q_top is what must follow the amplitude about its initial value q0. The mean q
    // follows too, looser: the bottom platen lags the top one by the time the load takes
    // to cross the sample, a larger share of a short period. Measured for a 20.2 kPa
    // amplitude at T = 0.01 s: q_top half range 18.9 kPa, mean q half range 16.4 kPa
    // (at T = 0.02 s: 19.6 and 18.5 kPa).
    let q0 = r.records[0].q_top;
    let half = 0.5 * (tmax - tmin);
    assert!(
        (half - q_amp).abs() < 0.1 * q_amp,
        "half range {half} vs {q_amp}"
    );
    let centre = 0.5 * (tmax + tmin);
    assert!(
        (centre - q0).abs() < 0.1 * q_amp,
        "centre {centre} vs q0 {q0}"
    );
    let mean_half = 0.5 * (qmax - qmin);
    assert!(
        (mean_half - q_amp).abs() < 0.25 * q_amp,
        "mean half range {mean_half} vs {q_amp}"
    );
    for x in &r.records {
        assert_eq!(x.s_r, P0);
    }
    // Undrained (Biot) at a large CSR: the pore pressure ratio stop fires.
    let mut c = CyclicConfig::new(P0, 0.3, period, 20.0, biot(1e9, VolumeSource::Boundary));
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    c.max_pore_pressure_ratio = 0.3;
    let r = s.run_cyclic(&c).unwrap();
    let last = r.records.last().unwrap();
    assert_eq!(r.stop, StopReason::PorePressureRatio, "{last:?}");
    assert!(last.r_u >= 0.3);
    assert!((last.s_r - (P0 - last.u)).abs() < 0.01 * P0);
}

#[test]
fn a_membrane_too_soft_for_the_cell_pressure_fails_with_the_remedy_in_the_message() {
    // 1e4 Pa latex under 100 kPa: the membrane stage diverges at once.
    let mut s = spec_n(3, 150);
    s.membrane.membrane.material.young_modulus = 1e4;
    let e = prepare(&s).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(
        e.contains("stiffer or thicker membrane") && e.contains("smaller time step"),
        "{e}"
    );
}
