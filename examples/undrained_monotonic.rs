//! Undrained monotonic compression (paper Section 4.1, Fig. 7–9): e0 about 0.79, 400 kPa,
//! K_f = 8e8 and 2e9 Pa, in the flexible membrane, with the deviators on the top and the
//! bottom platen and the lateral strains eps_xx, eps_yy of the particle strain fit.
//!
//! ```text
//! cargo run --release --example undrained_monotonic                  # default scale (minutes)
//! cargo run --release --example undrained_monotonic -- --paper-scale # 7,500 grains, 200 x 300 mm
//! cargo run --release --example undrained_monotonic -- --boundary PeriodicCell  # + constant volume
//! options: --config examples/configs/undrained_monotonic.toml, or any key (--help)
//! ```
//!
//! On the membrane the pore pressure follows undrained-biot from the Eq. 8 volume (or the
//! strain-fit trace: `--volume-source StrainFit`) and the membrane carries the effective cell
//! pressure `sigma_c - u`, set every step. The constant-volume variant runs only on the
//! rigid box and the periodic cell (a membrane cannot hold a volume). Back pressure 300 kPa
//! is an ASSUMPTION (the paper gives none; a dilating sample would cavitate without it).

use std::path::PathBuf;
use triaxial::config::{self, fail, Cli, UndrainedMonotonicConfig};
use triaxial::Record;

const USAGE: &str =
    "undrained_monotonic: undrained triaxial compression, K_f = 8e8 and 2e9 Pa (paper Fig. 7-9)";

fn main() {
    config::exit_quietly_on_closed_stdout();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg: UndrainedMonotonicConfig = match config::from_args(&args, USAGE) {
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
    let tests = config::run_undrained_monotonic(&cfg).unwrap_or_else(|e| fail(&e.what, e.error));
    let table: Vec<(String, String, Record, f64)> = tests
        .iter()
        .map(|t| {
            let stop = if t.read_back {
                "(read back)".to_string()
            } else {
                format!("{:?}", t.result.stop)
            };
            let last = *t.result.records.last().expect("records");
            (t.name.clone(), stop, last, t.result.max_inertia_number)
        })
        .collect();
    println!();
    println!(
        "{:<16} {:<14} {:>9} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}",
        "case",
        "stop",
        "q kPa",
        "q_top kPa",
        "q_bot kPa",
        "p' kPa",
        "u kPa",
        "eps_xx %",
        "eps_yy %",
        "max I"
    );
    for (name, stop, last, imax) in &table {
        println!(
            "{:<16} {:<14} {:>9.1} {:>10.1} {:>10.1} {:>10.1} {:>9.1} {:>9.3} {:>9.3} {:>9.1e}",
            name,
            stop,
            last.q / 1e3,
            last.q_top / 1e3,
            last.q_bottom / 1e3,
            last.p_eff / 1e3,
            last.u / 1e3,
            100.0 * last.strain_xx,
            100.0 * last.strain_yy,
            imax
        );
    }
    println!("(at the end of each test; stop: TargetStrain, or Cavitation when the pore pressure reached the cavitation limit, where the test ends as a laboratory test would (raise --back-pressure to go further); eps_xx, eps_yy from the particle strain fit, compression positive)");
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
        for p in triaxial::plot::record_plots(&out, "undrained_monotonic", &r)
            .unwrap_or_else(|e| fail("plots", e))
        {
            println!("plot written to {}", p.display());
        }
    }
    #[cfg(not(feature = "plots"))]
    let _ = tests;
}
