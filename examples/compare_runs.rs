//! Compares test records against a reference run: the figures of the speed–accuracy study
//! (docs/speed-accuracy.md), from the CSV files any example writes.
//!
//! ```text
//! cargo run --release --example compare_runs -- REFERENCE.csv RUN.csv [RUN.csv ...]
//! cargo run --release --example compare_runs -- --thin 0.001 docs/results/paper-scale-drained-15pct/rigid_box.csv out/I1e-3/rigid_box.csv
//! ```
//!
//! Prints, for every file, one line `run=<path> records=<n> q_peak_kpa=<f> eps_a_peak=<f>
//! phi_peak_deg=<f> a_peak=<f> eps_v_5pct=<f> eps_a_end=<f> eps_v_end=<f>` and, for every
//! file after the first, one line of its errors against the first:
//! `error run=<path> q_peak_pct=<f> eps_a_peak=<f> phi_peak_deg=<f> a_peak=<f>
//! eps_v_5pct=<f> eps_v_10pct=<f> eps_v_end=<f>` ([`triaxial::Comparison`]: q_peak relative
//! in %, the others as differences; strains in %, compression positive, eps_v from the
//! boundary's volume; `NaN` where a run does not reach 5 % or 10 %). `--thin STEP` first thins every run to one record per `STEP` of axial strain
//! (`triaxial::thin_by_axial_strain`), the grid of the shipped results, so a run recorded
//! every 1,000 steps compares with a thinned reference on the same points. `eps_v_end`
//! compares the two runs at the smaller of their last axial strains.

use std::process::ExitCode;
use triaxial::{at_axial_strain, read_csv_file, thin_by_axial_strain, Comparison, Record, Summary};

const USAGE: &str = "usage: compare_runs [--thin STEP] REFERENCE.csv RUN.csv [RUN.csv ...]";

/// The figures compared, for one run.
struct Figures {
    s: Summary,
    eps_v_5: f64,
}

fn figures(r: &[Record]) -> Option<Figures> {
    Some(Figures {
        s: Summary::of(r)?,
        eps_v_5: at_axial_strain(r, 0.05, |x| x.eps_v).unwrap_or(f64::NAN),
    })
}

fn main() -> ExitCode {
    let mut thin = None;
    let mut files = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--thin" => match it.next().and_then(|v| v.parse::<f64>().ok()) {
                Some(t) if t > 0.0 && t.is_finite() => thin = Some(t),
                _ => {
                    eprintln!("error: --thin needs a positive axial strain step\n{USAGE}");
                    return ExitCode::from(2);
                }
            },
            "-h" | "--help" => {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            f => files.push(f.to_string()),
        }
    }
    if files.len() < 2 {
        eprintln!("error: give a reference and at least one run\n{USAGE}");
        return ExitCode::from(2);
    }
    let mut runs = Vec::new();
    for f in &files {
        let recs = match read_csv_file(std::path::Path::new(f)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {f}: {e}");
                return ExitCode::from(2);
            }
        };
        let recs = match thin {
            Some(t) => thin_by_axial_strain(&recs, t),
            None => recs,
        };
        let Some(fig) = figures(&recs) else {
            eprintln!("error: {f}: no record");
            return ExitCode::from(2);
        };
        println!(
            "run={f} records={} q_peak_kpa={:.1} eps_a_peak={:.3} phi_peak_deg={:.2} a_peak={:.3} eps_v_5pct={:.3} eps_a_end={:.3} eps_v_end={:.3}",
            recs.len(),
            fig.s.q_peak / 1e3,
            100.0 * fig.s.eps_a_peak,
            fig.s.phi_peak_deg,
            fig.s.a_peak,
            100.0 * fig.eps_v_5,
            100.0 * fig.s.eps_a_end,
            100.0 * fig.s.eps_v_end
        );
        runs.push((f.clone(), recs));
    }
    let (_, reference) = &runs[0];
    for (f, run) in &runs[1..] {
        let c = Comparison::of(reference, run).expect("both runs have records");
        println!(
            "error run={f} q_peak_pct={:+.2} eps_a_peak={:+.3} phi_peak_deg={:+.2} a_peak={:+.3} eps_v_5pct={:+.3} eps_v_10pct={:+.3} eps_v_end={:+.3}",
            c.q_peak_pct, c.eps_a_peak, c.phi_peak_deg, c.a_peak, c.eps_v_5pct, c.eps_v_10pct, c.eps_v_end
        );
    }
    ExitCode::SUCCESS
}
