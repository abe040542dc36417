//! The paper's Section 3.2 comparison: the same grading, grain count, void ratio target and
//! contact law, drained at 400 kPa, in a rigid box and a periodic cell (the flexible
//! membrane is not driven by `triaxial` yet and is reported as such, with no numbers).
//!
//! ```text
//! cargo run --release --example drained_compare                 # default scale, a few minutes
//! cargo run --release --example drained_compare -- --paper-scale # 7,500 grains, 200 x 200 x 300 mm
//! options: --out DIR (default out/drained_compare)  --n N  --strain EPS  --inertia I  --e0 E
//! ```
//!
//! Prints a table of the initial coordination number and fabric anisotropy, the peak
//! deviator and its strain, and the volumetric strain at the end; writes one CSV per
//! boundary (SPEC §6 columns with units) and a VTK snapshot of the particles at the end.

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use std::time::Instant;
use triaxial::{
    prepare, prepare_to_void_ratio, write_csv_file, MonotonicConfig, PreparedSample, SampleSpec,
    SpecimenShape, TriaxialError,
};

struct Args {
    paper: bool,
    out: PathBuf,
    n: Option<usize>,
    strain: f64,
    inertia: f64,
    e0: f64,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        paper: false,
        out: PathBuf::from("out/drained_compare"),
        n: None,
        strain: 0.10,
        inertia: 1e-4,
        e0: 0.668,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut val = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match k.as_str() {
            "--paper-scale" => a.paper = true,
            "--out" => a.out = PathBuf::from(val("--out")?),
            "--n" => a.n = Some(val("--n")?.parse().map_err(|e| format!("--n: {e}"))?),
            "--strain" => {
                a.strain = val("--strain")?
                    .parse()
                    .map_err(|e| format!("--strain: {e}"))?
            }
            "--inertia" => {
                a.inertia = val("--inertia")?
                    .parse()
                    .map_err(|e| format!("--inertia: {e}"))?
            }
            "--e0" => a.e0 = val("--e0")?.parse().map_err(|e| format!("--e0: {e}"))?,
            "-h" | "--help" => {
                println!("see the header of examples/drained_compare.rs");
                std::process::exit(0);
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    Ok(a)
}

/// Prepares at the target void ratio if the friction bracket reaches it, else at the
/// densest end, saying so.
fn sample(spec: &SampleSpec, e0: f64) -> Result<(PreparedSample, String), TriaxialError> {
    match prepare_to_void_ratio(spec, e0, 0.01, 0.02, 0.5, 6) {
        Ok((s, search)) => {
            let note = format!(
                "e0 {:.3} (target {e0}, prep friction {:.3}, {} trials{})",
                search.reached,
                search.friction,
                search.trials.len(),
                if search.converged {
                    ""
                } else {
                    ", not within 0.01"
                }
            );
            Ok((s, note))
        }
        Err(TriaxialError::VoidRatioUnreachable { e_low, e_high, .. }) => {
            let mut sp = spec.clone();
            sp.preparation_friction = if (e_low - e0).abs() < (e_high - e0).abs() {
                0.02
            } else {
                0.5
            };
            let s = prepare(&sp)?;
            let note = format!(
                "e0 {:.3}: target {e0} outside [{e_low:.3}, {e_high:.3}] reachable with prep friction 0.02-0.5",
                s.report.void_ratio
            );
            Ok((s, note))
        }
        Err(e) => Err(e),
    }
}

fn main() {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let sigma_c = 400e3;
    // Default: 400 grains in a 100 x 100 x 150 mm specimen (the paper's shape at half
    // size); paper scale: 7,500 grains in 200 x 200 x 300 mm.
    let (n, shape) = if args.paper {
        (
            args.n.unwrap_or(7500),
            SpecimenShape::Box {
                width_x: 0.2,
                width_y: 0.2,
                height: 0.3,
            },
        )
    } else {
        (
            args.n.unwrap_or(400),
            SpecimenShape::Box {
                width_x: 0.1,
                width_y: 0.1,
                height: 0.15,
            },
        )
    };
    println!(
        "drained compression at {} kPa: {n} grains, Toyoura grading scaled to fill, e0 target {}, to eps_a = {} at I = {:e}",
        sigma_c / 1e3, args.e0, args.strain, args.inertia
    );
    let mut rows = Vec::new();
    for kind in [BoundaryKind::RigidBox, BoundaryKind::PeriodicCell] {
        let t = Instant::now();
        let mut spec = SampleSpec::new(kind, shape, n, sigma_c);
        spec.seed = 2024;
        let (s, note) = match sample(&spec, args.e0) {
            Ok(x) => x,
            Err(e) => {
                eprintln!("{kind:?}: preparation failed: {e}");
                std::process::exit(1);
            }
        };
        println!(
            "{kind:?}: prepared in {:.0} s: {note}",
            t.elapsed().as_secs_f64()
        );
        let p = s.world.particles();
        let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / p.len() as f64;
        let rate = args.inertia / (d * (spec.grain_density / sigma_c).sqrt());
        let mut cfg = MonotonicConfig::drained(sigma_c, rate, args.strain);
        cfg.progress = true;
        cfg.records.interval = 1000;
        cfg.quasi_static.max_inertia_number = args.inertia * 1.5;
        cfg.vtk_at = vec![0.0, 0.5 * args.strain, args.strain];
        let t = Instant::now();
        let r = match s.run_monotonic(&cfg) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{kind:?}: test failed: {e}");
                std::process::exit(1);
            }
        };
        println!(
            "{kind:?}: sheared in {:.0} s ({} records)",
            t.elapsed().as_secs_f64(),
            r.records.len()
        );
        for w in &r.warnings {
            println!("{kind:?}: warning: {w}");
        }
        let name = match kind {
            BoundaryKind::RigidBox => "rigid_box",
            _ => "periodic_cell",
        };
        let csv = args.out.join(format!("{name}.csv"));
        let comments = vec![format!(
            "drained_compare {kind:?}: n {n}, sigma_c {sigma_c} Pa, rate {rate} 1/s, {note}"
        )];
        if let Err(e) = write_csv_file(&csv, &r.records, &comments) {
            eprintln!("{e}");
            std::process::exit(1);
        }
        for (k, snap) in r.vtk.iter().enumerate() {
            let path = args.out.join(format!("{name}_{k}.vtk"));
            if let Err(e) = triaxial::vtk::write_file(&path, &snap.text) {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
        rows.push((kind, s.report.void_ratio, r, csv));
    }
    println!();
    println!(
        "{:<17} {:>6} {:>6} {:>7} {:>10} {:>11} {:>10} {:>9}",
        "boundary", "e0", "Z0", "A0", "q_peak kPa", "eps_a pk %", "eps_v end %", "max I"
    );
    for (kind, e0, r, _) in &rows {
        let first = &r.records[0];
        let peak = r.peak().expect("records");
        let last = r.records.last().expect("records");
        println!(
            "{:<17} {:>6.3} {:>6.2} {:>7.3} {:>10.1} {:>11.2} {:>10.2} {:>9.1e}",
            format!("{kind:?}"),
            e0,
            first.z,
            first.fabric_a,
            peak.q / 1e3,
            100.0 * peak.eps_a,
            100.0 * last.eps_v,
            r.max_inertia_number
        );
    }
    println!(
        "{:<17} not available yet: triaxial does not drive the FlexibleMembrane boundary yet (no numbers)",
        "FlexibleMembrane"
    );
    println!();
    for (kind, _, _, csv) in &rows {
        println!(
            "{kind:?}: CSV written to {} (VTK snapshots at eps_a = 0, half, end beside it)",
            csv.display()
        );
    }
}
