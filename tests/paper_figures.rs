//! `paper_figures` (built by `cargo test` beside this test) plans a campaign from what its
//! folders hold: a folder whose tests all finished is read back, one with a checkpoint
//! continues from it, any other runs; and it refuses figures it cannot draw.

mod common;
use common::example;
use std::path::{Path, PathBuf};
use std::process::Command;

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/results/paper-scale-drained-15pct")
        .join(name)
}

/// The line `paper_figures --dry-run` prints for `folder`.
fn plan_line<'a>(stdout: &'a str, out: &Path, folder: &str) -> &'a str {
    let head = format!("{}: ", out.join(folder).display());
    stdout
        .lines()
        .find(|l| l.starts_with(&head))
        .unwrap_or_else(|| panic!("no line for {folder} in:\n{stdout}"))
}

#[test]
fn a_campaign_reads_back_finished_folders_continues_checkpoints_and_runs_the_rest() {
    let out = std::env::temp_dir().join(format!("paper-figures-plan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // drained_dense: every test finished (the shipped 15 % records, with their stop line).
    let dense = out.join("drained_dense");
    std::fs::create_dir_all(&dense).unwrap();
    for f in [
        "rigid_box.csv",
        "periodic_cell.csv",
        "flexible_membrane.csv",
    ] {
        std::fs::copy(shipped(f), dense.join(f)).unwrap();
    }
    // The loose periodic cell was killed after a checkpoint.
    let cell = out.join("drained_loose_periodic_cell");
    std::fs::create_dir_all(&cell).unwrap();
    std::fs::write(cell.join("drained.checkpoint.json"), "{}").unwrap();
    // The loose membrane's CSV stops without its stop line: killed before any checkpoint.
    let membrane = out.join("drained_loose_flexible_membrane");
    std::fs::create_dir_all(&membrane).unwrap();
    let text = std::fs::read_to_string(shipped("flexible_membrane.csv")).unwrap();
    let unfinished: String = text
        .lines()
        .filter(|l| !l.starts_with("# stop:"))
        .take(20)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(membrane.join("drained.csv"), unfinished).unwrap();

    let run = Command::new(example("paper_figures"))
        .args(["--figure", "4,5", "--dry-run", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(plan_line(&stdout, &out, "drained_dense").ends_with("finished, read back"));
    assert!(plan_line(&stdout, &out, "drained_loose_rigid_box").ends_with(": runs"));
    assert!(
        plan_line(&stdout, &out, "drained_loose_periodic_cell").ends_with(&format!(
            "continues from {}",
            cell.join("drained.checkpoint.json").display()
        ))
    );
    assert!(plan_line(&stdout, &out, "drained_loose_flexible_membrane").ends_with(": runs"));
    // Only Fig. 4-5's folders: no undrained or cyclic test is planned.
    assert!(
        !stdout.contains("undrained_") && !stdout.contains("cyclic_"),
        "{stdout}"
    );
    // A dry run writes nothing: no figure, no new CSV.
    assert!(!out.join("fig4_fabric_anisotropy.svg").exists());
    assert!(!out
        .join("drained_loose_rigid_box")
        .join("drained.csv")
        .exists());
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn figures_that_are_not_the_papers_result_figures_are_refused_with_the_reason() {
    for (arg, says) in [("3", "one of 4, 5, 7"), ("x", "not a figure number")] {
        let run = Command::new(example("paper_figures"))
            .args(["--figure", arg, "--dry-run"])
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains(says), "--figure {arg}: {stderr}");
    }
    let run = Command::new(example("paper_figures"))
        .args(["--dry-run"])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("no figure asked for"));
}
