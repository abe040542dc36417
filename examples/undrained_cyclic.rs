//! Undrained cyclic triaxial test (paper Section 4.2, Fig. 10–11): e0 about 0.79, 400 kPa,
//! stress-controlled deviator cycles, stops at a cycle count, 5 % double-amplitude axial
//! strain or r_u = 0.95; K_f = 8e8 and 2e9 Pa.
//!
//! ```text
//! cargo run --release --example undrained_cyclic
//! options: --out DIR (default out/undrained_cyclic)  --n N  --csr CSR (default 0.2)
//!          --cycles N (default 20)  --period T [s] (default 0.05)
//! ```
//!
//! NOTE: the paper runs this test in the flexible membrane, which `triaxial` does not drive
//! yet. This example runs it in the periodic cell and says so. The paper does not print its
//! CSR; 0.2 is an assumption. The period is in simulated seconds, chosen so the loading
//! stays near quasi-static (the records carry the inertia number).

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use triaxial::{
    prepare_to_void_ratio, write_csv_file, CyclicConfig, Drainage, Fluid, SampleSpec,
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
    let out = PathBuf::from(arg("--out", "out/undrained_cyclic".to_string()));
    let n: usize = arg("--n", 500);
    let csr: f64 = arg("--csr", 0.2);
    let cycles: f64 = arg("--cycles", 20.0);
    let period: f64 = arg("--period", 0.05);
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
        "prepared {} grains: e0 = {:.3} (target 0.79, prep friction {:.3})",
        s.report.n_particles, search.reached, search.friction
    );
    for (name, kf) in [("kf_8e8", 8e8), ("kf_2e9", 2e9)] {
        let drainage = Drainage::Biot {
            fluid: Fluid::Constant { bulk_modulus: kf },
            config: PorePressureConfig {
                back_pressure: BACK_PRESSURE,
                ..Default::default()
            },
            source: VolumeSource::Boundary,
        };
        let mut cfg = CyclicConfig::new(sigma_c, csr, period, cycles, drainage);
        cfg.progress = true;
        cfg.records.interval = 500;
        cfg.quasi_static.max_inertia_number = 1e-3;
        let r = match s.run_cyclic(&cfg) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1)
            }
        };
        let last = r.records.last().expect("records");
        println!(
            "{name}: stopped by {:?} after {:.2} cycles: r_u = {:.3}, p' = {:.1} kPa, eps_a = {:.3} %, max I {:.1e}",
            r.stop, last.cycle, last.r_u, last.p_eff / 1e3, 100.0 * last.eps_a, r.max_inertia_number
        );
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        let csv = out.join(format!("{name}.csv"));
        let note = vec![format!(
            "undrained_cyclic {name} in PeriodicCell (membrane not available), CSR {csr}, period {period} s, e0 {}",
            search.reached
        )];
        if let Err(e) = write_csv_file(&csv, &r.records, &note) {
            eprintln!("{e}");
            std::process::exit(1)
        }
        println!("{name}: CSV written to {}", csv.display());
    }
}
