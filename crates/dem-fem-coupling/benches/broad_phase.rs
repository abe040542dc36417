//! Sphere–membrane broad and narrow phase on the paper's scale: ~7,500 spheres
//! of radius 2–10 mm in a cylinder of radius 0.1 m and height 0.3 m whose
//! membrane has 5,000 triangles (50 × 50 quads). Compares this crate's uniform
//! grid with parry3d-f64 0.25's BVH (refit + query), both producing the same
//! candidate lists, on 1 and 2 rayon threads.
//!
//! Run: `cargo bench -p dem-fem-coupling --bench broad_phase`

// `criterion_group!` expands to an undocumented public function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use dem_fem_coupling::broad_phase::{BroadPhaseConfig, GridBroadPhase};
use dem_fem_coupling::mesh_contacts::{mesh_contacts_all, PatchConfig, PatchTracker};
use dem_fem_coupling::nodal_forces::nodal_forces_at_barycentric;
use dem_fem_coupling::sphere_triangle::closest_point_on_triangle;
use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const RADIUS: f64 = 0.1;
const HEIGHT: f64 = 0.3;
const SKIN: f64 = 1e-3;

/// Triangle nodes, barycentric point, force, moment.
type KernelInput = ([Vector3<f64>; 3], [f64; 3], Vector3<f64>, Vector3<f64>);

struct Scene {
    centres: Vec<Vector3<f64>>,
    radii: Vec<f64>,
    nodes: Vec<Vector3<f64>>,
    tris: Vec<[u32; 3]>,
}

