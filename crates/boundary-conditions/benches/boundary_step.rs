//! Cost of one boundary step (RigidBox, PeriodicBoundary) against a bare dem-core step on
//! the same consolidated sample, with 1 and 2 threads.
//!
//! Sample: 500 spheres, radii uniform 2-4 mm, compacted with mu = 0.1 to 100 kPa (5 %
//! stress tolerance, unbalanced ratio 0.05), seed 21. Run with
//! `cargo bench -p boundary-conditions --bench boundary_step -- --warm-up-time 1 --measurement-time 3`.

use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::{
    compact_isotropic, AxialControl, Boundary, CompactionConfig, PeriodicBoundary, PeriodicConfig,
    RigidBox, RigidBoxConfig,
};
use criterion::{criterion_main, Criterion};
use dem_core::{Domain, RollingResistanceLinear, World, WorldConfig};

type Law = RollingResistanceLinear;

fn law() -> Law {
    Law {
        mu: 0.1,
        mu_r: 0.0,
        ..Default::default()
    }
}

fn config() -> WorldConfig {
    WorldConfig {
        assumed_contacts: 6,
        ..Default::default()
    }
}

fn compaction() -> CompactionConfig {
    let mut c = CompactionConfig::new(100e3);
    c.stress_tolerance = 0.05;
    c.unbalanced_tolerance = 0.05;
    c
}

fn rigid() -> (World<Law>, RigidBox<Law>) {
    let spec = CloudSpec::for_solid_fraction(500, 2e-3, 4e-3, 0.22, 1.0, 21, false);
    let p = testing::random_cloud(&spec).unwrap();
    let mut w = World::new(p, Domain::Open, law(), config()).unwrap();
    let mut b = RigidBox::new(&w, RigidBoxConfig::new(spec.lo, spec.hi)).unwrap();
    compact_isotropic(&mut b, &mut w, &compaction()).unwrap();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    (w, b)
}

fn periodic() -> (World<Law>, PeriodicBoundary<Law>) {
    let spec = CloudSpec::for_solid_fraction(500, 2e-3, 4e-3, 0.3, 1.0, 21, true);
    let p = testing::random_cloud(&spec).unwrap();
    let d = testing::periodic_domain(&spec).unwrap();
    let mut w = World::new(p, d, law(), config()).unwrap();
    let mut b = PeriodicBoundary::new(&w, PeriodicConfig::default()).unwrap();
    compact_isotropic(&mut b, &mut w, &compaction()).unwrap();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    (w, b)
}

fn bench(c: &mut Criterion) {
    let (wr, br) = rigid();
    let (wp, bp) = periodic();
    eprintln!(
        "rigid: Z = {:.2}, periodic: Z = {:.2} (500 spheres)",
        wr.coordination_number(),
        wp.coordination_number()
    );
    let mut g = c.benchmark_group("boundary_step_500");
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        // Baseline: the same periodic world stepped by dem-core alone (cell L frozen).
        g.bench_function(format!("world_only_periodic_{threads}t"), |bch| {
            let mut w = wp.clone();
            bch.iter(|| pool.install(|| w.step().unwrap()))
        });
        g.bench_function(format!("rigid_box_{threads}t"), |bch| {
            let (mut w, mut b) = (wr.clone(), br.clone());
            bch.iter(|| pool.install(|| b.step(&mut w).unwrap()))
        });
        g.bench_function(format!("periodic_cell_{threads}t"), |bch| {
            let (mut w, mut b) = (wp.clone(), bp.clone());
            bch.iter(|| pool.install(|| b.step(&mut w).unwrap()))
        });
    }
    g.finish();
}

// The macro generates an undocumented function.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::bench);
}
criterion_main!(group::benches);
