//! The paper's experiments at its scale, and its result figures (Fig. 4, 5, 7–11) drawn as
//! SVG from the records of their runs.
//!
//! ```text
//! cargo run --release --example paper_figures -- --figure 4,5 --samples out/samples
//!                               # runs the drained tests (dense and loose, three boundaries) and draws Fig. 4-5
//! cargo run --release --example paper_figures -- --all --samples out/samples --checkpoint-minutes 5
//! cargo run --release --example paper_figures -- --all --dry-run      # what is done, what is left
//! cargo run --release --example paper_figures -- --from docs/results/paper-scale-drained-15pct --figure 4,5
//!                               # draws from a folder of record CSVs, runs nothing
//! ```
//!
//! Each figure's runs, at the paper's scale (7,500 grains, 200 x 300 mm, 400 kPa, I = 1e-4)
//! unless `--n N` asks for a smaller sample of the examples' default size:
//!
//! | folder under `--out` | figures | runs |
//! |---|---|---|
//! | `drained_dense/` | 4, 5, 6 | `drained_compare` (e0 0.668), rigid box, periodic cell, membrane, to `--strain` (default 15 %) |
//! | `drained_loose_<boundary>/` | 4, 5 | the loose sample of the undrained tests (e0 0.79, `undrained_monotonic`'s preparation) drained, one folder per boundary |
//! | `undrained_membrane/` | 7, 8, 9 | `undrained_monotonic` on the membrane, K_f = 8e8 and 2e9 Pa |
//! | `undrained_membrane_skeleton/` | 7, 8, 9 | the same with `u` from the skeleton's volume (the strain-fit trace) instead of the Eq. 8 volume, which includes the latex's creep into the surface voids: the compliance-corrected curves (on a barrelling sample the trace contracts where the grains' hull dilates and the test can liquefy: docs/paper-reproduction.md, "Membrane compliance") |
//! | `undrained_rigid_box/` | 7, 8, 9 | the rigid box at constant volume on its loose sample |
//! | `cyclic_membrane/` | 10, 11 | `undrained_cyclic` on the membrane, K_f = 8e8 and 2e9 Pa (Fig. 10: 8e8) |
//! | `cyclic_membrane_skeleton/` | 10, 11 | the same with `u` from the strain-fit trace |
//! | `cyclic_rigid_box/` | 10 | the same on the rigid box, K_f = 8e8 Pa |
//!
//! A run is a long campaign (hours per membrane test on 2 cores: docs/performance.md), so
//! the same command continues it: a folder whose tests all finished (their CSV has its
//! `# stop:` line) is read back, not run again; a folder with a checkpoint
//! (`--checkpoint-minutes`, default 10) continues from it to the same bits; samples are
//! prepared once and reused with `--samples`. `--preset fast|paper|converged`,
//! `--inertia` and `--time-step-safety` trade accuracy for speed (the monotonic tests' steps
//! scale as 1 / (I factor); measured errors in docs/speed-accuracy.md: at I = 1e-3 the
//! paper-scale membrane folds before 15 %): give each setting its own `--out`, since
//! a finished folder is read back whatever it was run with. `--dry-run` prints each folder's state and
//! runs nothing. A folder with some tests finished but no checkpoint runs again from its first
//! test. Each folder gets its experiment's configuration as `config.toml` (run it alone with
//! its example's `--config`). Each run's CSV (and VTK snapshots) are written in its folder, the figures
//! into `--out` (default `out/paper_figures`); every file written is printed, then a table of
//! every run: e0, Z0, A0, q_peak and its axial strain, phi' at the peak, and the end state.
//!
//! `--from DIR` instead reads every record CSV of `DIR` (one run per file, named by its stem:
//! `rigid_box`, `periodic_cell`, `flexible_membrane`, `kf_8e8`, `constant_volume`, ...) and
//! only draws. The paper-scale drained records to 15 % are shipped in `docs/results/`, their
//! figures in `docs/figures/`, read against the paper in `docs/paper-reproduction.md`.
//! Fig. 6, the grains' velocity in a vertical slice through the axis of the dense membrane
//! sample at 0.05 %, 3 % and 10 % axial strain (`fig6_velocity_<eps>pct.svg`,
//! `triaxial::plot::particle_slice`), is drawn from the VTK snapshots the dense drained test
//! writes at those strains (kept in `drained_dense/` for ParaView), not from records; with
//! `--from DIR` from the membrane snapshots in `DIR` (`flexible_membrane_<k>.vtk` of any run,
//! e.g. `drained_compare` with `vtk_at`), each placed by the strain in its title line; with
//! it the incremental displacement between consecutive snapshots drawn
//! (`fig6_increment_<a>-<b>pct.svg`: the later `displacement` less the earlier, at the later
//! positions).

