//! The records shipped in `docs/results/` read back with the columns and units that
//! `docs/results/README.md` documents, and hold the relations every record must satisfy
//! (deviator, mean stress, void ratio, drainage, cell pressure, strain path).

mod common;
use common::example_stdout;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use triaxial::{csv_header, read_csv_file, Record, COLUMNS};

fn results_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results")
}

/// Every shipped record file, by path.
fn shipped_csvs() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for set in std::fs::read_dir(results_dir()).unwrap() {
        let set = set.unwrap().path();
        if !set.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&set).unwrap() {
            let f = f.unwrap().path();
            if f.extension().is_some_and(|x| x == "csv") {
                out.push(f);
            }
        }
    }
    out.sort();
    out
}

/// `(name, unit)` of the README's column table.
fn documented_columns() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(results_dir().join("README.md")).unwrap();
    let table = text
        .split("| column | unit | meaning |")
        .nth(1)
        .expect("the README has the column table");
    table
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].trim_matches('`').to_string(), cells[2].to_string())
        })
        .collect()
}

#[test]
fn the_documented_columns_are_the_record_columns_with_their_units() {
    let doc = documented_columns();
    let code: Vec<(String, String)> = COLUMNS
        .iter()
        .map(|(n, u)| (n.to_string(), u.to_string()))
        .collect();
    assert_eq!(doc, code);
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

#[test]
fn every_shipped_csv_reads_back_with_the_documented_header_and_consistent_records() {
    let files = shipped_csvs();
    assert!(files.len() >= 6, "shipped CSVs: {files:?}");
    let header = csv_header();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let first_data = text
            .lines()
            .find(|l| !l.starts_with('#'))
            .expect("a header line");
        assert_eq!(first_data, header, "{}", f.display());
        let config = f.with_file_name(format!(
            "{}_config.toml",
            f.file_stem().unwrap().to_string_lossy()
        ));
        assert!(config.is_file(), "no configuration beside {}", f.display());
        let recs: Vec<Record> = read_csv_file(f).unwrap();
        // The undrained tests' files (`undrained_monotonic`): `[<boundary>_]kf_<K_f>` with
        // the fluid's bulk modulus in the name, `[<boundary>_]constant_volume` on a rigid one.
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        let fluid_modulus: Option<f64> = stem
            .split("kf_")
            .nth(1)
            .map(|k| k.replace('_', ".").parse().expect("kf_<modulus>"));
        let undrained = fluid_modulus.is_some() || stem.ends_with("constant_volume");
        let config_text = std::fs::read_to_string(&config).unwrap();
        let setting = |key: &str| {
            config_text
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .map(|v| v.trim().trim_matches('"').to_string())
        };
        // `undrained_cyclic`'s files: a cycle count instead of a target strain.
        let cycles: Option<f64> = setting("cycles = ").map(|v| v.parse().expect("cycles"));
        // The volume that drives u: the boundary's (Eq. 8 on the membrane) or the trace of
        // the strain fit, which is updated every fit interval and so lags u a little.
        let from_fit = setting("volume_source = ").as_deref() == Some("StrainFit");
        // A run made with a record interval of its own may hold few records.
        let min_records = if cycles.is_some() || setting("record_interval = ").is_some() {
            10
        } else {
            40
        };
        assert!(
            recs.len() > min_records,
            "{}: {} records",
            f.display(),
            recs.len()
        );
        assert!(
            recs[0].eps_a.abs() < 1e-9,
            "{} starts at eps_a {}",
            f.display(),
            recs[0].eps_a
        );
        let last = recs.last().unwrap();
        if let Some(cycles) = cycles {
            // A cyclic test ends at its cycle count or at the stop criterion it names.
            let stop = text
                .lines()
                .find_map(|l| l.strip_prefix("# stop: "))
                .unwrap_or_else(|| panic!("{}: no stop line", f.display()));
            match stop {
                "Cycles" => assert!((last.cycle - cycles).abs() < 0.01, "{}", f.display()),
                "PorePressureRatio" => assert!(last.r_u >= 0.95, "{}", f.display()),
                "DoubleAmplitude" | "StepBudget" | "Cavitation" => {}
                other => panic!("{}: unknown stop {other}", f.display()),
            }
            for w in recs.windows(2) {
                assert!(
                    w[1].step > w[0].step && w[1].cycle > w[0].cycle,
                    "{}",
                    f.display()
                );
            }
        } else {
            // Each monotonic run ends at its configuration's strain, or before it with the
            // error that stopped it written in the file.
            let target: f64 = setting("strain = ")
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("no strain in {}", config.display()));
            check_ends_at_strain(f, &text, &recs, target);
        }
        for r in &recs {
            let at = format!("{} step {}", f.display(), r.step);
            // Deviator and mean effective stress from the axial and radial stresses.
            assert!(rel(r.q, r.s_a - r.s_r) < 1e-9, "{at}: q");
            assert!(rel(r.p_eff, (r.s_a + 2.0 * r.s_r) / 3.0) < 1e-9, "{at}: p'");
            assert!(
                rel(r.void_ratio, r.porosity / (1.0 - r.porosity)) < 1e-9,
                "{at}: e"
            );
            if undrained {
                // The cell pressure held on the sides: the effective lateral stress and the
                // pore pressure share it. In a cyclic test the lateral target follows u up
                // and down within each cycle, faster as liquefaction nears, and the servo
                // lags it by a few percent (the shipped rigid box: 1.1 % in the first
                // cycles, 2.1 % at r_u 0.43, 3.7 % at r_u 0.88 with I at 1.2e-3).
                let tol = if cycles.is_some() { 0.04 } else { 0.02 };
                assert!(
                    (r.s_r + r.u - 4e5).abs() < tol * 4e5,
                    "{at}: s_r {} + u {}",
                    r.s_r,
                    r.u
                );
            } else {
                // Drained at 400 kPa: no pore pressure, the cell pressure held on the sides.
                assert_eq!(r.u, 0.0, "{at}: u");
                assert!((r.s_r - 4e5).abs() < 0.02 * 4e5, "{at}: s_r {}", r.s_r);
            }
            if let Some(kf) = fluid_modulus {
                // The fluid's Eq. 13 from the sample's volume change: u = K_f eps_v / n to
                // the first order (incremental, with the porosity of each step).
                if r.u.abs() > 5e4 {
                    let (eps_v, tol) = if from_fit {
                        (r.eps_v_fit, 0.01)
                    } else {
                        (r.eps_v, 0.005)
                    };
                    let du = kf * eps_v / r.porosity;
                    assert!(
                        rel(r.u, du) < tol,
                        "{at}: u {} against K_f eps_v / n {du}",
                        r.u
                    );
                }
            }
            assert!(
                r.z > 0.0 && r.void_ratio_sphere > 0.4 && r.void_ratio_sphere < 1.0,
                "{at}"
            );
        }
    }
}

