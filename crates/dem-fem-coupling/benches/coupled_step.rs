//! One coupled DEM–membrane step at the paper's scale, split into its three parts:
//! grain–grain (dem-core's `compute_forces`), grain–membrane (this crate's binding:
//! broad + narrow phase, patch tracking, contact law, nodal forces) and membrane
//! (cst-membrane's explicit step with those nodal forces), on 1 and 2 rayon threads.
//!
//! Scene (seeded, deterministic): 7,500 grains of radius 1 mm on a cubic lattice of
//! spacing 1.98 mm (every neighbour pair overlaps: ~6 contacts per grain) inside a CST
//! cylinder of radius 21 mm and height 48 mm with 84 x 31 quads (5,208 triangles); the
//! outer shell of grains is moved onto the membrane (0.05 mm overlap). Grains do not move between iterations (no
//! integration), so the grain neighbour list is not rebuilt; the membrane step is timed
//! on a fresh copy of the same state each time.
//!
//! Run: `cargo bench -p dem-fem-coupling --bench coupled_step`

// `criterion_group!` expands to an undocumented public function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

#[path = "common/coupled_scene.rs"]
mod coupled_scene;
use coupled_scene::scene;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("coupled_step");
    g.sample_size(10)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(3));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (mut world, mut body) = scene();
        let dt = coupled_scene::scene_time_step(&world, &body);
        pool.install(|| {
            world.compute_forces().unwrap();
            let (p, _, _, mut sink) = world.force_sink();
            body.compute_contacts(p, dt, &mut sink).unwrap();
        });
        eprintln!(
            "{threads} thread(s): {} grains, {} grain-grain pairs, {} triangles, {} grain-membrane contacts",
            world.particles().len(),
            world.pairs().len(),
            body.membrane().n_triangles(),
            body.contacts().contacts().len()
        );
        g.bench_function(BenchmarkId::new("grain_grain", threads), |b| {
            b.iter(|| pool.install(|| world.compute_forces().unwrap()))
        });
        g.bench_function(BenchmarkId::new("grain_membrane", threads), |b| {
            b.iter(|| {
                pool.install(|| {
                    let (p, _, _, mut sink) = world.force_sink();
                    body.compute_contacts(p, dt, &mut sink).unwrap();
                })
            })
        });
        // Each sample steps a fresh copy (the contact forces are those of this state, so
        // repeating the step on one membrane would drive it away from the grains).
        g.bench_function(BenchmarkId::new("membrane", threads), |b| {
            b.iter_batched(
                || body.clone(),
                |mut bd| pool.install(|| bd.step_membrane(dt).unwrap()),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
