//! The tables and the Pareto chart of the speed–accuracy study (docs/speed-accuracy.md)
//! from a folder of runs: each run's records (any example's CSV, thinned or not) and a
//! manifest that says what each run is.
//!
//! ```text
//! cargo run --release --example speed_accuracy -- docs/results/speed-accuracy-2000
//! cargo run --release --example speed_accuracy -- docs/results/speed-accuracy-2000 --svg docs/figures/speed-accuracy-2000/pareto.svg
//! ```
//!
//! The manifest, `manifest.txt` in the folder (comma separated), has the header
//! `boundary,knob,setting,run,reference,wall_s,steps,up_to`: the boundary's name, the knob
//! varied (`preset` for a preset's run), its setting as text, the run's CSV and its
//! reference's (file names in the folder), the shearing wall time \[s\] and the steps of the
//! whole run, and the axial strain \[-\] up to which the two are compared (`end`: all of
//! both; a strain, for a reference run only that far: both are cut at their first record
//! at or past it). Prints,
//! per knob, a Markdown table: setting, steps, wall time, and q_peak, the axial strain at
//! the peak, phi' at the peak, A at the peak, eps_v at 5 % and at 10 %, each with its error
//! against the run's reference ([`triaxial::Comparison`]; q_peak relative, the others
//! absolute, strains in %, eps_v > 0 contracting). `--svg PATH` also draws the Pareto chart:
//! |error in q_peak| against wall time, one colour per knob and boundary, the presets
//! circled.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use triaxial::plot::{scatter_chart, Series};
use triaxial::{at_axial_strain, read_csv_file, Comparison, Record, Summary};

const USAGE: &str = "usage: speed_accuracy FOLDER [--svg PATH]";

/// One row of the manifest.
struct Row {
    boundary: String,
    knob: String,
    setting: String,
    run: String,
    reference: String,
    wall_s: f64,
    steps: u64,
    up_to: f64,
}

fn read_manifest(dir: &Path) -> Result<Vec<Row>, String> {
    let path = dir.join("manifest.txt");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = "boundary,knob,setting,run,reference,wall_s,steps,up_to";
    match lines.next() {
        Some(h) if h.trim() == header => {}
        h => {
            return Err(format!(
                "{}: the first line must be `{header}`, found {h:?}",
                path.display()
            ))
        }
    }
    lines
        .enumerate()
        .map(|(k, l)| {
            let c: Vec<&str> = l.split(',').map(str::trim).collect();
            let bad = |what: &str| format!("{} line {}: {what}: {l}", path.display(), k + 2);
            if c.len() != 8 {
                return Err(bad("expected 8 fields"));
            }
            Ok(Row {
                boundary: c[0].into(),
                knob: c[1].into(),
                setting: c[2].into(),
                run: c[3].into(),
                reference: c[4].into(),
                wall_s: c[5].parse().map_err(|_| bad("wall_s is not a number"))?,
                steps: c[6].parse().map_err(|_| bad("steps is not a count"))?,
                up_to: match c[7] {
                    "end" => f64::INFINITY,
                    x => x
                        .parse()
                        .ok()
                        .filter(|e: &f64| *e > 0.0)
                        .ok_or_else(|| bad("up_to is neither `end` nor an axial strain > 0"))?,
                },
            })
        })
        .collect()
}

