//! Where the grains' own step estimate sits below the step at which the energy of a dense
//! packing stops being bounded.
//!
//! ```text
//! cargo run --release --example step_stability -- [--steps N] [--file PATH]
//! ```
//! Loads the shipped dense 7,500-sphere periodic packing (`benches/data/dense7500.dump`,
//! Z = 4.9), gives every grain a seeded random velocity whose kinetic energy is 1 % of the
//! elastic energy of the packing (to excite every mode), and runs `N` steps (default
//! 4,000) at a forced step of `f` times dem-core's estimate (`World::stable_time_step`:
//! every Verlet pair counted, safety factor 0.8 included), for `f` from 1 to 8, with the
//! LIGGGHTS reference springs (k_n = 1e6 N/m, k_t = 2.857e5 N/m, friction 0.5, rolling 0.1)
//! without viscous damping and with it (2e4 / 1e4 1/s), no local damping. A passive packing
//! in a fixed periodic box can only lose energy, so the run is **bounded** when the largest
//! `kinetic + elastic` energy over the run stays at most 1 % above the start
//! (`growth <= 1.01`) and nothing became non-finite. Prints one line per factor and law:
//! `factor=<f> dt_s=<dt> damping=<yes|no> growth=<max E / E0> bounded=<true|false>`.

use dem_core::dump::read_lammps_dump;
use dem_core::{Domain, LinearSpring, Particles, PeriodicCell, Vec3, World, WorldConfig};
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut steps = 4000u64;
    let mut file = std::path::PathBuf::from("benches/data/dense7500.dump");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--steps", Some(v)) => match v.parse() {
                Ok(n) if n > 0 => steps = n,
                _ => {
                    eprintln!("--steps: '{v}' is not a positive integer");
                    return ExitCode::from(2);
                }
            },
            ("--file", Some(v)) => file = v.into(),
            _ => {
                eprintln!("usage: step_stability [--steps N] [--file PATH]");
                return ExitCode::from(2);
            }
        }
    }
    match run(steps, &file) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn total(w: &World<LinearSpring>) -> f64 {
    let e = w.energy();
    e.kinetic_translational + e.kinetic_rotational + e.elastic
}

fn run(steps: u64, file: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let d = read_lammps_dump(file)?;
    let parts = Particles::new(d.position.clone(), d.radius.clone(), 2650.0)?;
    let cell = PeriodicCell::orthorhombic(d.box_lo, d.box_hi)?;
    let cfg = WorldConfig {
        skin: Some(1e-3),
        local_damping: 0.0,
        ..Default::default()
    };
    for damped in [false, true] {
        let law = LinearSpring {
            gamma_n: if damped { 2e4 } else { 0.0 },
            gamma_t: if damped { 1e4 } else { 0.0 },
            ..LinearSpring::liggghts_benchmark()
        };
        let base = World::new(
            parts.clone(),
            Domain::Periodic(cell.clone()),
            law,
            cfg.clone(),
        )?;
        let estimate = base.stable_time_step();
        let e_elastic = base.energy().elastic;
        // Seeded random velocities (splitmix64), scaled to 1 % of the elastic energy.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let dv: Vec<Vec3> = (0..parts.len())
            .map(|_| Vec3::new(next(), next(), next()))
            .collect();
        let ke1: f64 = (0..parts.len())
            .map(|i| 0.5 * base.particles().mass[i] * dv[i].norm_squared())
            .sum();
        let scale = (0.01 * e_elastic / ke1).sqrt();
        let dv: Vec<Vec3> = dv.iter().map(|v| v * scale).collect();
        for factor in [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0] {
            let mut w = base.clone();
            w.add_velocities(&dv)?;
            w.force_time_step(factor * estimate)?;
            let e0 = total(&w);
            let mut max = e0;
            let mut finite = true;
            for k in 0..steps {
                if w.step().is_err() {
                    finite = false;
                    break;
                }
                if k % 50 == 49 {
                    let e = total(&w);
                    if !e.is_finite() {
                        finite = false;
                        break;
                    }
                    max = max.max(e);
                }
            }
            let growth = max / e0;
            println!(
                "factor={factor} dt_s={:.4e} damping={} growth={growth:.4} bounded={}",
                factor * estimate,
                if damped { "yes" } else { "no" },
                finite && growth <= 1.01
            );
        }
    }
    Ok(())
}
