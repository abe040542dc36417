//! The tests of the three experiment examples as functions, so that `drained_compare`,
//! `undrained_monotonic`, `undrained_cyclic` and `paper_figures` run them one way: each
//! test streams `<out>/<name>.csv`, writes checkpoints, continues a `resume` checkpoint,
//! reads back the tests finished before it, and writes its VTK snapshots beside the CSV.
//! They print the same progress lines the examples always printed (this is the examples'
//! layer); the tables and plots are the callers'.

use super::{
    prepare_or_reuse, prepare_undrained_sample, DrainedCompareConfig, ExampleTests, TestStatus,
    UndrainedCyclicConfig, UndrainedMonotonicConfig,
};
use crate::checkpoint::TestPlan;
use crate::error::TriaxialError;
use crate::protocol::{
    CyclicConfig, Drainage, Fluid, InertiaPolicy, MonotonicConfig, StopReason, TestResult,
};
use crate::sample::{PorosityMeasure, PreparedSample, VoidRatioTarget};
use boundary_conditions::BoundaryKind;
use std::path::{Path, PathBuf};
use std::time::Instant;
use undrained_biot::PorePressureConfig;

/// An error of one step of an example's run: what was being done (`"RigidBox: preparation
/// failed"`, `"kf_8e8"`) and the error.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {error}")]
pub struct RunError {
    /// The step that failed, as the examples name it in their messages.
    pub what: String,
    /// The error.
    #[source]
    pub error: TriaxialError,
}

fn at(what: impl Into<String>) -> impl FnOnce(TriaxialError) -> RunError {
    let what = what.into();
    move |error| RunError { what, error }
}

/// One test of an example run.
#[derive(Debug, Clone)]
pub struct TestRun {
    /// The test's name; its records are in [`Self::csv`] (`<out>/<name>.csv`).
    pub name: String,
    /// Its result (for a test read back from its CSV: the records, [`StopReason::TargetStrain`],
    /// no warnings or snapshots).
    pub result: TestResult,
    /// Void ratio of the sample at the start \[-\]: as its preparation measured it (for
    /// `drained_compare`, as `porosity_measure` sets it; `NaN` for a test read back from an
    /// undrained example) and from the boundary's volume (the membrane's Eq. 8 volume).
    pub e0: [f64; 2],
    /// Wall time of the preparation \[s\]: 0 when the sample was loaded from the samples
    /// folder, shared with an earlier test, or the test was read back or resumed.
    pub prepare_s: f64,
    /// Wall time of the test itself \[s\] (0 when read back).
    pub shear_s: f64,
    /// World step of the checkpoint the test continued from, if it was resumed.
    pub resumed_at: Option<u64>,
    /// The test's CSV file.
    pub csv: PathBuf,
    /// `true` when the test was read back from its CSV (it finished before the checkpoint
    /// the run resumed from).
    pub read_back: bool,
}

/// A test result from records read back from a finished test's CSV.
fn read_back_result(records: Vec<crate::Record>) -> TestResult {
    TestResult {
        boundary: String::new(),
        stop: StopReason::TargetStrain,
        max_inertia_number: records.iter().map(|x| x.inertia).fold(0.0, f64::max),
        records_above_inertia_cap: 0,
        warnings: Vec::new(),
        vtk: Vec::new(),
        records,
    }
}

/// Writes the test's VTK snapshots beside its CSV: `<name>_<k>.vtk` (and
/// `<name>_membrane_<k>.vtk`).
fn write_vtk(out: &Path, name: &str, r: &TestResult) -> Result<(), RunError> {
    for (k, snap) in r.vtk.iter().enumerate() {
        let path = out.join(format!("{name}_{k}.vtk"));
        crate::vtk::write_file(&path, &snap.text).map_err(at("vtk"))?;
        if let Some(m) = &snap.membrane {
            let path = out.join(format!("{name}_membrane_{k}.vtk"));
            crate::vtk::write_file(&path, m).map_err(at("vtk"))?;
        }
    }
    Ok(())
}

/// The file name (and test name) of a boundary's column in `drained_compare`.
pub fn column_name(kind: BoundaryKind) -> &'static str {
    match kind {
        BoundaryKind::RigidBox => "rigid_box",
        BoundaryKind::PeriodicCell => "periodic_cell",
        BoundaryKind::FlexibleMembrane => "flexible_membrane",
    }
}

