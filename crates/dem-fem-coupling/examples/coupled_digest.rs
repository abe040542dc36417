//! Digest (hash of the exact bits) of the grain–membrane contacts on the
//! `coupled_step` bench scene, with broad-phase statistics. An optimisation of
//! the detection must leave the digests unchanged, and so must the thread count:
//!
//! ```text
//! cargo run --release -p dem-fem-coupling --example coupled_digest -- 1
//! cargo run --release -p dem-fem-coupling --example coupled_digest -- 2
//! ```
//!
//! Two runs on the scene (argument: rayon threads, default 1):
//! * "teleport": 12 calls of `compute_contacts` + membrane step with every grain
//!   displaced by a seeded offset (at most 0.3–0.6 mm per axis) that alternates in
//!   sign, so the broad phase rebuilds at every call and patches migrate and break;
//! * "dynamic": 300 coupled steps (`World::step_with`) from seeded random grain
//!   velocities of up to 0.5 m/s.
//!
//! Each prints per-call statistics and a digest of all contact records, nodal
//! forces, patch histories, and grain and node positions.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};

use dem_core::ExternalBody;
use nalgebra::Vector3;

#[path = "../benches/common/coupled_scene.rs"]
mod coupled_scene;

/// Hashes the `Debug` text of `v`: Rust prints an f64 with the shortest
/// representation that reads back to the same bits, so equal text means equal bits.
fn eat<T: std::fmt::Debug>(h: &mut DefaultHasher, v: &T) {
    format!("{v:?}").hash(h);
}

/// A small deterministic generator (splitmix64), enough for offsets.
fn unit(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

fn stats(
    label: &str,
    k: usize,
    body: &dem_fem_coupling::binding::CoupledMembrane<dem_core::RollingResistanceLinear>,
) {
    let c = body.contacts();
    let bp = c.detector().broad_phase();
    let n = bp.sphere_count();
    let listed = (0..n).filter(|&i| !bp.candidates(i).is_empty()).count();
    let max = (0..n).map(|i| bp.candidates(i).len()).max().unwrap_or(0);
    let u = c.last_update();
    println!(
        "{label} {k:3}: builds {:3}, pairs {:6}, grains listed {:5} (mean {:.1}, max {max} candidates), contacts {:5} (created {}, continued {}, migrated {}, broken {})",
        bp.builds(),
        bp.pair_count(),
        listed,
        bp.pair_count() as f64 / listed.max(1) as f64,
        c.contacts().len(),
        u.created,
        u.continued,
        u.migrated,
        u.broken,
    );
}

fn digest_of(
    h: &mut DefaultHasher,
    world: &dem_core::World<dem_core::RollingResistanceLinear>,
    body: &dem_fem_coupling::binding::CoupledMembrane<dem_core::RollingResistanceLinear>,
) {
    let c = body.contacts();
    eat(h, &c.contacts());
    eat(h, &c.node_forces());
    eat(h, &c.detector().patches());
    eat(h, &c.energy());
    eat(h, &world.particles().position);
    eat(h, &body.membrane().positions());
}

fn main() {
    let threads: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("thread count"))
        .unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        // Teleport: large alternating offsets force broad-phase rebuilds.
        let (mut world, mut body) = coupled_scene::scene();
        let dt = coupled_scene::scene_time_step(&world, &body);
        // The grain step is not integrated here; force it past the check that
        // the teleported overlaps would trip.
        world.force_time_step(world.time_step()).unwrap();
        let base = world.particles().position.clone();
        let mut seed = 7u64;
        let offsets: Vec<Vector3<f64>> = base
            .iter()
            .map(|_| Vector3::new(unit(&mut seed), unit(&mut seed), unit(&mut seed)) * 0.6e-3)
            .collect();
        let mut h = DefaultHasher::new();
        for k in 0..12 {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let scale = sign * (0.5 + 0.5 * k as f64 / 12.0);
            for (x, (b, o)) in world
                .particles_mut()
                .position
                .iter_mut()
                .zip(base.iter().zip(&offsets))
            {
                *x = b + o * scale;
            }
            world.compute_forces().unwrap();
            {
                let (p, _, _, mut sink) = world.force_sink();
                body.compute_contacts(p, dt, &mut sink).unwrap();
            }
            body.step_membrane(dt).unwrap();
            stats("teleport", k, &body);
            digest_of(&mut h, &world, &body);
        }
        println!("teleport digest ({threads} threads): {:016x}", h.finish());

        // Dynamic: real coupled steps from random velocities.
        let (mut world, mut body) = coupled_scene::scene();
        let mut seed = 11u64;
        for v in &mut world.particles_mut().velocity {
            *v = Vector3::new(unit(&mut seed), unit(&mut seed), unit(&mut seed)) * 0.5;
        }
        // A quarter of the limit: the contact springs change as grains move.
        let dt = 0.25
            * body
                .stable_time_step(world.particles(), world.law())
                .unwrap()
                .min(world.time_step());
        world.force_time_step(dt).unwrap();
        let mut h = DefaultHasher::new();
        for k in 0..300 {
            world.step_with(&mut [&mut body]).unwrap();
            if k % 50 == 49 {
                stats("dynamic", k, &body);
            }
            digest_of(&mut h, &world, &body);
        }
        println!("dynamic digest ({threads} threads): {:016x}", h.finish());
    });
}
