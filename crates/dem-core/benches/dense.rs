//! Throughput of dem-core on the dense7500 packing (and a 30,000-sphere 2x2x1 replica),
//! with the parameters of the LIGGGHTS run in `bench/dense7500/README.md`: LinearSpring
//! k_n = 1e6 N/m, k_t = 2.857e5 N/m, mu 0.5, mu_r 0.1, gamma_n 2e4 1/s, gamma_t 1e4 1/s,
//! dt 2e-6 s, skin 1 mm, no local damping, fully periodic fixed box.
//!
//! Each benchmark iteration is `STEPS` steps; criterion reports the time per iteration, and
//! the bench prints particle-steps/s and the share of time in neighbour search measured
//! with the engine's own timers. Also: the same with mu_r = 0 (rolling code skipped).
//!
//! Run: `cargo bench -p dem-core --bench dense -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_main, BenchmarkId, Criterion, Throughput};
use dem_core::dump::{read_lammps_dump, Packing};
use dem_core::{Domain, LinearSpring, Particles, PeriodicCell, World, WorldConfig};
use std::path::Path;

const STEPS: u64 = 50;

/// Process CPU time (user + system) [s] from `/proc/self/stat` (Linux; 0 elsewhere). On a
/// machine shared with other jobs it does not count time spent waiting for a core.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Field 14 is at index 11 after the state field (index 0 = field 3).
    (ticks(11) + ticks(12)) / 100.0
}

fn packing() -> Packing {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../benches/data/dense7500.dump");
    read_lammps_dump(&path).expect("benches/data/dense7500.dump")
}

fn world(p: &Packing, law: LinearSpring) -> World<LinearSpring> {
    let parts = Particles::new(p.position.clone(), p.radius.clone(), 2650.0).unwrap();
    // Cache-friendly order (cells of the neighbour grid size); ids keep the file's ids.
    let (mut parts, perm) = parts.sorted_spatially(2.0 * parts.max_radius() + 1e-3);
    parts.id = perm.iter().map(|&k| p.id[k]).collect();
    let cell = PeriodicCell::orthorhombic(p.box_lo, p.box_hi).unwrap();
    let cfg = WorldConfig {
        skin: Some(1e-3),
        local_damping: 0.0,
        ..Default::default()
    };
    let mut w = World::new(parts, Domain::Periodic(cell), law, cfg).unwrap();
    // 2e-6 s is below the engine's stable estimate for this packing (3.2e-6 s), so the
    // checked setter accepts it.
    w.set_time_step(2e-6).unwrap();
    w
}

fn bench(c: &mut Criterion) {
    let base = packing();
    let big = base.replicate(2, 2, 1);
    let mut g = c.benchmark_group("dense");
    g.sample_size(10);
    for (name, p) in [("7500", &base), ("30000", &big)] {
        for (lname, law) in [
            ("rolling0.1", LinearSpring::liggghts_benchmark()),
            (
                "rolling0",
                LinearSpring {
                    mu_r: 0.0,
                    ..LinearSpring::liggghts_benchmark()
                },
            ),
        ] {
            if name == "30000" && lname == "rolling0" {
                continue;
            }
            for threads in [1usize, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut w = world(p, law);
                pool.install(|| w.run(20)).unwrap();
                w.reset_timing();
                let n = p.radius.len() as u64;
                g.throughput(Throughput::Elements(n * STEPS));
                let id = BenchmarkId::new(format!("{name}/{lname}"), format!("{threads}t"));
                let mut steps = 0u64;
                let mut wall = 0.0f64;
                let mut cpu = 0.0f64;
                g.bench_function(id, |b| {
                    b.iter_custom(|iters| {
                        let c0 = cpu_seconds();
                        let t = std::time::Instant::now();
                        for _ in 0..iters {
                            pool.install(|| w.run(STEPS)).unwrap();
                        }
                        let e = t.elapsed();
                        cpu += cpu_seconds() - c0;
                        steps += iters * STEPS;
                        wall += e.as_secs_f64();
                        e
                    })
                });
                let t = w.timing();
                let total = t.neighbour + t.forces + t.integrate;
                println!(
                    "dense {name} {lname} threads={threads}: particle_steps_per_s={:.3e} \
                     per_cpu_second={:.3e} neighbour_share={:.1}% rebuilds={} Z={:.2}",
                    (n * steps) as f64 / wall,
                    (n * steps) as f64 / cpu,
                    100.0 * t.neighbour / total,
                    w.rebuild_count(),
                    w.coordination_number()
                );
            }
        }
    }
    g.finish();
}

// criterion's macro generates an undocumented function.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::bench);
}
use group::benches;
criterion_main!(benches);
