//! Contact-kernel throughput on a dense periodic packing, for comparing machines and codes.
//!
//! ```text
//! cargo run --release --example dense_throughput -- [--steps N] [--threads T] [--file PATH]
//! ```
//! Loads a LAMMPS dump (`id radius x y z`, periodic box bounds; default
//! `benches/data/dense7500.dump`), steps it `N` times (default 20000, about 15 s on two
//! idle cores) with `T` rayon threads (default: all cores) using the parameters of the
//! LIGGGHTS reference run (linear spring k_n = 1e6 N/m, k_t = 2.857e5 N/m, friction 0.5,
//! rolling friction 0.1, viscous damping 2e4 / 1e4 1/s, dt = 2e-6 s, skin 1 mm, no local
//! damping, density 2650 kg/m^3) and prints exactly one line:
//! `particle_steps_per_s=<number> threads=<T> coordination=<Z>`
//! with Z = 2 N_c / N over all particles (positive overlap) at the end of the run.
//!
//! `--details` adds one line on stderr for A/B comparisons: microseconds per step spent in
//! the neighbour search, contact forces and integration (the engine's timers), the number
//! of list builds, and a 64-bit digest of the final particle state (positions, velocities,
//! spins, forces, moments), which must not depend on the thread count.

use dem_core::dump::read_lammps_dump;
use dem_core::{Domain, LinearSpring, Particles, PeriodicCell, World, WorldConfig};
use std::path::PathBuf;
use std::process::ExitCode;

struct Args {
    steps: u64,
    threads: Option<usize>,
    file: PathBuf,
    details: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        steps: 20_000,
        threads: None,
        file: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/data/dense7500.dump"),
        details: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--steps" => {
                let v = value()?;
                a.steps = v
                    .parse()
                    .map_err(|_| format!("--steps: '{v}' is not a positive integer"))?;
            }
            "--threads" => {
                let v = value()?;
                let t: usize = v
                    .parse()
                    .map_err(|_| format!("--threads: '{v}' is not a positive integer"))?;
                if t == 0 {
                    return Err("--threads must be >= 1".into());
                }
                a.threads = Some(t);
            }
            "--file" => a.file = PathBuf::from(value()?),
            "--details" => a.details = true,
            "-h" | "--help" => {
                return Err(
                    "usage: dense_throughput [--steps N] [--threads T] [--file PATH] [--details]"
                        .into(),
                )
            }
            other => return Err(format!("unknown argument '{other}' (try --help)")),
        }
    }
    Ok(a)
}

fn run(args: &Args) -> Result<(f64, usize, f64), Box<dyn std::error::Error>> {
    let p = read_lammps_dump(&args.file)?;
    if p.periodic != [true; 3] {
        return Err("the packing must be periodic in x, y and z (BOX BOUNDS pp pp pp)".into());
    }
    let parts = Particles::new(p.position.clone(), p.radius.clone(), 2650.0)?;
    // Spatial order for cache locality; engine indices stay fixed during the run.
    let (mut parts, perm) = parts.sorted_spatially(2.0 * parts.max_radius() + 1e-3);
    parts.id = perm.iter().map(|&k| p.id[k]).collect();
    let cell = PeriodicCell::orthorhombic(p.box_lo, p.box_hi)?;
    let cfg = WorldConfig {
        skin: Some(1e-3),
        local_damping: 0.0,
        ..Default::default()
    };
    let pool = match args.threads {
        Some(t) => rayon::ThreadPoolBuilder::new().num_threads(t).build()?,
        None => rayon::ThreadPoolBuilder::new().build()?,
    };
    let threads = pool.current_num_threads();
    let out = pool.install(|| -> Result<(f64, usize, f64), dem_core::Error> {
        let mut w = World::new(
            parts,
            Domain::Periodic(cell),
            LinearSpring::liggghts_benchmark(),
            cfg,
        )?;
        // The reference step; checked against the stable estimate (3.2e-6 s for the
        // shipped packing), so a packing that needs a smaller step is reported, not run.
        w.set_time_step(2e-6)?;
        w.reset_timing();
        let t = std::time::Instant::now();
        w.run(args.steps)?;
        let secs = t.elapsed().as_secs_f64();
        let n = w.particles().len() as f64;
        if args.details {
            let tm = w.timing();
            let per = 1e6 / args.steps.max(1) as f64;
            eprintln!(
                "us_per_step={:.1} neighbour={:.1} forces={:.1} integrate={:.1} builds={} state_digest={:016x}",
                secs * per,
                tm.neighbour * per,
                tm.forces * per,
                tm.integrate * per,
                w.rebuild_count(),
                state_digest(w.particles())
            );
        }
        Ok((
            n * args.steps as f64 / secs,
            threads,
            w.coordination_number(),
        ))
    })?;
    Ok(out)
}

/// FNV-1a over the bits of the particle state.
fn state_digest(p: &Particles) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for i in 0..p.len() {
        for v in [
            p.position[i],
            p.velocity[i],
            p.angular_velocity[i],
            p.force[i],
            p.torque[i],
        ] {
            for c in v.iter() {
                h ^= c.to_bits();
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok((rate, threads, z)) => {
            println!("particle_steps_per_s={rate:.0} threads={threads} coordination={z:.3}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("dense_throughput: {e}");
            ExitCode::FAILURE
        }
    }
}
