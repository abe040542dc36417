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
use triaxial::checkpoint::TestPlan;
use triaxial::config::{self, fail, Cli, ExampleTests, TestStatus, UndrainedCyclicConfig};
use triaxial::{CyclicConfig, Drainage, Fluid, PreparedSample, Record};
use undrained_biot::PorePressureConfig;

const USAGE: &str = "undrained_cyclic: undrained cyclic triaxial test (paper Fig. 10-11)";

/// The file name of the test at fluid modulus `kf` \[Pa\].
fn case_name(kf: f64) -> String {
    format!("kf_{kf:e}").replace('.', "_")
}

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
    let sigma_c = cfg.cell_pressure;
    let spec = cfg.spec();
    let names: Vec<String> = cfg.fluid_moduli.iter().map(|&kf| case_name(kf)).collect();
    let mut tests = ExampleTests::new(&out, names, cfg.checkpoint_minutes, cfg.resume.as_deref())
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        });
    // Prepared when a test needs it (not when every test is read back or resumed).
    let mut sample: Option<(PreparedSample, String)> = None;
    let mut runs: Vec<(String, Vec<Record>)> = Vec::new();
    for &kf in &cfg.fluid_moduli {
        let name = case_name(kf);
        let status = tests
            .status(&name)
            .unwrap_or_else(|e| fail(&format!("{name}: --resume"), e));
        let r = match status {
            TestStatus::Done(records) => {
                println!(
                    "{name}: finished before the checkpoint; {} records read back",
                    records.len()
                );
                runs.push((name, records));
                continue;
            }
            TestStatus::Resume => {
                println!(
                    "{name}: resuming from {}",
                    cfg.resume.as_deref().unwrap_or("")
                );
                tests.resume(&name).unwrap_or_else(|e| fail(&name, e))
            }
            TestStatus::Fresh => {
                let (s, note) = sample.get_or_insert_with(|| {
                    config::prepare_undrained_sample(
                        &spec,
                        cfg.e0,
                        cfg.preparation.e0_tolerance,
                        cfg.nearest,
                        cfg.samples.as_deref(),
                    )
                    .unwrap_or_else(|e| fail("preparation failed", e))
                });
                let drainage = Drainage::Biot {
                    fluid: Fluid::Constant { bulk_modulus: kf },
                    config: PorePressureConfig {
                        back_pressure: cfg.back_pressure,
                        ..Default::default()
                    },
                    source: cfg.volume_source,
                };
                let mut cc = CyclicConfig::new(sigma_c, cfg.csr, cfg.period, cfg.cycles, drainage);
                cc.progress = true;
                cc.records.interval = 500;
                cc.quasi_static.max_inertia_number = 1e-3;
                let comments = vec![format!(
                    "undrained_cyclic {name} in {:?}, CSR {}, period {} s, back pressure {} Pa, {note}",
                    cfg.boundary, cfg.csr, cfg.period, cfg.back_pressure
                )];
                tests
                    .run(&name, s, &TestPlan::Cyclic(cc), comments)
                    .unwrap_or_else(|e| fail(&name, e))
            }
        };
        let last = r.records.last().expect("records");
        println!(
            "{name}: stopped by {:?} after {:.2} cycles: r_u = {:.3}, p' = {:.1} kPa, eps_a = {:.3} %, q_top {:.1} / q_bottom {:.1} kPa, max I {:.1e}",
            r.stop,
            last.cycle,
            last.r_u,
            last.p_eff / 1e3,
            100.0 * last.eps_a,
            last.q_top / 1e3,
            last.q_bottom / 1e3,
            r.max_inertia_number
        );
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        println!("{name}: CSV written to {}", tests.csv(&name).display());
        runs.push((name, r.records));
    }
    let used = out.join("config.toml");
    let text = config::to_toml(&cfg).unwrap_or_else(|e| fail("config", e));
    triaxial::vtk::write_file(&used, &text).unwrap_or_else(|e| fail("config", e));
    println!("configuration used: {}", used.display());
    #[cfg(feature = "plots")]
    {
        let r: Vec<(&str, &[Record])> = runs
            .iter()
            .map(|(n, r)| (n.as_str(), r.as_slice()))
            .collect();
        for p in triaxial::plot::record_plots(&out, "undrained_cyclic", &r)
            .unwrap_or_else(|e| fail("plots", e))
        {
            println!("plot written to {}", p.display());
        }
    }
    #[cfg(not(feature = "plots"))]
    let _ = runs;
}