use boundary_conditions::BoundaryKind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use triaxial::config::MAX_INERTIA_NUMBER;
use triaxial::config::{
    self, run_drained_compare, run_undrained_cyclic, run_undrained_monotonic, DrainedCompareConfig,
    UndrainedCyclicConfig, UndrainedMonotonicConfig,
};
use triaxial::plot::PaperFigure;
use triaxial::{read_csv_file, Preset, Record, Summary, VolumeSource, MAX_TEST_SAFETY_FACTOR};

const USAGE: &str = "usage: paper_figures (--figure 4,5,... | --all) [options]
  --figure LIST         the paper's figures, comma separated: 4, 5, 6, 7, 8, 9, 10, 11
  --all                 every one of them
  --out DIR             runs' folders and figures (default out/paper_figures)
  --samples DIR         folder of prepared samples, shared with the other examples
  --n N                 N grains at the examples' default size instead of the paper's 7,500
  --strain EPS          axial strain at the end of the monotonic tests (default 0.15)
  --preset P            speed-accuracy preset of every test: fast, paper (the default) or
                        converged (docs/speed-accuracy.md, \"Presets\"); --inertia and
                        --time-step-safety given explicitly win
  --inertia I           inertia number of the monotonic tests, in (0, 1e-3] (default 1e-4, the
                        paper's; 3e-4 and 1e-3 are faster and less accurate: docs/speed-accuracy.md)
  --time-step-safety F  safety factor of the time step while testing, in (0, 2.4] (default 0.8)
  --checkpoint-minutes M  a checkpoint of the running test every M minutes (default 10)
  --dry-run             print what is finished, what would resume, what would run; run nothing
  --from DIR            draw from every record CSV in DIR (one run per file) and Fig. 6 from
                        its membrane snapshots; run nothing";

struct Args {
    from: Option<PathBuf>,
    figures: Vec<PaperFigure>,
    out: PathBuf,
    samples: Option<String>,
    n: Option<usize>,
    strain: f64,
    preset: Option<Preset>,
    inertia: Option<f64>,
    time_step_safety: Option<f64>,
    checkpoint_minutes: f64,
    dry_run: bool,
    /// Fig. 6 (drawn from particle snapshots, not records).
    fig6: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        from: None,
        figures: Vec::new(),
        out: PathBuf::from("out/paper_figures"),
        samples: None,
        n: None,
        strain: 0.15,
        preset: None,
        inertia: None,
        time_step_safety: None,
        checkpoint_minutes: 10.0,
        dry_run: false,
        fig6: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--from" => a.from = Some(PathBuf::from(value()?)),
            "--out" => a.out = PathBuf::from(value()?),
            "--samples" => a.samples = Some(value()?),
            "--dry-run" => a.dry_run = true,
            "--n" => {
                let v = value()?;
                let n: usize = v
                    .parse()
                    .map_err(|_| format!("--n: '{v}' is not a grain count"))?;
                a.n = Some(n);
            }
            "--strain" => {
                let v = value()?;
                a.strain = v
                    .parse()
                    .ok()
                    .filter(|e: &f64| *e > 0.0 && *e < 0.5)
                    .ok_or(format!(
                        "--strain: '{v}' is not an axial strain in (0, 0.5)"
                    ))?;
            }
            "--inertia" => {
                let v = value()?;
                a.inertia = Some(
                    v.parse()
                        .ok()
                        .filter(|i: &f64| *i > 0.0 && *i <= MAX_INERTIA_NUMBER)
                        .ok_or(format!(
                            "--inertia: '{v}' is not an inertia number in (0, 1e-3]"
                        ))?,
                );
            }
            "--time-step-safety" => {
                let v = value()?;
                a.time_step_safety = Some(
                    v.parse()
                        .ok()
                        .filter(|f: &f64| *f > 0.0 && *f <= MAX_TEST_SAFETY_FACTOR)
                        .ok_or(format!(
                            "--time-step-safety: '{v}' is not a safety factor in (0, 2.4]"
                        ))?,
                );
            }
            "--preset" => {
                let v = value()?;
                a.preset = Some(
                    Preset::ALL
                        .into_iter()
                        .find(|p| p.name() == v)
                        .ok_or(format!("--preset: '{v}' is none of fast, paper, converged"))?,
                );
            }
            "--checkpoint-minutes" => {
                let v = value()?;
                a.checkpoint_minutes = v.parse().ok().filter(|m: &f64| *m >= 0.0).ok_or(
                    format!("--checkpoint-minutes: '{v}' is not a number of minutes >= 0"),
                )?;
            }
            "--all" => {
                a.figures = PaperFigure::ALL.to_vec();
                a.fig6 = true;
            }
            "--figure" => {
                for n in value()?.split(',') {
                    let k: u32 = n
                        .trim()
                        .parse()
                        .map_err(|_| format!("--figure: '{n}' is not a figure number"))?;
                    if k == 6 {
                        a.fig6 = true;
                        continue;
                    }
                    let f = PaperFigure::from_number(k).map_err(|e| format!("--figure: {e}"))?;
                    if !a.figures.contains(&f) {
                        a.figures.push(f);
                    }
                }
            }
            "-h" | "--help" => return Err(String::new()),
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    if a.figures.is_empty() && !a.fig6 {
        return Err("no figure asked for: give --figure LIST or --all".into());
    }
    Ok(a)
}

/// The run's name in the legend, from the file stem the examples give it (or a shipped
/// folder's `<boundary>_kf_<K_f>`).
fn label(stem: &str) -> String {
    match stem {
        "rigid_box" => "rigid box".into(),
        "periodic_cell" => "periodic cell".into(),
        "flexible_membrane" => "membrane".into(),
        "constant_volume" => "constant volume".into(),
        "membrane_skeleton" => "membrane, u from the strain fit".into(),
        s => match (s.strip_prefix("kf_"), s.split_once("_kf_")) {
            (Some(k), _) => format!("K_f = {} Pa", k.replace('_', ".")),
            // A shipped folder holds several boundaries' runs side by side: `<boundary>_kf_<K_f>`
            // and `<boundary>_constant_volume`.
            (None, Some((b, k))) => format!("{}, K_f = {} Pa", label(b), k.replace('_', ".")),
            (None, None) => match s.strip_suffix("_constant_volume") {
                Some(b) => format!("{}, constant volume", label(b)),
                None => s.into(),
            },
        },
    }
}

/// Every record CSV of `dir` (label, records), by file name.
fn read_runs(dir: &Path) -> Result<Runs, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("--from {}: {e}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("--from {}: no .csv file in it", dir.display()));
    }
    files
        .iter()
        .map(|p| {
            let stem = p
                .file_stem()
                .map_or(String::new(), |s| s.to_string_lossy().into_owned());
            let recs = read_csv_file(p).map_err(|e| format!("{}: {e}", p.display()))?;
            Ok((label(&stem), recs))
        })
        .collect()
}

/// Runs as the figures take them: (label, records).
type Runs = Vec<(String, Vec<Record>)>;

/// One experiment: an example's configuration, run in its own folder.
enum Job {
    Drained(DrainedCompareConfig),
    Monotonic(UndrainedMonotonicConfig),
    Cyclic(UndrainedCyclicConfig),
}

struct Experiment {
    /// Folder under `--out`.
    folder: String,
    /// The figures drawn from its runs.
    figures: &'static [PaperFigure],
    /// Prefix of its runs' labels in the figures.
    label: &'static str,
    job: Job,
}

impl Experiment {
    /// The test names of the experiment, in the order it runs them.
    fn tests(&self) -> Vec<String> {
        match &self.job {
            Job::Drained(c) => c
                .boundaries
                .iter()
                .map(|&k| config::column_name(k).into())
                .collect(),
            Job::Monotonic(c) => config::runs::undrained_monotonic_cases(c)
                .into_iter()
                .map(|(n, _)| n)
                .collect(),
            Job::Cyclic(c) => c
                .fluid_moduli
                .iter()
                .map(|&kf| config::fluid_case_name(kf))
                .collect(),
        }
    }

    /// Writes the experiment's configuration into its folder as `config.toml` (the file the
    /// experiment's example runs with `--config`; `resume` left out).
    fn write_config(&self, dir: &Path) -> Result<PathBuf, triaxial::TriaxialError> {
        let text = match &self.job {
            Job::Drained(c) => config::to_toml(c)?,
            Job::Monotonic(c) => config::to_toml(c)?,
            Job::Cyclic(c) => config::to_toml(c)?,
        };
        let path = dir.join("config.toml");
        triaxial::vtk::write_file(&path, &text)?;
        Ok(path)
    }

    /// Runs it (continuing from `resume`), returning (test name, records) in order.
    fn run(&mut self, resume: Option<String>) -> Result<Runs, config::RunError> {
        let runs = match &mut self.job {
            Job::Drained(c) => {
                c.resume = resume;
                run_drained_compare(c)?
            }
            Job::Monotonic(c) => {
                c.resume = resume;
                run_undrained_monotonic(c)?
            }
            Job::Cyclic(c) => {
                c.resume = resume;
                run_undrained_cyclic(c)?
            }
        };
        Ok(runs
            .into_iter()
            .map(|t| (t.name, t.result.records))
            .collect())
    }
}

/// The axial strains of the paper's Fig. 6 (the velocity field of the dense membrane test).
const FIG6_STRAINS: [f64; 3] = [0.0005, 0.03, 0.10];

/// The snapshot strains of the dense drained tests: the start, Fig. 6's and the end, up to
/// `strain`.
fn snapshot_strains(strain: f64) -> Vec<f64> {
    let mut v: Vec<f64> = [0.0]
        .into_iter()
        .chain(FIG6_STRAINS)
        .chain([strain])
        .filter(|&e| e <= strain)
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Fig. 6 from the dense membrane test's snapshots in `dir`: one slice per strain of
/// [`FIG6_STRAINS`] reached; false when a snapshot is missing or cannot be drawn.
fn draw_fig6(out: &Path, dir: &Path, strain: f64) -> bool {
    let strains = snapshot_strains(strain);
    let snapshots = FIG6_STRAINS
        .into_iter()
        .filter(|&e| e <= strain)
        .map(|eps| {
            let k = strains.iter().position(|&e| e == eps).expect("listed");
            (eps, Some(dir.join(format!("flexible_membrane_{k}.vtk"))))
        })
        .collect();
    draw_fig6_slices(out, snapshots)
}

/// The axial strain a particle snapshot was written at, from its VTK title line
/// (`<boundary> eps_a = <value> step <n>`).
fn snapshot_strain(path: &Path) -> Option<f64> {
    use std::io::BufRead;
    // Only the title line: the snapshots run to megabytes.
    let file = std::io::BufReader::new(std::fs::File::open(path).ok()?);
    let title = file.lines().nth(1)?.ok()?;
    let rest = title.split("eps_a = ").nth(1)?;
    rest.split_whitespace().next()?.parse().ok()
}

/// Fig. 6 for `--from DIR`: the membrane snapshots in `dir` (`flexible_membrane_<k>.vtk`, any
/// run's `vtk_at`), each Fig. 6 strain drawn from the snapshot written within 5 % of it
/// (snapshots are written at the first step at or past their strain).
fn draw_fig6_from(out: &Path, dir: &Path) -> bool {
    let mut found: Vec<(f64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix("flexible_membrane_"))
                .and_then(|n| n.strip_suffix(".vtk"))
                .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
        })
        .filter_map(|p| snapshot_strain(&p).map(|e| (e, p)))
        .collect();
    found.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let snapshots = FIG6_STRAINS
        .into_iter()
        .map(|eps| {
            let near = found
                .iter()
                .find(|(e, _)| (e - eps).abs() <= 0.05 * eps)
                .map(|(_, p)| p.clone());
            (eps, near)
        })
        .collect();
    draw_fig6_slices(out, snapshots)
}