/// The drained test of `drained_compare` on a prepared sample: the strain rate of inertia
/// number `inertia` for the sample's mean grain, records every `record_interval` steps
/// (default 1,000) with a strain fit every `fit_interval` (default 10), the inertia cap 1.5
/// `inertia`, VTK snapshots at `vtk_at` (default: the start, half way and the end).
pub fn drained_compare_test(
    cfg: &DrainedCompareConfig,
    sample: &PreparedSample,
) -> MonotonicConfig {
    let d = sample.world.particles().mean_diameter();
    let rate = cfg.inertia / (d * (sample.spec.grain_density / cfg.cell_pressure).sqrt());
    let mut mc = MonotonicConfig::drained(cfg.cell_pressure, rate, cfg.strain);
    mc.progress = true;
    mc.records.interval = cfg.record_interval.unwrap_or(1000);
    mc.records.fit_interval = cfg.fit_interval.unwrap_or(mc.records.fit_interval);
    mc.quasi_static.max_inertia_number = cfg.inertia * 1.5;
    mc.time_step_safety = cfg.time_step_safety;
    mc.local_damping = cfg.local_damping;
    mc.skin_radii = cfg.skin_radii;
    mc.vtk_at = cfg
        .vtk_at
        .clone()
        .unwrap_or_else(|| vec![0.0, 0.5 * cfg.strain, cfg.strain]);
    mc
}

/// Runs `drained_compare`'s columns (one test per boundary of `cfg.boundaries`, named by
/// [`column_name`]) and returns them in order. Prints each column's preparation and test as
/// the example does.
///
/// Errors: [`RunError`] naming the column and the step (output folder, `--resume`,
/// preparation, test, VTK).
pub fn run_drained_compare(cfg: &DrainedCompareConfig) -> Result<Vec<TestRun>, RunError> {
    let out = PathBuf::from(&cfg.out);
    let sigma_c = cfg.cell_pressure;
    let n = cfg.spec(BoundaryKind::RigidBox).sizing;
    let names: Vec<String> = cfg
        .boundaries
        .iter()
        .map(|&k| column_name(k).into())
        .collect();
    let mut tests = ExampleTests::new(&out, names, cfg.checkpoint_minutes, cfg.resume.as_deref())
        .map_err(at("drained_compare"))?;
    let mut runs = Vec::new();
    for &kind in &cfg.boundaries {
        let name = column_name(kind);
        let csv = tests.csv(name);
        let status = tests
            .status(name)
            .map_err(at(format!("{kind:?}: --resume")))?;
        let mut resumed_at = None;
        let read_back = matches!(status, TestStatus::Done(_));
        let (r, e0, prepare_s, shear_s) = match status {
            TestStatus::Done(records) => {
                println!(
                    "{kind:?}: finished before the checkpoint; {} records read back from {}",
                    records.len(),
                    csv.display()
                );
                let mut r = read_back_result(records);
                r.boundary = format!("{kind:?}");
                let first = r.records[0];
                let e0 = match cfg.porosity_measure {
                    PorosityMeasure::Paper => first.void_ratio,
                    _ => first.void_ratio_sphere,
                };
                (r, [e0, first.void_ratio], 0.0, 0.0)
            }
            TestStatus::Resume => {
                let (_, report) = tests.resumed_sample().expect("a checkpoint to resume");
                let e_volume = report.boundary_porosity / (1.0 - report.boundary_porosity);
                let e0 = [report.void_ratio, e_volume];
                println!(
                    "{kind:?}: resuming from {}",
                    cfg.resume.as_deref().unwrap_or("")
                );
                resumed_at = tests.resumed_step();
                let t = Instant::now();
                let r = tests
                    .resume(name)
                    .map_err(at(format!("{kind:?}: test failed")))?;
                (r, e0, 0.0, t.elapsed().as_secs_f64())
            }
            TestStatus::Fresh => {
                let t = Instant::now();
                let spec = cfg.spec(kind);
                let samples = cfg.samples.as_ref().map(PathBuf::from);
                let (s, note) = prepare_or_reuse(
                    &spec,
                    &VoidRatioTarget::new(cfg.e0, cfg.preparation.e0_tolerance, 0.02, 0.5, 6),
                    true,
                    cfg.nearest,
                    samples.as_deref(),
                )
                .map_err(at(format!("{kind:?}: preparation failed")))?;
                let prepare_s = if note.contains("; loaded from ") {
                    0.0
                } else {
                    t.elapsed().as_secs_f64()
                };
                println!(
                    "{kind:?}: prepared in {:.0} s: {note}",
                    t.elapsed().as_secs_f64()
                );
                if let Some(m) = s.report.measurement_sphere {
                    println!(
                        "{kind:?}: void ratio {:.3} in the 95 % measurement sphere ({} grains reach it), {:.3} from the {} volume; stresses x {:.1}, y {:.1}, top {:.1}, bottom {:.1} kPa",
                        m.void_ratio,
                        m.n_intersecting,
                        s.report.boundary_porosity / (1.0 - s.report.boundary_porosity),
                        if kind == BoundaryKind::FlexibleMembrane { "Eq. 8" } else { "boundary" },
                        s.report.stresses[0] / 1e3,
                        s.report.stresses[1] / 1e3,
                        s.report.stresses[2] / 1e3,
                        s.report.stresses[3] / 1e3
                    );
                }
                if let Some(pi) = s.membrane_penetration_number().map_err(at("grading"))? {
                    println!("{kind:?}: membrane penetration number p d50 / (E t) = {pi:.2} (laboratory, Toyoura in 0.3 mm latex at 400 kPa: 0.19)");
                    if let Some(w) = crate::membrane::penetration_warning(pi) {
                        println!("{kind:?}: {w}");
                    }
                    if let Some(w) = crate::membrane::damping_warning(&cfg.membrane.inertia) {
                        println!("{kind:?}: {w}");
                    }
                }
                let mc = drained_compare_test(cfg, &s);
                let comments = vec![format!(
                    "drained_compare {kind:?}: {n:?}, sigma_c {sigma_c} Pa, rate {} 1/s, {note}",
                    mc.axial_strain_rate
                )];
                let t = Instant::now();
                let r = tests
                    .run(name, &s, &TestPlan::Monotonic(mc), comments)
                    .map_err(at(format!("{kind:?}: test failed")))?;
                let e_volume = s.report.boundary_porosity / (1.0 - s.report.boundary_porosity);
                (
                    r,
                    [s.report.void_ratio, e_volume],
                    prepare_s,
                    t.elapsed().as_secs_f64(),
                )
            }
        };
        println!(
            "{kind:?}: sheared in {shear_s:.0} s ({} records, stop {:?})",
            r.records.len(),
            r.stop
        );
        for w in &r.warnings {
            println!("{kind:?}: warning: {w}");
        }
        write_vtk(&out, name, &r)?;
        runs.push(TestRun {
            name: name.into(),
            result: r,
            e0,
            prepare_s,
            shear_s,
            resumed_at,
            csv,
            read_back,
        });
    }
    Ok(runs)
}