/// The volume-runaway check (`triaxial::membrane::volume_runaway`, from the boundary volume
/// and the axial strain alone) flags exactly the shipped drained runs whose boundary volume
/// parted from the grains' own (the strain fit's trace) by more than 5 % somewhere: the
/// membranes that folded into the surface voids, and nothing else (no rigid box, no cell,
/// no membrane that held).
#[test]
fn the_volume_runaway_check_flags_exactly_the_shipped_drained_runs_whose_volume_left_the_grains() {
    let (mut flagged, mut held) = (Vec::new(), 0);
    for f in shipped_csvs() {
        let recs: Vec<Record> = read_csv_file(&f).unwrap();
        if recs.iter().any(|r| r.u != 0.0 || r.cycle != 0.0) {
            continue;
        }
        let eps_a: Vec<f64> = recs.iter().map(|r| r.eps_a).collect();
        let eps_v: Vec<f64> = recs.iter().map(|r| r.eps_v).collect();
        let parted = recs.iter().any(|r| r.eps_v - r.eps_v_fit > 0.05);
        let runaway = triaxial::membrane::volume_runaway(&eps_a, &eps_v);
        assert_eq!(runaway.is_some(), parted, "{}: {runaway:?}", f.display());
        if runaway.is_some() {
            flagged.push(f);
        } else {
            held += 1;
        }
    }
    // The folds on record (0.3 mm latex: loose, undamped, 0.25 d meshes) and the rest.
    assert!(flagged.len() >= 5, "{flagged:?}");
    assert!(held >= 50, "{held} drained runs without a runaway");
}

/// A monotonic run ends at its target strain, or before it with the error that stopped it
/// written in the file; its axial strain never goes back.
fn check_ends_at_strain(f: &Path, text: &str, recs: &[Record], target: f64) {
    let last = recs.last().unwrap();
    if text.contains("\n# stopped by error:") {
        assert!(
            last.eps_a < target,
            "{} ends at {}",
            f.display(),
            last.eps_a
        );
    } else {
        assert!(
            (last.eps_a - target).abs() < 1e-4,
            "{} ends at {}",
            f.display(),
            last.eps_a
        );
    }
    for w in recs.windows(2) {
        assert!(
            w[1].step > w[0].step && w[1].eps_a >= w[0].eps_a,
            "{}",
            f.display()
        );
    }
}