/// The half width of Fig. 6's slice \[m\]: the snapshot's mean grain radius, so the slice is
/// one mean diameter thick.
fn slice_half_width(snap: &triaxial::vtk::PolyData) -> f64 {
    let r = snap.scalars("radius").unwrap_or(&[]);
    r.iter().sum::<f64>() / r.len().max(1) as f64
}

/// One velocity slice per (strain, snapshot), then one slice of the incremental
/// displacement between each two consecutive snapshots drawn (`fig6_increment_<a>-<b>pct.svg`,
/// the later `displacement` less the earlier: less noisy than one step's velocity); false
/// when a snapshot is missing (`None` or unreadable) or cannot be drawn, after drawing the
/// others.
fn draw_fig6_slices(out: &Path, snapshots: Vec<(f64, Option<PathBuf>)>) -> bool {
    let mut ok = true;
    let mut drawn: Vec<(f64, triaxial::vtk::PolyData)> = Vec::new();
    for (eps, vtk) in snapshots {
        let Some(vtk) = vtk else {
            eprintln!("Fig. 6: no snapshot at eps_a = {eps} (a membrane snapshot written within 5 % of that strain)");
            ok = false;
            continue;
        };
        let snap = match std::fs::read_to_string(&vtk)
            .map_err(|e| e.to_string())
            .and_then(|t| triaxial::vtk::parse_polydata(&t).map_err(|e| e.to_string()))
        {
            Ok(s) => s,
            Err(e) => {
                eprintln!("Fig. 6: no snapshot at eps_a = {eps}: {}: {e} (the dense membrane test writes it when paper_figures runs it)", vtk.display());
                ok = false;
                continue;
            }
        };
        let half = slice_half_width(&snap);
        let path = out.join(format!("fig6_velocity_{}pct.svg", 100.0 * eps));
        let title = format!(
            "Fig. 6: grain velocity [m/s] at eps_a = {} %, slice through the axis",
            100.0 * eps
        );
        match triaxial::plot::particle_slice(&path, &title, &snap, "velocity", half) {
            Ok(n) => {
                println!(
                    "Fig. 6: wrote {} ({n} grains; the snapshot for ParaView: {})",
                    path.display(),
                    vtk.display()
                );
                drawn.push((eps, snap));
            }
            Err(e) => {
                eprintln!("error: Fig. 6: {e}");
                ok = false;
            }
        }
    }
    for pair in drawn.windows(2) {
        let ((a, before), (b, after)) = (&pair[0], &pair[1]);
        let (Some(u0), Some(u1)) = (
            before.vectors("displacement"),
            after.vectors("displacement"),
        ) else {
            eprintln!(
                "Fig. 6: no increment from {} % to {} %: a snapshot has no displacement vectors",
                100.0 * a,
                100.0 * b
            );
            continue;
        };
        if u0.len() != u1.len() {
            eprintln!(
                "Fig. 6: no increment from {} % to {} %: the snapshots hold {} and {} grains",
                100.0 * a,
                100.0 * b,
                u0.len(),
                u1.len()
            );
            ok = false;
            continue;
        }
        let mut inc = after.clone();
        inc.arrays.push(triaxial::vtk::PointArray::Vectors(
            "increment".into(),
            u0.iter()
                .zip(u1)
                .map(|(p, q)| [q[0] - p[0], q[1] - p[1], q[2] - p[2]])
                .collect(),
        ));
        let half = slice_half_width(&inc);
        let path = out.join(format!("fig6_increment_{}-{}pct.svg", 100.0 * a, 100.0 * b));
        let title = format!(
            "Fig. 6: incremental displacement [m] from eps_a = {} % to {} %, slice through the axis (at the later positions)",
            100.0 * a,
            100.0 * b
        );
        match triaxial::plot::particle_slice(&path, &title, &inc, "increment", half) {
            Ok(n) => println!("Fig. 6: wrote {} ({n} grains)", path.display()),
            Err(e) => {
                eprintln!("error: Fig. 6: {e}");
                ok = false;
            }
        }
    }
    ok
}

