//! Soak test of checkpoint and resume: a membrane test is run in a child process, killed
//! (SIGKILL) every few seconds and resumed from its last checkpoint, several times, while
//! the child's memory is sampled; at the end the resumed test's CSV is compared byte for
//! byte with an uninterrupted run's, and the peak resident memory of the legs with each
//! other.
//!
//! ```text
//! cargo run --release --example soak_resume                       # 400-grain membrane to 1 %, up to 6 kills
//! cargo run --release --example soak_resume -- --kills 10 --strain 0.01 --leg-seconds 20
//! ```
//!
//! Prints one line per leg (`leg=<k> records=<n> peak_rss_mb=<f> rss_last_mb=<f>`), the
//! uninterrupted run's peak memory (also a child process) and a verdict; exits 1 if the CSV
//! differs or a leg's peak memory exceeds the uninterrupted run's by more than 10 %. Linux
//! only (it reads /proc).

use boundary_conditions::BoundaryKind;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use triaxial::checkpoint::{Checkpoint, CheckpointConfig, RunOptions, TestPlan};
use triaxial::config::{fail, DrainedCompareConfig};
use triaxial::{MonotonicConfig, PreparedSample};

/// The value of `--key` in `args`, parsed, or `default`.
fn arg<T: std::str::FromStr>(args: &[String], key: &str, default: T) -> T {
    match args.iter().position(|a| a == key) {
        Some(k) => args
            .get(k + 1)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| fail(key, "needs a value")),
        None => default,
    }
}

/// The run's outputs: the CSV `<name>.csv` and a checkpoint `<name>.checkpoint.json` every
/// 5 records (the uninterrupted run writes its own too, so the memory of the two compares
/// like with like).
fn options(dir: &Path, name: &str) -> RunOptions {
    RunOptions {
        csv: Some(dir.join(format!("{name}.csv"))),
        csv_comments: vec!["soak_resume".into()],
        checkpoint: Some(CheckpointConfig::every_records(
            dir.join(format!("{name}.checkpoint.json")),
            5,
        )),
        label: "soak".into(),
        final_sample: None,
    }
}