/// The test name of an undrained test at fluid modulus `kf` \[Pa\] (`kf_8e8`, `kf_2e9`).
pub fn fluid_case_name(kf: f64) -> String {
    format!("kf_{kf:e}").replace('.', "_")
}

/// The tests of `undrained_monotonic`, in order: `drained` when asked for, one per fluid
/// modulus ([`fluid_case_name`]), then `constant_volume` when asked for on a rigid box or a
/// periodic cell (a membrane cannot hold a volume).
pub fn undrained_monotonic_cases(cfg: &UndrainedMonotonicConfig) -> Vec<(String, Drainage)> {
    let mut cases = Vec::new();
    if cfg.drained {
        cases.push(("drained".to_string(), Drainage::Drained));
    }
    cases.extend(cfg.fluid_moduli.iter().map(|&kf| {
        (
            fluid_case_name(kf),
            Drainage::Biot {
                fluid: Fluid::Constant { bulk_modulus: kf },
                config: PorePressureConfig {
                    back_pressure: cfg.back_pressure,
                    ..Default::default()
                },
                source: cfg.volume_source,
            },
        )
    }));
    if cfg.constant_volume && cfg.boundary != BoundaryKind::FlexibleMembrane {
        cases.push(("constant_volume".into(), Drainage::ConstantVolume));
    }
    cases
}