const DRAINED: &[PaperFigure] = &[PaperFigure::Fig4, PaperFigure::Fig5];
const UNDRAINED: &[PaperFigure] = &[PaperFigure::Fig7, PaperFigure::Fig8, PaperFigure::Fig9];

/// The paper's experiments (module docs), in `out`.
fn experiments(a: &Args) -> Vec<Experiment> {
    let paper_scale = a.n.is_none();
    let dir = |f: &str| a.out.join(f).to_string_lossy().into_owned();
    let mut list = Vec::new();
    list.push(Experiment {
        folder: "drained_dense".into(),
        figures: DRAINED,
        label: "dense ",
        job: Job::Drained(DrainedCompareConfig {
            out: dir("drained_dense"),
            paper_scale,
            n: a.n,
            strain: a.strain,
            samples: a.samples.clone(),
            checkpoint_minutes: a.checkpoint_minutes,
            vtk_at: Some(snapshot_strains(a.strain)),
            ..Default::default()
        }),
    });
    let loose = |boundary: BoundaryKind, folder: &str| UndrainedMonotonicConfig {
        out: dir(folder),
        boundary,
        paper_scale,
        n: a.n,
        strain: a.strain,
        samples: a.samples.clone(),
        checkpoint_minutes: a.checkpoint_minutes,
        fluid_moduli: Vec::new(),
        constant_volume: false,
        ..Default::default()
    };
    for kind in [
        BoundaryKind::RigidBox,
        BoundaryKind::PeriodicCell,
        BoundaryKind::FlexibleMembrane,
    ] {
        let folder = format!("drained_loose_{}", config::column_name(kind));
        let mut c = loose(kind, &folder);
        c.drained = true;
        list.push(Experiment {
            folder,
            figures: DRAINED,
            label: match kind {
                BoundaryKind::RigidBox => "loose rigid box ",
                BoundaryKind::PeriodicCell => "loose periodic cell ",
                BoundaryKind::FlexibleMembrane => "loose membrane ",
            },
            job: Job::Monotonic(c),
        });
    }
    let mut membrane = loose(BoundaryKind::FlexibleMembrane, "undrained_membrane");
    membrane.fluid_moduli = vec![8e8, 2e9];
    list.push(Experiment {
        folder: "undrained_membrane".into(),
        figures: UNDRAINED,
        label: "membrane ",
        job: Job::Monotonic(membrane),
    });
    // The same tests with the pore pressure driven by the skeleton's volume (the trace of
    // the particle strain fit) instead of the Eq. 8 volume, which includes the latex's
    // creep into the surface voids: the compliance-corrected curves beside the raw ones.
    let mut skeleton = loose(
        BoundaryKind::FlexibleMembrane,
        "undrained_membrane_skeleton",
    );
    skeleton.fluid_moduli = vec![8e8, 2e9];
    skeleton.volume_source = VolumeSource::StrainFit;
    list.push(Experiment {
        folder: "undrained_membrane_skeleton".into(),
        figures: UNDRAINED,
        label: "membrane, u from the strain fit, ",
        job: Job::Monotonic(skeleton),
    });
    let mut cv = loose(BoundaryKind::RigidBox, "undrained_rigid_box");
    cv.constant_volume = true;
    list.push(Experiment {
        folder: "undrained_rigid_box".into(),
        figures: UNDRAINED,
        label: "rigid box ",
        job: Job::Monotonic(cv),
    });
    let cyclic = |boundary: BoundaryKind, folder: &str, kf: Vec<f64>| UndrainedCyclicConfig {
        out: dir(folder),
        boundary,
        paper_scale,
        n: a.n,
        samples: a.samples.clone(),
        checkpoint_minutes: a.checkpoint_minutes,
        fluid_moduli: kf,
        ..Default::default()
    };
    list.push(Experiment {
        folder: "cyclic_membrane".into(),
        figures: &[PaperFigure::Fig10, PaperFigure::Fig11],
        label: "membrane ",
        job: Job::Cyclic(cyclic(
            BoundaryKind::FlexibleMembrane,
            "cyclic_membrane",
            vec![8e8, 2e9],
        )),
    });
    let mut skeleton = cyclic(
        BoundaryKind::FlexibleMembrane,
        "cyclic_membrane_skeleton",
        vec![8e8, 2e9],
    );
    skeleton.volume_source = VolumeSource::StrainFit;
    list.push(Experiment {
        folder: "cyclic_membrane_skeleton".into(),
        figures: &[PaperFigure::Fig10, PaperFigure::Fig11],
        label: "membrane, u from the strain fit, ",
        job: Job::Cyclic(skeleton),
    });
    list.push(Experiment {
        folder: "cyclic_rigid_box".into(),
        figures: &[PaperFigure::Fig10],
        label: "rigid box ",
        job: Job::Cyclic(cyclic(
            BoundaryKind::RigidBox,
            "cyclic_rigid_box",
            vec![8e8],
        )),
    });
    for e in &mut list {
        a.set_knobs(&mut e.job);
    }
    list
}

