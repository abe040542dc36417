//! Undrained monotonic compression (paper Section 4.1, Fig. 7–9): e0 about 0.79, 400 kPa,
//! K_f = 8e8 and 2e9 Pa, plus the constant-volume test for reference.
//!
//! ```text
//! cargo run --release --example undrained_monotonic            # default scale
//! options: --out DIR (default out/undrained_monotonic)  --n N  --strain EPS  --inertia I
//! ```
//!
//! NOTE: the paper runs this test in the flexible membrane, which `triaxial` does not drive
//! yet (boundary-conditions has no FlexibleMembrane). This example runs it in the periodic
//! cell instead and says so in its output and CSV headers. In a periodic cell the "top" and
//! "bottom" platen deviators are the same Love–Weber value and eps_x, eps_y are the cell's
//! lateral strains, so the heterogeneity of Fig. 9 cannot appear here.

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use triaxial::{
    prepare_to_void_ratio, write_csv_file, Drainage, Fluid, MonotonicConfig, SampleSpec,
    SpecimenShape, VolumeSource,
};
use undrained_biot::PorePressureConfig;

/// Back pressure of the pore fluid [Pa, gauge] (ASSUMPTION: a typical laboratory value; the
/// paper does not give one). Without it a dilating sample at 400 kPa cell pressure would
/// bring the absolute pore pressure below zero, which undrained-biot refuses (cavitation).
const BACK_PRESSURE: f64 = 300e3;

fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let a: Vec<String> = std::env::args().collect();
    match a.iter().position(|x| x == name) {
        Some(k) => match a.get(k + 1).and_then(|v| v.parse().ok()) {
            Some(v) => v,
            None => {
                eprintln!("error: {name} needs a valid value");
                std::process::exit(2)
            }
        },
        None => default,
    }
}

fn main() {
    let out = PathBuf::from(arg("--out", "out/undrained_monotonic".to_string()));
    let n: usize = arg("--n", 500);
    let strain: f64 = arg("--strain", 0.05);
    let inertia: f64 = arg("--inertia", 1e-4);
    let sigma_c = 400e3;
    println!(
        "NOTE: triaxial does not drive the FlexibleMembrane yet; running in the periodic cell."
    );
    let shape = SpecimenShape::Box {
        width_x: 0.1,
        width_y: 0.1,
        height: 0.15,
    };
    let mut spec = SampleSpec::new(BoundaryKind::PeriodicCell, shape, n, sigma_c);
    spec.seed = 79;
    spec.expected_solid_fraction = 1.0 / 1.79;
    let (s, search) = match prepare_to_void_ratio(&spec, 0.79, 0.01, 0.1, 1.0, 6) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("preparation failed: {e}");
            std::process::exit(1)
        }
    };
    println!(
        "prepared {} grains: e0 = {:.3} (target 0.79, prep friction {:.3}, converged {})",
        s.report.n_particles, search.reached, search.friction, search.converged
    );
    let p = s.world.particles();
    let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / p.len() as f64;
    let rate = inertia / (d * (spec.grain_density / sigma_c).sqrt());
    let cases: [(&str, Drainage); 3] = [
        ("kf_8e8", biot(8e8)),
        ("kf_2e9", biot(2e9)),
        ("constant_volume", Drainage::ConstantVolume),
    ];
    println!(
        "{:<16} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "case", "q_end kPa", "p'_end kPa", "u_end kPa", "eps_v %", "max I"
    );
    for (name, drainage) in cases {
        let mut cfg = MonotonicConfig::drained(sigma_c, rate, strain);
        cfg.drainage = drainage;
        cfg.progress = true;
        cfg.records.interval = 1000;
        cfg.quasi_static.max_inertia_number = 1.5 * inertia;
        let r = match s.run_monotonic(&cfg) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1)
            }
        };
        let last = r.records.last().expect("records");
        println!(
            "{:<16} {:>10.1} {:>10.1} {:>10.1} {:>10.3} {:>10.1e}",
            name,
            last.q / 1e3,
            last.p_eff / 1e3,
            last.u / 1e3,
            100.0 * last.eps_v,
            r.max_inertia_number
        );
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        let csv = out.join(format!("{name}.csv"));
        let note = vec![format!(
            "undrained_monotonic {name} in PeriodicCell (membrane not available), sigma_c {sigma_c} Pa, e0 {}",
            search.reached
        )];
        if let Err(e) = write_csv_file(&csv, &r.records, &note) {
            eprintln!("{e}");
            std::process::exit(1)
        }
        println!("{name}: CSV written to {}", csv.display());
    }
}

fn biot(kf: f64) -> Drainage {
    Drainage::Biot {
        fluid: Fluid::Constant { bulk_modulus: kf },
        config: PorePressureConfig {
            back_pressure: BACK_PRESSURE,
            ..Default::default()
        },
        source: VolumeSource::Boundary,
    }
}
