//! Cost of one pore-pressure update (constant and quasi-saturated laws) and of the
//! fluid time-step eigenvalue on a membrane-sized node set.
//!
//! Run: `cargo bench -p undrained-biot --bench update -- --warm-up-time 1 --measurement-time 3`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use undrained_biot::stability::fluid_coupling_eigenvalue;
use undrained_biot::{
    ConstantModulus, FluidModel, PorePressure, PorePressureConfig, QuasiSaturated,
    QuasiSaturatedConfig,
};

/// Seeded strain increments of a DEM run (1e-7 per step, both signs).
fn increments(len: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..len).map(|_| rng.gen_range(-1e-7..1e-7)).collect()
}

/// Absolute pore pressure at u = 0: one atmosphere plus 200 kPa back pressure. The laws'
/// saturation is given at this pressure, so both run with free air (the Henry law's
/// dissolution pressure is then about 4.5e5 Pa).
const REFERENCE: f64 = 101_325.0 + 200e3;

fn bench_update(c: &mut Criterion) {
    let steps = increments(1024);
    let n = 0.44;
    let laws: [(&str, FluidModel); 3] = [
        ("constant_8e8", ConstantModulus::new(8e8).unwrap().into()),
        (
            "quasi_saturated_boyle",
            QuasiSaturated::new(QuasiSaturatedConfig {
                saturation: 0.99,
                reference_pressure: REFERENCE,
                ..Default::default()
            })
            .unwrap()
            .into(),
        ),
        (
            "quasi_saturated_henry",
            QuasiSaturated::new(QuasiSaturatedConfig {
                saturation: 0.99,
                henry_coefficient: 0.02,
                reference_pressure: REFERENCE,
                ..Default::default()
            })
            .unwrap()
            .into(),
        ),
    ];
    for (name, law) in laws {
        let config = PorePressureConfig {
            back_pressure: 200e3,
            ..Default::default()
        };
        c.bench_function(&format!("update_1024_steps/{name}"), |b| {
            b.iter(|| {
                let mut pore = PorePressure::new(config, law).unwrap();
                for &d in &steps {
                    pore.update(black_box(d), n).unwrap();
                }
                pore.excess_pressure()
            })
        });
    }
}

fn bench_eigenvalue(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let nodes = 10_000;
    let areas: Vec<[f64; 3]> = (0..nodes)
        .map(|_| [rng.gen_range(-1e-4..1e-4), rng.gen_range(-1e-4..1e-4), 0.0])
        .collect();
    let masses: Vec<f64> = (0..nodes).map(|_| rng.gen_range(1e-5..5e-5)).collect();
    c.bench_function("fluid_coupling_eigenvalue/10000_nodes", |b| {
        b.iter(|| fluid_coupling_eigenvalue(black_box(4.5e9), 9.4e-3, &areas, &masses).unwrap())
    });
}

// criterion_group! generates an undocumented pub fn.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench_update, bench_eigenvalue);
}
use group::benches;
criterion_main!(benches);