impl Args {
    /// The preset, then the knobs given explicitly, on one experiment's configuration.
    fn set_knobs(&self, job: &mut Job) {
        match job {
            Job::Drained(c) => {
                if let Some(p) = self.preset {
                    p.apply(c);
                }
                c.inertia = self.inertia.unwrap_or(c.inertia);
                c.time_step_safety = self.time_step_safety.or(c.time_step_safety);
            }
            Job::Monotonic(c) => {
                if let Some(p) = self.preset {
                    p.apply(c);
                }
                c.inertia = self.inertia.unwrap_or(c.inertia);
                c.time_step_safety = self.time_step_safety.or(c.time_step_safety);
            }
            Job::Cyclic(c) => {
                if let Some(p) = self.preset {
                    p.apply(c);
                }
                c.time_step_safety = self.time_step_safety.or(c.time_step_safety);
            }
        }
    }
}

/// Where an experiment's folder stands.
enum State {
    /// Every test finished: their records.
    Finished(Runs),
    /// A checkpoint to continue from.
    Resume(PathBuf),
    /// Nothing usable yet.
    ToRun,
}

fn state(dir: &Path, tests: &[String]) -> State {
    let finished: Option<Runs> = tests
        .iter()
        .map(|t| {
            let path = dir.join(format!("{t}.csv"));
            let text = std::fs::read_to_string(&path).ok()?;
            if !text.lines().any(|l| l.starts_with("# stop: ")) {
                return None;
            }
            triaxial::read_csv(&text).ok().map(|r| (t.clone(), r))
        })
        .collect();
    if let Some(f) = finished {
        return State::Finished(f);
    }
    match tests
        .iter()
        .map(|t| dir.join(format!("{t}.checkpoint.json")))
        .find(|p| p.is_file())
    {
        Some(p) => State::Resume(p),
        None => State::ToRun,
    }
}

