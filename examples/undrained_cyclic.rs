//! Undrained cyclic triaxial test (paper Section 4.2, Fig. 10–11): e0 about 0.79, 400 kPa,
//! stress-controlled deviator cycles in the flexible membrane, stops at a cycle count, 5 %
//! double-amplitude axial strain or r_u = 0.95; K_f = 8e8 and 2e9 Pa.
//!
//! ```text
//! cargo run --release --example undrained_cyclic                  # default scale (minutes)
//! cargo run --release --example undrained_cyclic -- --paper-scale # 7,500 grains, 200 x 300 mm
//! cargo run --release --example undrained_cyclic -- --boundary PeriodicCell
//! options: --config examples/configs/undrained_cyclic.toml, or any key (--help)
//! ```
//!
//! The paper does not print its CSR; 0.2 is an ASSUMPTION. The period is in simulated
//! seconds, chosen so the loading stays near quasi-static (the records carry the inertia
//! number). Back pressure 300 kPa is an ASSUMPTION (see undrained_monotonic).

use std::path::PathBuf;
use triaxial::config::{self, fail, Cli, UndrainedCyclicConfig};
#[cfg(feature = "plots")]
use triaxial::Record;

const USAGE: &str = "undrained_cyclic: undrained cyclic triaxial test (paper Fig. 10-11)";

fn main() {
    config::exit_quietly_on_closed_stdout();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg: UndrainedCyclicConfig = match config::from_args(&args, USAGE) {
        Ok(Cli::Run(c)) => c,
        Ok(Cli::Help(h)) => {
            println!("{h}");
            return;
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2)
        }
    };
    let out = PathBuf::from(&cfg.out);
    let tests = config::run_undrained_cyclic(&cfg).unwrap_or_else(|e| fail(&e.what, e.error));
    let used = out.join("config.toml");
    let text = config::to_toml(&cfg).unwrap_or_else(|e| fail("config", e));
    triaxial::vtk::write_file(&used, &text).unwrap_or_else(|e| fail("config", e));
    println!("configuration used: {}", used.display());
    #[cfg(feature = "plots")]
    {
        let r: Vec<(&str, &[Record])> = tests
            .iter()
            .map(|t| (t.name.as_str(), t.result.records.as_slice()))
            .collect();
        for p in triaxial::plot::record_plots(&out, "undrained_cyclic", &r)
            .unwrap_or_else(|e| fail("plots", e))
        {
            println!("plot written to {}", p.display());
        }
    }
    #[cfg(not(feature = "plots"))]
    let _ = tests;
}
