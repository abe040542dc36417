//! The main example killed and resumed: `drained_compare` (built by `cargo test` beside this
//! test) runs a small two-column comparison once uninterrupted, once killed with SIGKILL
//! after its second column wrote a checkpoint and then continued with `--resume`; both CSV
//! files and the printed table must be the same.

mod common;
use common::example;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn args(out: &Path) -> Vec<String> {
    [
        "--n",
        "150",
        "--strain",
        "0.004",
        "--boundaries",
        "RigidBox,PeriodicCell",
        "--checkpoint-minutes",
        "0.003",
        "--nearest",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

/// The table rows of the example's output (the lines that start with a boundary name).
fn table(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter(|l| l.starts_with("RigidBox ") || l.starts_with("PeriodicCell "))
        .map(str::to_string)
        .collect()
}

#[test]
#[ignore = "slow: builds and runs the drained_compare example three times"]
fn drained_compare_killed_in_its_second_column_resumes_to_the_same_csv_and_table() {
    let bin = example("drained_compare");
    assert!(bin.exists(), "{} not built", bin.display());
    let root = std::env::temp_dir().join(format!("example-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (whole, killed) = (root.join("whole"), root.join("killed"));

    let out = Command::new(&bin).args(args(&whole)).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let whole_table = table(&String::from_utf8_lossy(&out.stdout));
    assert_eq!(whole_table.len(), 2, "{whole_table:?}");

    let checkpoint = killed.join("periodic_cell.checkpoint.json");
    let mut child = Command::new(&bin)
        .args(args(&killed))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !checkpoint.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before a checkpoint"
        );
        assert!(t.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    assert!(!child.wait().unwrap().success(), "finished before the kill");

    let mut resumed_args = args(&killed);
    resumed_args.extend(["--resume".into(), checkpoint.display().to_string()]);
    let out = Command::new(&bin).args(resumed_args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("RigidBox: finished before the checkpoint"),
        "{stdout}"
    );
    assert!(stdout.contains("PeriodicCell: resuming from"), "{stdout}");
    assert_eq!(table(&stdout), whole_table);
    for csv in ["rigid_box.csv", "periodic_cell.csv"] {
        assert_eq!(
            std::fs::read(killed.join(csv)).unwrap(),
            std::fs::read(whole.join(csv)).unwrap(),
            "{csv} differs"
        );
    }
    assert!(!checkpoint.exists(), "checkpoint left after the end");
    std::fs::remove_dir_all(&root).unwrap();
}