/// The undrained examples' loop: each test of `plans` (name, its plan and CSV comment
/// from the sample and its note) on one sample, prepared by `prepare` when the first test
/// that runs needs it (not when every test is read back or resumed); `report` prints what
/// the example prints after each test.
fn run_on_one_sample(
    mut tests: ExampleTests,
    resume: Option<&str>,
    names: Vec<String>,
    prepare: impl Fn() -> Result<(PreparedSample, String), RunError>,
    plan: impl Fn(&str, &PreparedSample, &str) -> (TestPlan, Vec<String>),
    report: impl Fn(&str, &TestResult, &Path) -> Result<(), RunError>,
) -> Result<Vec<TestRun>, RunError> {
    let mut sample: Option<(PreparedSample, String)> = None;
    let mut runs = Vec::new();
    for name in names {
        let status = tests
            .status(&name)
            .map_err(at(format!("{name}: --resume")))?;
        let t = Instant::now();
        let mut prepare_s = 0.0;
        let mut resumed_at = None;
        let r = match status {
            TestStatus::Done(records) => {
                println!(
                    "{name}: finished before the checkpoint; {} records read back",
                    records.len()
                );
                let csv = tests.csv(&name);
                runs.push(TestRun {
                    name,
                    e0: [f64::NAN, records[0].void_ratio],
                    result: read_back_result(records),
                    prepare_s: 0.0,
                    shear_s: 0.0,
                    resumed_at: None,
                    csv,
                    read_back: true,
                });
                continue;
            }
            TestStatus::Resume => {
                println!("{name}: resuming from {}", resume.unwrap_or(""));
                resumed_at = tests.resumed_step();
                tests.resume(&name).map_err(at(name.clone()))?
            }
            TestStatus::Fresh => {
                if sample.is_none() {
                    let p = Instant::now();
                    let (s, note) = prepare()?;
                    if !note.contains("; loaded from ") {
                        prepare_s = p.elapsed().as_secs_f64();
                    }
                    sample = Some((s, note));
                }
                let (s, note) = sample.as_ref().expect("prepared above");
                let (plan, comments) = plan(&name, s, note);
                tests
                    .run(&name, s, &plan, comments)
                    .map_err(at(name.clone()))?
            }
        };
        report(&name, &r, &tests.csv(&name))?;
        let e0 = sample.as_ref().map_or([f64::NAN; 2], |(s, _)| {
            [
                s.report.void_ratio,
                s.report.boundary_porosity / (1.0 - s.report.boundary_porosity),
            ]
        });
        runs.push(TestRun {
            csv: tests.csv(&name),
            name,
            result: r,
            e0,
            prepare_s,
            shear_s: t.elapsed().as_secs_f64() - prepare_s,
            resumed_at,
            read_back: false,
        });
    }
    Ok(runs)
}

/// Runs the tests of `undrained_monotonic` ([`undrained_monotonic_cases`]) on one sample
/// (prepared, or loaded from the samples folder, when the first test needs it) and returns
/// them in order.
///
/// Errors: [`RunError`] naming the test and the step.
pub fn run_undrained_monotonic(cfg: &UndrainedMonotonicConfig) -> Result<Vec<TestRun>, RunError> {
    if let Some(w) = crate::protocol::coupling_interval_warning(
        cfg.volume_source,
        cfg.fit_interval
            .unwrap_or(crate::RecordConfig::default().fit_interval),
    ) {
        println!("{w}");
    }
    let out = PathBuf::from(&cfg.out);
    let sigma_c = cfg.cell_pressure;
    let spec = cfg.spec();
    let cases = undrained_monotonic_cases(cfg);
    let names: Vec<String> = cases.iter().map(|(n, _)| n.clone()).collect();
    let tests = ExampleTests::new(
        &out,
        names.clone(),
        cfg.checkpoint_minutes,
        cfg.resume.as_deref(),
    )
    .map_err(at("undrained_monotonic"))?;
    let prepare = || {
        prepare_undrained_sample(
            &spec,
            cfg.e0,
            cfg.preparation.e0_tolerance,
            cfg.nearest,
            cfg.samples.as_deref(),
        )
        .map_err(at("preparation failed"))
    };
    let plan = |name: &str, s: &PreparedSample, note: &str| {
        let drainage = cases
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, d)| *d)
            .expect("a case of this run");
        let p = s.world.particles();
        let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / p.len() as f64;
        let rate = cfg.inertia / (d * (spec.grain_density / sigma_c).sqrt());
        let mut mc = MonotonicConfig::drained(sigma_c, rate, cfg.strain);
        mc.drainage = drainage;
        mc.progress = true;
        mc.records.interval = 1000;
        mc.records.fit_interval = cfg.fit_interval.unwrap_or(mc.records.fit_interval);
        if cfg.limit_rate {
            mc.quasi_static.max_inertia_number = cfg.inertia;
            mc.quasi_static.policy = InertiaPolicy::LimitRate;
        } else {
            mc.quasi_static.max_inertia_number = 1.5 * cfg.inertia;
        }
        mc.vtk_at = vec![0.5 * cfg.strain, cfg.strain];
        mc.time_step_safety = cfg.time_step_safety;
        mc.local_damping = cfg.local_damping;
        mc.skin_radii = cfg.skin_radii;
        let comments = vec![format!(
            "undrained_monotonic {name} in {:?}, sigma_c {sigma_c} Pa, back pressure {} Pa, volume source {:?}, {note}",
            cfg.boundary, cfg.back_pressure, cfg.volume_source
        )];
        (TestPlan::Monotonic(mc), comments)
    };
    let report = |name: &str, r: &TestResult, csv: &Path| {
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        write_vtk(&out, name, r)?;
        println!(
            "{name}: stop {:?}; CSV written to {}",
            r.stop,
            csv.display()
        );
        Ok(())
    };
    run_on_one_sample(tests, cfg.resume.as_deref(), names, prepare, plan, report)
}