/// One line of the summary table: a run's start, peak and end (module docs' units).
fn summary_row(label: &str, r: &[Record]) -> Option<String> {
    let s = Summary::of(r)?;
    Some(format!(
        "{label:<44} {:>6.3} {:>5.2} {:>6.3} {:>8.1} {:>7.2} {:>6.2} {:>7.2} {:>8.1} {:>7.1} {:>7.1} {:>6.3}",
        s.e0,
        s.z0,
        s.a0,
        s.q_peak / 1e3,
        100.0 * s.eps_a_peak,
        s.phi_peak_deg,
        100.0 * s.eps_a_end,
        s.q_end / 1e3,
        s.p_eff_end / 1e3,
        s.u_end / 1e3,
        100.0 * s.eps_v_end,
    ))
}

/// Prints the summary table of every run drawn.
fn print_summary(runs: &[(String, Vec<Record>)]) {
    println!();
    println!(
        "{:<44} {:>6} {:>5} {:>6} {:>8} {:>7} {:>6} {:>7} {:>8} {:>7} {:>7} {:>6}",
        "run",
        "e0",
        "Z0",
        "A0",
        "q_pk kPa",
        "at %",
        "phi'",
        "end %",
        "q kPa",
        "p' kPa",
        "u kPa",
        "eps_v"
    );
    for (l, r) in runs {
        if let Some(row) = summary_row(l, r) {
            println!("{row}");
        }
    }
    println!("(e0 in the 95 % sphere; phi' the largest asin((s_a - s_rg)/(s_a + s_rg)) with the lateral stress on the grains, deg; at the end: axial strain, q, p', u and eps_v from the boundary's volume in %, > 0 contracting)");
}

