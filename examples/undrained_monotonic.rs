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

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use triaxial::checkpoint::TestPlan;
use triaxial::config::{self, fail, Cli, ExampleTests, TestStatus, UndrainedMonotonicConfig};
use triaxial::{Drainage, Fluid, InertiaPolicy, MonotonicConfig, PreparedSample, Record};
use undrained_biot::PorePressureConfig;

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
    let sigma_c = cfg.cell_pressure;
    let spec = cfg.spec();
    let mut cases: Vec<(String, Drainage)> = cfg
        .fluid_moduli
        .iter()
        .map(|&kf| {
            (
                format!("kf_{kf:e}").replace('.', "_"),
                Drainage::Biot {
                    fluid: Fluid::Constant { bulk_modulus: kf },
                    config: PorePressureConfig {
                        back_pressure: cfg.back_pressure,
                        ..Default::default()
                    },
                    source: cfg.volume_source,
                },
            )
        })
        .collect();
    if cfg.constant_volume && cfg.boundary != BoundaryKind::FlexibleMembrane {
        cases.push(("constant_volume".into(), Drainage::ConstantVolume));
    }
    let names: Vec<String> = cases.iter().map(|(n, _)| n.clone()).collect();
    let mut tests = ExampleTests::new(&out, names, cfg.checkpoint_minutes, cfg.resume.as_deref())
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        });
    // Prepared when a test needs it (not when every test is read back or resumed).
    let mut sample: Option<(PreparedSample, String)> = None;
    let mut runs: Vec<(String, Vec<Record>)> = Vec::new();
    let mut table = Vec::new();
    for (name, drainage) in cases {
        let status = tests
            .status(&name)
            .unwrap_or_else(|e| fail(&format!("{name}: --resume"), e));
        let r = match status {
            TestStatus::Done(records) => {
                println!(
                    "{name}: finished before the checkpoint; {} records read back",
                    records.len()
                );
                let imax = records.iter().map(|x| x.inertia).fold(0.0, f64::max);
                table.push((
                    name.clone(),
                    "(read back)".to_string(),
                    *records.last().expect("records"),
                    imax,
                ));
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
                let p = s.world.particles();
                let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / p.len() as f64;
                let rate = cfg.inertia / (d * (spec.grain_density / sigma_c).sqrt());
                let mut mc = MonotonicConfig::drained(sigma_c, rate, cfg.strain);
                mc.drainage = drainage;
                mc.progress = true;
                mc.records.interval = 1000;
                if cfg.limit_rate {
                    mc.quasi_static.max_inertia_number = cfg.inertia;
                    mc.quasi_static.policy = InertiaPolicy::LimitRate;
                } else {
                    mc.quasi_static.max_inertia_number = 1.5 * cfg.inertia;
                }
                mc.vtk_at = vec![0.5 * cfg.strain, cfg.strain];
                let comments = vec![format!(
                    "undrained_monotonic {name} in {:?}, sigma_c {sigma_c} Pa, back pressure {} Pa, volume source {:?}, {note}",
                    cfg.boundary, cfg.back_pressure, cfg.volume_source
                )];
                tests
                    .run(&name, s, &TestPlan::Monotonic(mc), comments)
                    .unwrap_or_else(|e| fail(&name, e))
            }
        };
        for w in &r.warnings {
            println!("{name}: warning: {w}");
        }
        for (k, snap) in r.vtk.iter().enumerate() {
            let path = out.join(format!("{name}_{k}.vtk"));
            triaxial::vtk::write_file(&path, &snap.text).unwrap_or_else(|e| fail("vtk", e));
            if let Some(m) = &snap.membrane {
                let path = out.join(format!("{name}_membrane_{k}.vtk"));
                triaxial::vtk::write_file(&path, m).unwrap_or_else(|e| fail("vtk", e));
            }
        }
        println!(
            "{name}: stop {:?}; CSV written to {}",
            r.stop,
            tests.csv(&name).display()
        );
        table.push((
            name.clone(),
            format!("{:?}", r.stop),
            *r.records.last().expect("records"),
            r.max_inertia_number,
        ));
        runs.push((name, r.records));
    }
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
        let r: Vec<(&str, &[Record])> = runs
            .iter()
            .map(|(n, r)| (n.as_str(), r.as_slice()))
            .collect();
        for p in triaxial::plot::record_plots(&out, "undrained_monotonic", &r)
            .unwrap_or_else(|e| fail("plots", e))
        {
            println!("plot written to {}", p.display());
        }
    }
    #[cfg(not(feature = "plots"))]
    let _ = runs;
}