/// The cyclic test of `undrained_cyclic` at fluid modulus `kf` \[Pa\]: `cfg`'s CSR, period
/// and cycle count, records every 500 steps, the inertia cap 1e-3.
pub fn undrained_cyclic_test(cfg: &UndrainedCyclicConfig, kf: f64) -> CyclicConfig {
    let drainage = Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: kf },
        config: PorePressureConfig {
            back_pressure: cfg.back_pressure,
            ..Default::default()
        },
        source: cfg.volume_source,
    };
    let mut cc = CyclicConfig::new(cfg.cell_pressure, cfg.csr, cfg.period, cfg.cycles, drainage);
    cc.progress = true;
    cc.records.interval = 500;
    cc.quasi_static.max_inertia_number = 1e-3;
    cc.time_step_safety = cfg.time_step_safety;
    cc.local_damping = cfg.local_damping;
    cc.skin_radii = cfg.skin_radii;
    cc
}

/// Runs the tests of `undrained_cyclic` (one per fluid modulus, [`fluid_case_name`]) on one
/// sample and returns them in order. Prints each test's stop as the example does.
///
/// Errors: [`RunError`] naming the test and the step.
pub fn run_undrained_cyclic(cfg: &UndrainedCyclicConfig) -> Result<Vec<TestRun>, RunError> {
    let out = PathBuf::from(&cfg.out);
    let spec = cfg.spec();
    let names: Vec<String> = cfg
        .fluid_moduli
        .iter()
        .map(|&kf| fluid_case_name(kf))
        .collect();
    let tests = ExampleTests::new(
        &out,
        names.clone(),
        cfg.checkpoint_minutes,
        cfg.resume.as_deref(),
    )
    .map_err(at("undrained_cyclic"))?;
    let prepare = || {
        prepare_undrained_sample(
            &spec,
            cfg.e0,
            cfg.preparation.e0_tolerance,
            cfg.nearest,
            cfg.samples.as_deref(),
        )
        .map_err(at("preparation failed"))
    };
    let plan = |name: &str, _: &PreparedSample, note: &str| {
        let kf = cfg
            .fluid_moduli
            .iter()
            .copied()
            .find(|&kf| fluid_case_name(kf) == name)
            .expect("a fluid modulus of this run");
        let comments = vec![format!(
            "undrained_cyclic {name} in {:?}, CSR {}, period {} s, back pressure {} Pa, {note}",
            cfg.boundary, cfg.csr, cfg.period, cfg.back_pressure
        )];
        (TestPlan::Cyclic(undrained_cyclic_test(cfg, kf)), comments)
    };
    let report = |name: &str, r: &TestResult, csv: &Path| {
        let last = r.records.last().expect("records");
        println!(
            "{name}: stopped by {:?} after {:.2} cycles: r_u = {:.3}, p' = {:.1} kPa, eps_a = {:.3} %, q_top {:.1} / q_bottom {:.1} kPa, max I {:.1e}",
            r.stop,
            last.cycle,
            last.r_u,
            last.p_eff / 1e3,
            100.0 * last.eps_a,
            last.q_top / 1e3,
            last.q_bottom / 1e3,
            r.max_inertia_number
        );
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        println!("{name}: CSV written to {}", csv.display());
        Ok(())
    };
    run_on_one_sample(tests, cfg.resume.as_deref(), names, prepare, plan, report)
}