fn main() -> ExitCode {
    let mut dir = None;
    let mut svg = None;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--svg" => match it.next() {
                Some(p) => svg = Some(PathBuf::from(p)),
                None => {
                    eprintln!("error: --svg needs a file\n{USAGE}");
                    return ExitCode::from(2);
                }
            },
            "-h" | "--help" => {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            d if dir.is_none() => dir = Some(PathBuf::from(d)),
            other => {
                eprintln!("error: unexpected argument '{other}'\n{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    let Some(dir) = dir else {
        eprintln!("error: give the study's folder\n{USAGE}");
        return ExitCode::from(2);
    };
    match run(&dir, svg.as_deref()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(dir: &Path, svg: Option<&Path>) -> Result<(), String> {
    let rows = read_manifest(dir)?;
    let mut cache: BTreeMap<String, Vec<Record>> = BTreeMap::new();
    let mut load = |name: &str| -> Result<Vec<Record>, String> {
        if let Some(r) = cache.get(name) {
            return Ok(r.clone());
        }
        let path = dir.join(name);
        let r = read_csv_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        cache.insert(name.into(), r.clone());
        Ok(r)
    };
    // Knobs in the order the manifest first names them.
    let mut knobs: Vec<String> = Vec::new();
    let mut per_knob: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let mut marked = Vec::new();
    // Chart series (knob, boundary) in the order they first appear.
    let mut order: Vec<String> = Vec::new();
    for r in &rows {
        if !knobs.contains(&r.knob) {
            knobs.push(r.knob.clone());
        }
    }
    for knob in &knobs {
        println!("\n### {knob}\n");
        println!("| boundary | setting | steps | wall time s | q_peak kPa (error) | eps_a at the peak % (error) | phi' deg (error) | A at the peak (error) | eps_v at 5 % (error) | eps_v at 10 % (error) |");
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for r in rows.iter().filter(|r| &r.knob == knob) {
            // Up to the first record at or past `up_to`, so that values at `up_to` itself
            // are interpolated, not lost.
            let cut = |recs: Vec<Record>| -> Vec<Record> {
                let end = recs
                    .iter()
                    .position(|x| x.eps_a >= r.up_to)
                    .map_or(recs.len(), |k| k + 1);
                recs[..end].to_vec()
            };
            let (run, reference) = (cut(load(&r.run)?), cut(load(&r.reference)?));
            let (Some(s), Some(c)) = (Summary::of(&run), Comparison::of(&reference, &run)) else {
                return Err(format!("{}: no record", r.run));
            };
            let v = |eps: f64| at_axial_strain(&run, eps, |x| x.eps_v).map(|v| 100.0 * v);
            let cell = |x: Option<f64>, e: f64| match x {
                Some(x) if r.run == r.reference => format!("{x:.3}"),
                Some(x) => format!("{x:.3} ({e:+.3})"),
                None => "–".into(),
            };
            let mut setting = if r.run == r.reference {
                format!("{} (reference)", r.setting)
            } else {
                r.setting.clone()
            };
            if r.up_to.is_finite() {
                let pct = format!("{:.3}", 100.0 * r.up_to);
                setting += &format!(", to {} %", pct.trim_end_matches('0').trim_end_matches('.'));
            }
            let with = |x: f64, e: f64, digits: usize| {
                if r.run == r.reference {
                    format!("{x:.digits$}")
                } else {
                    format!("{x:.digits$} ({e:+.digits$})")
                }
            };
            println!(
                "| {} | {setting} | {} | {:.0} | {} | {} | {} | {} | {} | {} |",
                r.boundary,
                r.steps,
                r.wall_s,
                if r.run == r.reference {
                    format!("{:.1}", s.q_peak / 1e3)
                } else {
                    format!("{:.1} ({:+.1} %)", s.q_peak / 1e3, c.q_peak_pct)
                },
                with(100.0 * s.eps_a_peak, c.eps_a_peak, 2),
                with(s.phi_peak_deg, c.phi_peak_deg, 2),
                with(s.a_peak, c.a_peak, 3),
                cell(v(0.05), c.eps_v_5pct),
                cell(v(0.10), c.eps_v_10pct),
            );
            if r.run != r.reference {
                let point = (r.wall_s, c.q_peak_pct.abs());
                let series = format!("{knob}, {}", r.boundary);
                if !order.contains(&series) {
                    order.push(series.clone());
                }
                per_knob.entry(series).or_default().push(point);
                if r.knob == "preset" {
                    marked.push((format!("{} ({})", r.setting, r.boundary), point.0, point.1));
                }
            }
        }
    }
    if let Some(path) = svg {
        let series: Vec<Series> = order
            .iter()
            .filter_map(|k| {
                per_knob.get(k).map(|p| Series {
                    label: k.clone(),
                    points: p.clone(),
                })
            })
            .collect();
        scatter_chart(
            path,
            "speed against accuracy",
            "shearing wall time [s]",
            "|error in q_peak| [%]",
            &series,
            &marked,
        )
        .map_err(|e| e.to_string())?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}
