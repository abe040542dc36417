//! Soak test of checkpoint and resume: a membrane test is run in a child process, killed
//! (SIGKILL) every few seconds and resumed from its last checkpoint, several times, while
//! the child's memory is sampled; at the end the resumed test's CSV is compared byte for
//! byte with an uninterrupted run's, and the peak resident memory of the legs with each
//! other.
//!
//! ```text
//! cargo run --release --example soak_resume                       # 400-grain membrane, 6 kills
//! cargo run --release --example soak_resume -- --kills 10 --strain 0.01 --leg-seconds 20
//! ```
//!
//! Prints one line per leg (`leg=<k> records=<n> peak_rss_mb=<f> rss_first_mb=<f>
//! rss_last_mb=<f>`) and a verdict; exits 1 if the CSV differs or the last leg's peak
//! memory exceeds the first's by more than 10 %. Linux only (it reads /proc).

use boundary_conditions::BoundaryKind;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use triaxial::checkpoint::{Checkpoint, CheckpointConfig, RunOptions, TestPlan};
use triaxial::config::DrainedCompareConfig;
use triaxial::{MonotonicConfig, PreparedSample};

fn fail(what: &str, e: impl std::fmt::Display) -> ! {
    eprintln!("{what}: {e}");
    std::process::exit(1)
}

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

fn options(dir: &Path, csv: &str, checkpoint: bool) -> RunOptions {
    RunOptions {
        csv: Some(dir.join(csv)),
        csv_comments: vec!["soak_resume".into()],
        checkpoint: checkpoint
            .then(|| CheckpointConfig::every_records(dir.join("soak.checkpoint.json"), 5)),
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

fn child(dir: &Path, resume: bool) {
    let opts = options(dir, "soak.csv", true);
    let r = if resume {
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
        child(&dir, args.iter().any(|a| a == "--resume"));
        return;
    }
    let kills: usize = arg(&args, "--kills", 6);
    let leg = Duration::from_secs_f64(arg(&args, "--leg-seconds", 8.0));
    let strain: f64 = arg(&args, "--strain", 0.004);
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
    let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / p.len() as f64;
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
    let mut peaks = Vec::new();
    let mut finished = false;
    let t = Instant::now();
    for k in 0..=kills {
        let resume = dir.join("soak.checkpoint.json").exists();
        let mut cmd = std::process::Command::new(&exe);
        cmd.args(["--child", "--out"]).arg(&dir);
        if resume {
            cmd.arg("--resume");
        }
        let mut c = cmd.spawn().unwrap_or_else(|e| fail("spawn", e));
        let start = Instant::now();
        let (mut first, mut last, mut peak) = (None, 0.0, 0.0);
        // The last leg runs to the end.
        while k == kills || start.elapsed() < leg {
            if c.try_wait().unwrap_or_else(|e| fail("wait", e)).is_some() {
                finished = true;
                break;
            }
            if let Some((rss, hwm)) = rss_mb(c.id()) {
                first.get_or_insert(rss);
                last = rss;
                peak = hwm;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        if !finished {
            c.kill().unwrap_or_else(|e| fail("kill", e));
        }
        let _ = c.wait();
        let records = std::fs::read_to_string(dir.join("soak.csv"))
            .ok()
            .and_then(|t| triaxial::read_csv(&t).ok())
            .map_or(0, |r| r.len());
        println!(
            "leg={k} records={records} peak_rss_mb={peak:.1} rss_first_mb={:.1} rss_last_mb={last:.1}{}",
            first.unwrap_or(0.0),
            if finished { " (finished)" } else { " (killed)" }
        );
        peaks.push(peak);
        if finished {
            break;
        }
    }
    let soak_s = t.elapsed().as_secs_f64();
    if !finished {
        fail("soak", "the test did not finish in its last leg");
    }
    let t = Instant::now();
    s.run_with(&plan, &options(&dir, "whole.csv", false))
        .unwrap_or_else(|e| fail("uninterrupted run", e));
    println!(
        "soak {soak_s:.0} s in {} legs; uninterrupted run {:.0} s",
        peaks.len(),
        t.elapsed().as_secs_f64()
    );
    let same =
        std::fs::read(dir.join("soak.csv")).ok() == std::fs::read(dir.join("whole.csv")).ok();
    let growth = peaks.last().copied().unwrap_or(0.0) / peaks[0].max(1e-9) - 1.0;
    println!(
        "csv_identical={same} peak_rss_growth={:+.1}% (last leg against the first)",
        100.0 * growth
    );
    if !same || growth > 0.10 {
        std::process::exit(1);
    }
}