/// Draws `figures` of `runs` into `out`, printing each file; false on an error.
fn draw(out: &Path, figures: &[PaperFigure], runs: &[(String, Vec<Record>)]) -> bool {
    let runs: Vec<(&str, &[Record])> = runs
        .iter()
        .map(|(l, r)| (l.as_str(), r.as_slice()))
        .collect();
    for f in figures {
        match f.draw(out, &runs) {
            Ok(paths) => {
                for p in paths {
                    println!("Fig. {}: wrote {}", f.number(), p.display());
                }
            }
            Err(e) => {
                eprintln!("error: Fig. {}: {e}", f.number());
                return false;
            }
        }
    }
    true
}

fn main() -> ExitCode {
    config::exit_quietly_on_closed_stdout();
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("error: {e}");
            }
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    if let Some(from) = &args.from {
        let fig6 = !args.fig6 || draw_fig6_from(&args.out, from);
        if args.figures.is_empty() {
            return if fig6 {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            };
        }
        let runs = match read_runs(from) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        for (l, r) in &runs {
            let last = r.last().map_or(0.0, |x| x.eps_a);
            println!(
                "run '{l}': {} records to eps_a = {:.2} %",
                r.len(),
                100.0 * last
            );
        }
        print_summary(&runs);
        return if draw(&args.out, &args.figures, &runs) && fig6 {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        };
    }
    let mut all: Runs = Vec::new();
    let mut drawn: Vec<(PaperFigure, Runs)> =
        args.figures.iter().map(|&f| (f, Vec::new())).collect();
    for mut e in experiments(&args) {
        let fig6 = args.fig6 && e.folder == "drained_dense";
        if !fig6 && !e.figures.iter().any(|f| args.figures.contains(f)) {
            continue;
        }
        let dir = args.out.join(&e.folder);
        let tests = e.tests();
        let st = state(&dir, &tests);
        let what = match &st {
            State::Finished(_) => "finished, read back".to_string(),
            State::Resume(p) => format!("continues from {}", p.display()),
            State::ToRun => "runs".to_string(),
        };
        println!("{}: tests {tests:?}: {what}", dir.display());
        if args.dry_run {
            continue;
        }
        match e.write_config(&dir) {
            Ok(p) => println!("{}: configuration written to {}", e.folder, p.display()),
            Err(err) => config::fail("config", err),
        }
        let ran = match st {
            State::Finished(r) => Ok(r),
            State::Resume(p) => e.run(Some(p.to_string_lossy().into_owned())),
            State::ToRun => e.run(None),
        };
        let runs = ran.unwrap_or_else(|err| config::fail(&err.what, err.error));
        for (name, records) in runs {
            println!(
                "{}: {name}: {} records, CSV {}",
                e.folder,
                records.len(),
                dir.join(format!("{name}.csv")).display()
            );
            let label = format!("{}{}", e.label, label(&name));
            all.push((label.clone(), records.clone()));
            for (f, r) in drawn.iter_mut() {
                if e.figures.contains(f) && (*f != PaperFigure::Fig10 || name == "kf_8e8") {
                    r.push((label.clone(), records.clone()));
                }
            }
        }
    }
    if args.dry_run {
        return ExitCode::SUCCESS;
    }
    print_summary(&all);
    for (f, runs) in &drawn {
        if !draw(&args.out, &[*f], runs) {
            return ExitCode::FAILURE;
        }
    }
    if args.fig6 && !draw_fig6(&args.out, &args.out.join("drained_dense"), args.strain) {
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