/// Resident and peak resident memory of `pid` \[MB\] from /proc.
fn rss_mb(pid: u32) -> Option<(f64, f64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| -> Option<f64> {
        let line = text.lines().find(|l| l.starts_with(name))?;
        let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb / 1024.0)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

fn child(dir: &Path, mode: &str) {
    let opts = options(dir, if mode == "--whole" { "whole" } else { "soak" });
    let r = if mode == "--resume" {
        Checkpoint::load(&dir.join("soak.checkpoint.json")).and_then(|cp| cp.resume(&opts))
    } else {
        let s =
            PreparedSample::load(&dir.join("sample.json")).unwrap_or_else(|e| fail("sample", e));
        let plan: TestPlan = serde_json::from_str(
            &std::fs::read_to_string(dir.join("plan.json")).unwrap_or_else(|e| fail("plan", e)),
        )
        .unwrap_or_else(|e| fail("plan", e));
        s.run_with(&plan, &opts)
    };
    r.unwrap_or_else(|e| fail("test", e));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(arg(&args, "--out", "out/soak_resume".to_string()));
    if args.iter().any(|a| a == "--child") {
        let mode = ["--fresh", "--resume", "--whole"]
            .into_iter()
            .find(|m| args.iter().any(|a| a == m))
            .unwrap_or_else(|| fail("--child", "needs --fresh, --resume or --whole"));
        child(&dir, mode);
        return;
    }
    let kills: usize = arg(&args, "--kills", 6);
    let leg = Duration::from_secs_f64(arg(&args, "--leg-seconds", 10.0));
    let strain: f64 = arg(&args, "--strain", 0.01);
    let n: usize = arg(&args, "--n", 400);
    triaxial::check_writable_dir(&dir).unwrap_or_else(|e| fail("--out", e));

    let cfg = DrainedCompareConfig {
        n: Some(n),
        ..Default::default()
    };
    let spec = cfg.spec(BoundaryKind::FlexibleMembrane);
    let t = Instant::now();
    let s = triaxial::prepare(&spec).unwrap_or_else(|e| fail("preparation", e));
    println!(
        "prepared {n} grains in a membrane in {:.0} s (e0 {:.3})",
        t.elapsed().as_secs_f64(),
        s.report.void_ratio
    );
    let p = s.world.particles();
    let d = p.mean_diameter();
    let rate = 1e-4 / (d * (spec.grain_density / cfg.cell_pressure).sqrt());
    let mut mc = MonotonicConfig::drained(cfg.cell_pressure, rate, strain);
    mc.records.interval = 200;
    mc.quasi_static.max_inertia_number = 1.5e-4;
    let plan = TestPlan::Monotonic(mc);
    s.save(&dir.join("sample.json"))
        .unwrap_or_else(|e| fail("sample", e));
    std::fs::write(
        dir.join("plan.json"),
        serde_json::to_string(&plan).unwrap_or_else(|e| fail("plan", e)),
    )
    .unwrap_or_else(|e| fail("plan", e));
    let _ = std::fs::remove_file(dir.join("soak.checkpoint.json"));

    let exe = std::env::current_exe().unwrap_or_else(|e| fail("exe", e));
    let t = Instant::now();
    let mut legs = Vec::new();
    for k in 0..=kills {
        let mode = if dir.join("soak.checkpoint.json").exists() {
            "--resume"
        } else {
            "--fresh"
        };
        // The last leg runs to the end.
        let l = run_leg(&exe, &dir, mode, (k < kills).then_some(leg));
        println!(
            "leg={k} records={} peak_rss_mb={:.1} rss_last_mb={:.1} ({})",
            l.records,
            l.peak,
            l.last,
            if l.finished { "finished" } else { "killed" }
        );
        let done = l.finished;
        legs.push(l);
        if done {
            break;
        }
    }
    let soak_s = t.elapsed().as_secs_f64();
    if !legs.last().is_some_and(|l| l.finished) {
        fail("soak", "the test did not finish in its last leg");
    }
    let t = Instant::now();
    let whole = run_leg(&exe, &dir, "--whole", None);
    println!(
        "soak {soak_s:.0} s in {} legs; uninterrupted run {:.0} s, peak_rss_mb={:.1}",
        legs.len(),
        t.elapsed().as_secs_f64(),
        whole.peak
    );
    let same =
        std::fs::read(dir.join("soak.csv")).ok() == std::fs::read(dir.join("whole.csv")).ok();
    let peak = legs.iter().map(|l| l.peak).fold(0.0, f64::max);
    let growth = peak / whole.peak.max(1e-9) - 1.0;
    println!(
        "csv_identical={same} peak_rss_against_uninterrupted={:+.1}% (largest leg peak against the uninterrupted run's)",
        100.0 * growth
    );
    if !same || growth > 0.10 {
        std::process::exit(1);
    }
}

/// One child process: its memory and how it ended.
struct Leg {
    records: usize,
    /// Peak resident memory \[MB\].
    peak: f64,
    /// Resident memory at the last sample \[MB\].
    last: f64,
    finished: bool,
}

/// Runs the child in `mode` (`--fresh`, `--resume` or `--whole`), sampling its memory every
/// 200 ms, killed (SIGKILL) after `limit` if it has not finished.
fn run_leg(exe: &Path, dir: &Path, mode: &str, limit: Option<Duration>) -> Leg {
    let mut c = std::process::Command::new(exe)
        .args(["--child", mode, "--out"])
        .arg(dir)
        .spawn()
        .unwrap_or_else(|e| fail("spawn", e));
    let start = Instant::now();
    let (mut last, mut peak, mut finished) = (0.0, 0.0, false);
    while limit.is_none_or(|l| start.elapsed() < l) {
        if c.try_wait().unwrap_or_else(|e| fail("wait", e)).is_some() {
            finished = true;
            break;
        }
        if let Some((rss, hwm)) = rss_mb(c.id()) {
            last = rss;
            peak = f64::max(peak, hwm);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    if !finished {
        c.kill().unwrap_or_else(|e| fail("kill", e));
    }
    let _ = c.wait();
    let csv = if mode == "--whole" {
        "whole.csv"
    } else {
        "soak.csv"
    };
    let records = std::fs::read_to_string(dir.join(csv))
        .ok()
        .and_then(|t| triaxial::read_csv(&t).ok())
        .map_or(0, |r| r.len());
    Leg {
        records,
        peak,
        last,
        finished,
    }
}