fn scene(seed: u64) -> Scene {
    let (nt, nz) = (50usize, 50usize);
    let mut nodes = Vec::new();
    for j in 0..=nz {
        for i in 0..nt {
            let a = i as f64 * std::f64::consts::TAU / nt as f64;
            nodes.push(Vector3::new(
                RADIUS * a.cos(),
                RADIUS * a.sin(),
                HEIGHT * j as f64 / nz as f64,
            ));
        }
    }
    let id = |i: usize, j: usize| (j * nt + i % nt) as u32;
    let mut tris = Vec::new();
    for j in 0..nz {
        for i in 0..nt {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                tris.extend([[a, b, c], [a, c, d]]);
            } else {
                tris.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = 7500;
    let mut centres = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    for _ in 0..n {
        let r: f64 = rng.gen_range(0.002..0.010);
        // Uniform in the disc, reaching 0.5 mm into the membrane.
        let rho = (RADIUS - r + 5e-4) * rng.gen::<f64>().sqrt();
        let a = rng.gen_range(0.0..std::f64::consts::TAU);
        let z = rng.gen_range(r..HEIGHT - r);
        centres.push(Vector3::new(rho * a.cos(), rho * a.sin(), z));
        radii.push(r);
    }
    Scene {
        centres,
        radii,
        nodes,
        tris,
    }
}

fn tri_aabb(s: &Scene, t: &[u32; 3]) -> Aabb {
    let x = t.map(|k| s.nodes[k as usize]);
    let lo = x[0].inf(&x[1]).inf(&x[2]);
    let hi = x[0].sup(&x[1]).sup(&x[2]);
    Aabb::new(Point3::from(lo), Point3::from(hi))
}

/// parry BVH: refit the leaves to the current nodes, then per sphere query the
/// box of half-side r + skin and keep triangles within r + skin (sorted), exactly
/// what the grid lists.
fn bvh_lists(s: &Scene, bvh: &mut Bvh) -> Vec<Vec<u32>> {
    for (k, t) in s.tris.iter().enumerate() {
        bvh.insert_or_update_partially(tri_aabb(s, t), k as u32, 0.0);
    }
    bvh.refit_without_opt();
    let bvh = &*bvh;
    s.centres
        .par_iter()
        .zip(s.radii.par_iter())
        .map(|(c, &r)| {
            let reach = r + SKIN;
            let q = Aabb::new(
                Point3::from(c - Vector3::repeat(reach)),
                Point3::from(c + Vector3::repeat(reach)),
            );
            let mut v: Vec<u32> = bvh
                .intersect_aabb(&q)
                .filter(|&t| {
                    let tri = s.tris[t as usize];
                    let x = tri.map(|k| s.nodes[k as usize]);
                    closest_point_on_triangle(c, &x).unwrap().distance <= reach
                })
                .collect();
            v.sort_unstable();
            v
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut s = scene(1);
    let mut g = c.benchmark_group("membrane_7500_spheres_5000_triangles");
    g.sample_size(10)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(3));

    let mut grid = GridBroadPhase::new(BroadPhaseConfig {
        skin: SKIN,
        cell_size: None,
    })
    .unwrap();
    grid.update(&s.centres, &s.radii, &s.nodes, &s.tris)
        .unwrap();
    let leaves: Vec<Aabb> = s.tris.iter().map(|t| tri_aabb(&s, t)).collect();
    let mut bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
    // Deform the membrane a little so the refit has work to do.
    for v in &mut s.nodes {
        v.x *= 1.0 + 1e-4 * v.z;
    }
    grid.rebuild(&s.centres, &s.radii, &s.nodes, &s.tris)
        .unwrap();
    let from_bvh = bvh_lists(&s, &mut bvh);
    let mut pairs = 0;
    for (i, l) in from_bvh.iter().enumerate() {
        assert_eq!(
            grid.candidates(i),
            l.as_slice(),
            "grid and BVH disagree for sphere {i}"
        );
        pairs += l.len();
    }
    let contacts = mesh_contacts_all(
        &s.centres,
        &s.radii,
        &s.nodes,
        &s.tris,
        &grid,
        &PatchConfig::default(),
    )
    .unwrap()
    .len();
    eprintln!(
        "scene: {} spheres, {} triangles, {} candidate pairs, {} contacts, grid cell {:.4} m",
        s.centres.len(),
        s.tris.len(),
        pairs,
        contacts,
        grid.cell_size()
    );

    // Kernel cost: 10,000 contact loads to nodal forces.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let kernel: Vec<KernelInput> = (0..10_000)
        .map(|k| {
            let t = s.tris[k % s.tris.len()];
            let x = t.map(|n| s.nodes[n as usize]);
            let (u, v): (f64, f64) = (rng.gen(), rng.gen());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let f = Vector3::new(rng.gen(), rng.gen(), rng.gen());
            let m = Vector3::new(rng.gen(), rng.gen(), rng.gen()) * 1e-3;
            (x, [1.0 - u - v, u, v], f, m)
        })
        .collect();
    g.bench_function("nodal_forces_10000_contacts", |b| {
        b.iter(|| {
            let mut acc = Vector3::zeros();
            for (x, l, f, m) in &kernel {
                acc += nodal_forces_at_barycentric(x, l, f, m).unwrap().forces[0];
            }
            acc
        })
    });
    // Patch tracking of the scene's contacts (history carried, same contacts).
    let found = mesh_contacts_all(
        &s.centres,
        &s.radii,
        &s.nodes,
        &s.tris,
        &grid,
        &PatchConfig::default(),
    )
    .unwrap();
    let mut tracker: PatchTracker<[f64; 3]> = PatchTracker::new();
    tracker.update(&s.tris, &found).unwrap();
    g.bench_function("patch_tracker_update", |b| {
        b.iter(|| tracker.update(&s.tris, &found).unwrap())
    });

    for h in [0.006, 0.010, 0.015] {
        let mut g2 = GridBroadPhase::new(BroadPhaseConfig {
            skin: SKIN,
            cell_size: Some(h),
        })
        .unwrap();
        g.bench_function(
            BenchmarkId::new("grid_rebuild_1_thread_cell_mm", (h * 1e3) as u32),
            |b| b.iter(|| g2.rebuild(&s.centres, &s.radii, &s.nodes, &s.tris).unwrap()),
        );
    }
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(BenchmarkId::new("grid_rebuild", threads), |b| {
            pool.install(|| {
                b.iter(|| {
                    grid.rebuild(&s.centres, &s.radii, &s.nodes, &s.tris)
                        .unwrap()
                })
            })
        });
        g.bench_function(BenchmarkId::new("bvh_refit_and_query", threads), |b| {
            pool.install(|| b.iter(|| bvh_lists(&s, &mut bvh)))
        });
        g.bench_function(
            BenchmarkId::new("grid_update_without_rebuild", threads),
            |b| {
                pool.install(|| {
                    b.iter(|| {
                        assert!(!grid
                            .update(&s.centres, &s.radii, &s.nodes, &s.tris)
                            .unwrap())
                    })
                })
            },
        );
        g.bench_function(BenchmarkId::new("narrow_phase_dedup", threads), |b| {
            pool.install(|| {
                b.iter(|| {
                    mesh_contacts_all(
                        &s.centres,
                        &s.radii,
                        &s.nodes,
                        &s.tris,
                        &grid,
                        &PatchConfig::default(),
                    )
                    .unwrap()
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
