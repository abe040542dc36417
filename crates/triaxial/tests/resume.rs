//! Checkpoint and resume mid-test: a test process is killed with SIGKILL after it wrote a
//! checkpoint, the test is resumed from it, and the resumed run's records, result, CSV and
//! final sample equal the uninterrupted run's byte for byte. On the rigid box (drained),
//! the periodic cell (undrained, Biot), the membrane (undrained) and a cyclic undrained
//! test on the rigid box.
//!
//! The killed process is this test binary run again with `RESUME_CHILD_JOB` naming a job
//! file; its only test that acts on it is `child_runs_the_job_named_in_the_environment`.

use boundary_conditions::BoundaryKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use triaxial::checkpoint::{Checkpoint, CheckpointConfig, RunOptions, TestPlan};
use triaxial::*;
use undrained_biot::PorePressureConfig;

const P0: f64 = 100e3;
const JOB: &str = "RESUME_CHILD_JOB";

fn box_spec(kind: BoundaryKind, n: usize) -> SampleSpec {
    let shape = SpecimenShape::Box {
        width_x: 0.04,
        width_y: 0.04,
        height: 0.06,
    };
    let mut s = SampleSpec::new(kind, shape, n, P0);
    s.preparation_friction = 0.3;
    s.shear_law = s.shear_law.with_friction(0.5);
    s.shear_law = s.shear_law.with_rolling_friction(0.1);
    s.seed = 11;
    s
}

fn membrane_spec() -> SampleSpec {
    let shape = SpecimenShape::Cylinder {
        diameter: 0.04,
        height: 0.06,
    };
    let mut s = SampleSpec::new(BoundaryKind::FlexibleMembrane, shape, 200, P0);
    s.preparation_friction = 0.3;
    s.shear_law = s.shear_law.with_friction(0.5);
    s.shear_law = s.shear_law.with_rolling_friction(0.0);
    s.seed = 5;
    s
}

fn rate_for(s: &PreparedSample, i: f64) -> f64 {
    let p = s.world.particles();
    let d = p.mean_diameter();
    i / (d * (2650.0f64 / P0).sqrt())
}

fn biot(kf: f64) -> Drainage {
    Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: kf },
        config: PorePressureConfig {
            back_pressure: 200e3,
            ..PorePressureConfig::default()
        },
        source: VolumeSource::Boundary,
    }
}

fn monotonic(s: &PreparedSample, eps: f64, drainage: Drainage) -> TestPlan {
    let mut c = MonotonicConfig::drained(P0, rate_for(s, 1e-3), eps);
    c.drainage = drainage;
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    c.vtk_at = vec![0.0, 0.5 * eps];
    TestPlan::Monotonic(c)
}

/// What the killed process runs.
#[derive(Serialize, Deserialize)]
struct Job {
    sample: PathBuf,
    plan: TestPlan,
    csv: PathBuf,
    checkpoint: PathBuf,
    every_records: u64,
}

fn options(csv: &Path, checkpoint: Option<(&Path, u64)>, final_sample: &Path) -> RunOptions {
    RunOptions {
        csv: Some(csv.to_path_buf()),
        csv_comments: vec!["resume test".into()],
        checkpoint: checkpoint.map(|(p, k)| CheckpointConfig::every_records(p, k)),
        label: "resume test".into(),
        final_sample: Some(final_sample.to_path_buf()),
    }
}

#[test]
fn child_runs_the_job_named_in_the_environment() {
    let Ok(job) = std::env::var(JOB) else {
        return;
    };
    let job: Job = serde_json::from_str(&std::fs::read_to_string(job).unwrap()).unwrap();
    let s = PreparedSample::load(&job.sample).unwrap();
    let opts = options(
        &job.csv,
        Some((&job.checkpoint, job.every_records)),
        &job.csv.with_extension("final.json"),
    );
    s.run_with(&job.plan, &opts).unwrap();
}

fn csv_rows(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| read_csv(&t).map_or(0, |r| r.len()))
        .unwrap_or(0)
}

