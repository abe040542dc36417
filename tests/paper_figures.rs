//! `paper_figures` (built by `cargo test` beside this test) plans a campaign from what its
//! folders hold: a folder whose tests all finished is read back, one with a checkpoint
//! continues from it, any other runs; and it refuses figures it cannot draw.

mod common;
use common::{example, example_stdout};
use std::ffi::OsStr;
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

    let stdout = example_stdout(
        "paper_figures",
        &[
            OsStr::new("--figure"),
            OsStr::new("4,5"),
            OsStr::new("--dry-run"),
            OsStr::new("--out"),
            out.as_os_str(),
        ],
    );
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

/// A membrane snapshot as `drained_compare` writes it: the title carries its strain.
fn write_snapshot(dir: &Path, k: usize, eps_a: f64) {
    let (mut x, mut r, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..10 {
        for j in 0..15 {
            let (xi, zj) = (-0.045 + 0.01 * i as f64, 0.005 + 0.01 * j as f64);
            x.push([xi, 0.0, zj]);
            r.push(0.005);
            v.push([xi * zj, 0.0, -zj]);
        }
    }
    // The displacement since the start grows with the strain: increments are not zero.
    let u: Vec<[f64; 3]> = v.iter().map(|w| w.map(|c| c * eps_a)).collect();
    let title = format!("FlexibleMembrane eps_a = {eps_a} step {}", 1000 * k);
    let text = triaxial::vtk::particles_vtk(&title, &x, &r, &v, &u).unwrap();
    std::fs::write(dir.join(format!("flexible_membrane_{k}.vtk")), text).unwrap();
}

#[test]
fn fig6_from_a_folder_places_each_snapshot_by_the_strain_in_its_title() {
    let dir = std::env::temp_dir().join(format!("paper-figures-fig6-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (runs, out) = (dir.join("run"), dir.join("figures"));
    std::fs::create_dir_all(&runs).unwrap();
    // Snapshots numbered in another run's vtk_at order, written just past their strains;
    // a 1 % one that is no Fig. 6 strain.
    write_snapshot(&runs, 0, 0.100_02);
    write_snapshot(&runs, 1, 0.010_01);
    write_snapshot(&runs, 2, 0.030_04);
    let fig6 = |out: &Path| {
        Command::new(example("paper_figures"))
            .args(["--figure", "6", "--from"])
            .arg(&runs)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let run = fig6(&out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    // The 0.05 % snapshot is missing: an error naming it, the other two drawn.
    assert_eq!(run.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(stderr.contains("no snapshot at eps_a = 0.0005"), "{stderr}");
    for (svg, vtk) in [("3pct", 2), ("10pct", 0)] {
        let line = stdout
            .lines()
            .find(|l| l.contains(&format!("fig6_velocity_{svg}.svg")))
            .unwrap_or_else(|| panic!("no {svg} slice in:\n{stdout}"));
        assert!(
            line.contains(&format!("flexible_membrane_{vtk}.vtk")),
            "{line}"
        );
        let text = std::fs::read_to_string(out.join(format!("fig6_velocity_{svg}.svg"))).unwrap();
        assert!(text.contains("<svg"), "{svg}");
    }
    assert!(!out.join("fig6_velocity_1pct.svg").exists());
    // The increment between the two drawn ones, from the 3 % to the 10 % snapshot.
    let inc = std::fs::read_to_string(out.join("fig6_increment_3-10pct.svg")).unwrap();
    assert!(inc.contains("from eps_a = 3 % to 10 %"), "{inc}");
    // With the 0.05 % snapshot there too, every slice is drawn.
    write_snapshot(&runs, 3, 0.000_500_2);
    let out2 = dir.join("figures2");
    example_stdout(
        "paper_figures",
        &[
            OsStr::new("--figure"),
            OsStr::new("6"),
            OsStr::new("--from"),
            runs.as_os_str(),
            OsStr::new("--out"),
            out2.as_os_str(),
        ],
    );
    assert!(out2.join("fig6_velocity_0.05pct.svg").exists());
    for inc in ["0.05-3", "3-10"] {
        assert!(
            out2.join(format!("fig6_increment_{inc}pct.svg")).exists(),
            "{inc}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
