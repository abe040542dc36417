//! The paper's result figures (Fig. 4, 5, 7–11) drawn as SVG from the records of their runs.
//!
//! ```text
//! cargo run --release --example paper_figures -- --from docs/results/paper-scale-drained-15pct --figure 4,5
//! cargo run --release --example paper_figures -- --from out/undrained_monotonic --figure 7,8,9 --out out/figs
//! cargo run --release --example paper_figures -- --from DIR --all
//! ```
//!
//! `--from DIR` reads every record CSV in `DIR` (one run per file, the file's stem naming
//! it: `rigid_box`, `periodic_cell`, `flexible_membrane` as `drained_compare` writes them,
//! `kf_8e8`, `constant_volume` as `undrained_monotonic` and `undrained_cyclic` write them)
//! and draws each figure asked for (`--figure 4,5` or `--all`) into `--out` (default
//! `out/paper_figures`), one curve per run, with the paper's axes
//! (`triaxial::plot::PaperFigure`). It prints every file it wrote. The records of the
//! paper-scale drained runs to 15 % are shipped in `docs/results/`; the figures drawn from
//! them are in `docs/figures/` and discussed in `docs/paper-reproduction.md`.
//!
//! The runs themselves come from the examples that run each experiment (`drained_compare`
//! for Fig. 4–5, `undrained_monotonic` for Fig. 7–9, `undrained_cyclic` for Fig. 10–11),
//! which reuse saved samples with `--samples`; running them from here is not implemented
//! yet, and without `--from` this example says which command produces each figure's runs.
//! Fig. 6 (the velocity field) is drawn from particle states, not records.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use triaxial::plot::PaperFigure;
use triaxial::{read_csv_file, Record};

const USAGE: &str = "usage: paper_figures --from DIR (--figure 4,5,... | --all) [--out DIR]
  --from DIR     read every record CSV in DIR, one run per file (its stem names the run)
  --figure LIST  the paper's figures to draw, comma separated: 4, 5, 7, 8, 9, 10, 11
  --all          every one of them
  --out DIR      where the SVG files go (default out/paper_figures)";

struct Args {
    from: Option<PathBuf>,
    figures: Vec<PaperFigure>,
    out: PathBuf,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        from: None,
        figures: Vec::new(),
        out: PathBuf::from("out/paper_figures"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--from" => a.from = Some(PathBuf::from(value()?)),
            "--out" => a.out = PathBuf::from(value()?),
            "--all" => a.figures = PaperFigure::ALL.to_vec(),
            "--figure" => {
                for n in value()?.split(',') {
                    let k: u32 = n
                        .trim()
                        .parse()
                        .map_err(|_| format!("--figure: '{n}' is not a figure number"))?;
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
    if a.figures.is_empty() {
        return Err("no figure asked for: give --figure LIST or --all".into());
    }
    Ok(a)
}

/// The example that runs a figure's experiment.
fn producer(f: PaperFigure) -> &'static str {
    match f {
        PaperFigure::Fig4 | PaperFigure::Fig5 => "drained_compare -- --paper-scale --strain 0.15",
        PaperFigure::Fig7 | PaperFigure::Fig8 | PaperFigure::Fig9 => {
            "undrained_monotonic -- --paper-scale"
        }
        PaperFigure::Fig10 | PaperFigure::Fig11 => "undrained_cyclic -- --paper-scale",
    }
}

/// The run's name in the legend, from the file stem the examples give it.
fn label(stem: &str) -> String {
    match stem {
        "rigid_box" => "rigid box".into(),
        "periodic_cell" => "periodic cell".into(),
        "flexible_membrane" => "membrane".into(),
        "constant_volume" => "constant volume".into(),
        s => match s.strip_prefix("kf_") {
            Some(k) => format!("K_f = {} Pa", k.replace('_', ".")),
            None => s.into(),
        },
    }
}

/// Every record CSV of `dir` (label, records), by file name.
fn read_runs(dir: &Path) -> Result<Vec<(String, Vec<Record>)>, String> {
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

fn main() -> ExitCode {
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
    let Some(from) = &args.from else {
        eprintln!("error: running the experiments from paper_figures is not implemented; run them with their examples and pass their output folder as --from:");
        for f in &args.figures {
            eprintln!(
                "  Fig. {} ({}): cargo run --release --example {} --out DIR",
                f.number(),
                f.runs(),
                producer(*f)
            );
        }
        return ExitCode::from(2);
    };
    let runs = match read_runs(from) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let runs: Vec<(&str, &[Record])> = runs
        .iter()
        .map(|(l, r)| (l.as_str(), r.as_slice()))
        .collect();
    for (l, r) in &runs {
        let last = r.last().map_or(0.0, |x| x.eps_a);
        println!(
            "run '{l}': {} records to eps_a = {:.2} %",
            r.len(),
            100.0 * last
        );
    }
    for f in &args.figures {
        match f.draw(&args.out, &runs) {
            Ok(paths) => {
                for p in paths {
                    println!("Fig. {}: wrote {}", f.number(), p.display());
                }
            }
            Err(e) => {
                eprintln!("error: Fig. {}: {e}", f.number());
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