/// Runs `plan` on `sample` uninterrupted, then in a child process killed (SIGKILL) after
/// its first checkpoint, resumes, and compares everything.
fn assert_kill_and_resume_is_bitwise(name: &str, sample: &PreparedSample, plan: TestPlan) {
    let dir = std::env::temp_dir().join(format!("triaxial-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let sample_file = dir.join("sample.json");
    sample.save(&sample_file).unwrap();

    let t = Instant::now();
    let whole_csv = dir.join("whole.csv");
    let whole_final = dir.join("whole.final.json");
    let whole = sample
        .run_with(&plan, &options(&whole_csv, None, &whole_final))
        .unwrap();
    let whole_s = t.elapsed().as_secs_f64();

    let csv = dir.join("killed.csv");
    let checkpoint = dir.join("killed.checkpoint.json");
    let job = Job {
        sample: sample_file,
        plan: plan.clone(),
        csv: csv.clone(),
        checkpoint: checkpoint.clone(),
        every_records: 3,
    };
    let job_file = dir.join("job.json");
    std::fs::write(&job_file, serde_json::to_string(&job).unwrap()).unwrap();
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_runs_the_job_named_in_the_environment",
            "--nocapture",
        ])
        .env(JOB, &job_file)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !checkpoint.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "{name}: the child ended before writing a checkpoint"
        );
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "{name}: no checkpoint"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "{name}: the child finished before the kill ({whole_s:.1} s run): lengthen the test"
    );
    let streamed = csv_rows(&csv);
    let cp = Checkpoint::load(&checkpoint).unwrap();
    let at = cp.records().len();
    assert!(
        at >= 3 && at < whole.records.len(),
        "{name}: checkpoint after {at} of {} records",
        whole.records.len()
    );
    assert!(streamed >= at, "{name}: the stream lost records");
    assert_eq!(cp.label(), "resume test");
    assert_eq!(cp.plan(), &plan);
    let resumed_final = dir.join("killed.final.json");
    let resumed = cp
        .resume(&options(&csv, Some((&checkpoint, 3)), &resumed_final))
        .unwrap();
    eprintln!(
        "{name}: killed after {streamed} streamed records, resumed from record {at} of {}; stop {:?}",
        whole.records.len(),
        resumed.stop
    );
    assert_eq!(
        to_csv(&resumed.records, &[]),
        to_csv(&whole.records, &[]),
        "{name}: records differ"
    );
    assert_eq!(resumed, whole, "{name}: results differ");
    assert_eq!(
        std::fs::read(&csv).unwrap(),
        std::fs::read(&whole_csv).unwrap(),
        "{name}: the resumed CSV is not the uninterrupted one"
    );
    assert_eq!(
        std::fs::read(&resumed_final).unwrap(),
        std::fs::read(&whole_final).unwrap(),
        "{name}: the final states differ"
    );
    assert!(
        !checkpoint.exists(),
        "{name}: checkpoint left after the end"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_killed_drained_rigid_box_test_resumes_from_its_checkpoint_to_the_same_bits() {
    let s = prepare(&box_spec(BoundaryKind::RigidBox, 200)).unwrap();
    let plan = monotonic(&s, 0.02, Drainage::Drained);
    assert_kill_and_resume_is_bitwise("rigid-drained", &s, plan);
}

#[test]
#[ignore = "slow: a periodic test run three times"]
fn a_killed_undrained_periodic_test_resumes_from_its_checkpoint_to_the_same_bits() {
    let s = prepare(&box_spec(BoundaryKind::PeriodicCell, 300)).unwrap();
    let plan = monotonic(&s, 0.02, biot(2e8));
    assert_kill_and_resume_is_bitwise("periodic-undrained", &s, plan);
}

#[test]
#[ignore = "slow: a membrane test run three times"]
fn a_killed_undrained_membrane_test_resumes_from_its_checkpoint_to_the_same_bits() {
    let s = prepare(&membrane_spec()).unwrap();
    let plan = monotonic(&s, 0.004, biot(2e8));
    assert_kill_and_resume_is_bitwise("membrane-undrained", &s, plan);
}

#[test]
fn a_killed_cyclic_undrained_test_resumes_from_its_checkpoint_to_the_same_bits() {
    let s = prepare(&box_spec(BoundaryKind::RigidBox, 200)).unwrap();
    let mut c = CyclicConfig::new(P0, 0.15, 0.01, 2.0, biot(2e8));
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    assert_kill_and_resume_is_bitwise("rigid-cyclic", &s, TestPlan::Cyclic(c));
}