#[test]
fn paper_figures_draws_the_shipped_figures_from_the_shipped_records() {
    use triaxial::plot::PaperFigure;
    // (folder in docs/results and docs/figures, figures, runs the legends must name)
    let sets: [(&str, &str, &[PaperFigure], &[&str]); 5] = [
        (
            "paper-scale-drained-15pct",
            "4,5",
            &[PaperFigure::Fig4, PaperFigure::Fig5],
            &["rigid box", "periodic cell", "membrane"],
        ),
        (
            "paper-scale-drained-loose-15pct",
            "4,5",
            &[PaperFigure::Fig4, PaperFigure::Fig5],
            &["rigid box", "periodic cell"],
        ),
        (
            "paper-scale-cyclic-fast",
            "10,11",
            &[PaperFigure::Fig10, PaperFigure::Fig11],
            &[
                "membrane, K_f = 8e8 Pa",
                "membrane, K_f = 2e9 Pa",
                "membrane, u from the strain fit, K_f = 8e8 Pa",
                "rigid box, K_f = 8e8 Pa",
            ],
        ),
        (
            "paper-scale-undrained-paper",
            "7,8,9",
            &[PaperFigure::Fig7, PaperFigure::Fig8, PaperFigure::Fig9],
            &[
                "membrane, K_f = 8e8 Pa",
                "membrane, K_f = 2e9 Pa",
                "rigid box, K_f = 8e8 Pa",
                "rigid box, constant volume",
            ],
        ),
        (
            "paper-scale-cyclic-paper",
            "10,11",
            &[PaperFigure::Fig10, PaperFigure::Fig11],
            &[
                "membrane, K_f = 8e8 Pa",
                "membrane, K_f = 2e9 Pa",
                "rigid box, K_f = 8e8 Pa",
            ],
        ),
    ];
    for (set, list, figures, runs) in sets {
        let out = std::env::temp_dir().join(format!("paper-figures-{}-{set}", std::process::id()));
        let from = results_dir().join(set);
        let stdout = example_stdout(
            "paper_figures",
            &[
                OsStr::new("--figure"),
                OsStr::new(list),
                OsStr::new("--from"),
                from.as_os_str(),
                OsStr::new("--out"),
                out.as_os_str(),
            ],
        );
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("docs/figures")
            .join(set);
        for fig in figures {
            for file in fig.files() {
                let path = out.join(&file);
                assert!(
                    stdout.contains(&format!("wrote {}", path.display())),
                    "{file} not reported"
                );
                let svg = std::fs::read_to_string(&path).unwrap();
                // Every run is named in the legend (a label starts its line).
                for run in runs {
                    assert!(
                        svg.contains(&format!("\n{run}")),
                        "{set}/{file} does not name {run}"
                    );
                }
                // The shipped figure is the one the example draws from the shipped records.
                let kept = std::fs::read_to_string(shipped.join(&file)).unwrap();
                assert!(kept == svg, "docs/figures/{set}/{file} is not current: draw it again (docs/paper-reproduction.md)");
            }
        }
        std::fs::remove_dir_all(&out).ok();
    }
}

#[test]
fn the_speed_accuracy_tables_and_chart_are_what_the_study_example_makes_of_the_shipped_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let svg = std::env::temp_dir().join(format!("pareto-{}.svg", std::process::id()));
    let study = root.join("docs/results/speed-accuracy-2000");
    let stdout = example_stdout(
        "speed_accuracy",
        &[study.as_os_str(), OsStr::new("--svg"), svg.as_os_str()],
    );
    let doc = std::fs::read_to_string(root.join("docs/speed-accuracy.md")).unwrap();
    let rows: Vec<&str> = stdout.lines().filter(|l| l.starts_with("| ")).collect();
    assert!(rows.len() > 10, "{stdout}");
    for row in rows {
        assert!(
            doc.contains(row),
            "docs/speed-accuracy.md lacks the row the study example prints:\n{row}"
        );
    }
    let drawn = std::fs::read_to_string(&svg).unwrap();
    let kept =
        std::fs::read_to_string(root.join("docs/figures/speed-accuracy-2000/pareto.svg")).unwrap();
    assert!(
        kept == drawn,
        "docs/figures/speed-accuracy-2000/pareto.svg is not current: draw it again (docs/speed-accuracy.md)"
    );
    std::fs::remove_file(&svg).ok();
}
