//! Cost per call of the measurements a DEM record needs, on the size:
//! 30,000 particles and 90,000 contacts (Z = 6), seeded random data.
//!
//! Run: `cargo bench -p granular-stats --bench stats -- --warm-up-time 1 --measurement-time 3`
//! Each measurement runs in a rayon pool of 1 and of 2 threads (the results are
//! bitwise the same; only the time differs).

use criterion::{criterion_main, BenchmarkId, Criterion};
use granular_stats::{
    fit_velocity_gradient, love_weber_stress, mechanical_coordination, porosity_in_sphere, Contact,
    Fabric, MeasurementSphere, Psd, RattlerConfig, StrainFitConfig,
};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const N_PARTICLES: usize = 30_000;
const N_CONTACTS: usize = 90_000;

struct Scene {
    positions: Vec<Vector3<f64>>,
    velocities: Vec<Vector3<f64>>,
    radii: Vec<f64>,
    contacts: Vec<Contact>,
}

fn scene() -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(20_240_601);
    // 200 x 200 x 300 mm box, as the paper's specimen
    let positions: Vec<Vector3<f64>> = (0..N_PARTICLES)
        .map(|_| {
            Vector3::new(
                rng.gen_range(-0.1..0.1),
                rng.gen_range(-0.1..0.1),
                rng.gen_range(0.0..0.3),
            )
        })
        .collect();
    let l = Matrix3::new(2.5e-3, 0.0, 0.0, 0.0, 2.5e-3, 0.0, 0.0, 0.0, -5e-3);
    let velocities = positions
        .iter()
        .map(|x| l * x + Vector3::from_fn(|_, _| rng.gen_range(-1e-5..1e-5)))
        .collect();
    // half the paper's sizes so that random (overlapping) positions still leave
    // a positive porosity in the measurement sphere
    let radii = Psd::toyoura()
        .scaled_to_range(2e-3, 10e-3)
        .unwrap()
        .generate_radii(N_PARTICLES, 7)
        .unwrap();
    let contacts = (0..N_CONTACTS)
        .map(|_| {
            let i = rng.gen_range(0..N_PARTICLES);
            let mut j = rng.gen_range(0..N_PARTICLES - 1);
            if j >= i {
                j += 1;
            }
            let z: f64 = rng.gen_range(-1.0..1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let s = (1.0 - z * z).sqrt();
            let n = Vector3::new(s * phi.cos(), s * phi.sin(), z);
            Contact {
                i,
                j,
                normal: n,
                branch: n * rng.gen_range(8e-3..20e-3),
                force: n * rng.gen_range(0.0..50.0)
                    + Vector3::from_fn(|_, _| rng.gen_range(-5.0..5.0)),
            }
        })
        .collect();
    Scene {
        positions,
        velocities,
        radii,
        contacts,
    }
}

fn bench(c: &mut Criterion) {
    let s = scene();
    let cfg = StrainFitConfig::default();
    let sphere = MeasurementSphere::paper(Vector3::new(0.0, 0.0, 0.15), 0.2).unwrap();
    let mut g = c.benchmark_group("granular_stats_30k_particles_90k_contacts");
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_with_input(BenchmarkId::new("strain_fit", threads), &threads, |b, _| {
            b.iter(|| {
                pool.install(|| {
                    fit_velocity_gradient(black_box(&s.positions), black_box(&s.velocities), &cfg)
                        .unwrap()
                })
            })
        });
        g.bench_with_input(BenchmarkId::new("fabric", threads), &threads, |b, _| {
            b.iter(|| pool.install(|| Fabric::from_contacts(black_box(&s.contacts), None).unwrap()))
        });
        g.bench_with_input(BenchmarkId::new("love_weber", threads), &threads, |b, _| {
            b.iter(|| pool.install(|| love_weber_stress(black_box(&s.contacts), 0.012).unwrap()))
        });
        g.bench_with_input(
            BenchmarkId::new("porosity_sphere", threads),
            &threads,
            |b, _| {
                b.iter(|| {
                    pool.install(|| {
                        porosity_in_sphere(black_box(&s.positions), black_box(&s.radii), &sphere)
                            .unwrap()
                    })
                })
            },
        );
    }
    g.bench_function("mechanical_coordination_serial", |b| {
        b.iter(|| {
            mechanical_coordination(
                N_PARTICLES,
                black_box(&s.contacts),
                None,
                &RattlerConfig::default(),
            )
            .unwrap()
        })
    });
    g.finish();
}

// criterion's macro generates an undocumented `pub fn benches`.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::bench);
}
use group::benches;
criterion_main!(benches);
