//! Cost of one membrane step (internal forces + follower pressure + external forces +
//! central-difference update + stability and divergence checks) on the triaxial cylinder
//! (R = 0.1 m, H = 0.3 m, latex defaults) of about 2,000, 10,000 and 50,000 triangles,
//! with 1 and 2 rayon threads.
//!
//! Run: `cargo bench -p cst-membrane --bench membrane_step`
//! (the group is configured short: 10 samples, 1 s warm-up, 3 s measurement).

// criterion_group! generates an undocumented pub fn.
#![allow(missing_docs)]

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneConfig};
use nalgebra::Vector3;

/// splitmix64: a seeded generator for the external forces (no extra dependency).
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

fn setup(n_circ: usize) -> (Membrane, Vec<Vector3<f64>>, f64) {
    let c = cylinder(&CylinderSpec::square_cells(0.1, 0.3, 0.0, n_circ)).expect("valid spec");
    let cfg = MembraneConfig {
        damping: 100.0,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(c.mesh, cfg).expect("valid config");
    m.set_pressure(1e3).expect("finite");
    m.prescribe_velocity(&c.bottom_ring, Vector3::zeros())
        .expect("ring nodes exist");
    m.prescribe_velocity(&c.top_ring, Vector3::zeros())
        .expect("ring nodes exist");
    let mut seed = 42u64;
    let ext = (0..m.n_nodes())
        .map(|_| {
            Vector3::new(
                splitmix(&mut seed),
                splitmix(&mut seed),
                splitmix(&mut seed),
            ) * 1e-6
        })
        .collect();
    let dt = 0.5 * m.critical_time_step().dt;
    (m, ext, dt)
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("membrane_step");
    for n_circ in [46usize, 102, 228] {
        for threads in [1usize, 2] {
            let (mut m, ext, dt) = setup(n_circ);
            let tris = m.n_triangles();
            group.throughput(Throughput::Elements(tris as u64));
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            group.bench_with_input(
                BenchmarkId::new(format!("{threads}thr"), tris),
                &tris,
                |b, _| {
                    pool.install(|| {
                        b.iter(|| m.step(dt, &ext).expect("stable step"));
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = bench_step
}
criterion_main!(benches);
