//! End-to-end checks of the public API on a face-centred-cubic packing, whose
//! micro-structural quantities are known exactly: 12 contacts per particle,
//! an isotropic fabric (cubic symmetry makes sum n n^T = 4 I per particle),
//! solid fraction pi / (3 sqrt 2), and Love–Weber p = 4 sqrt(2) f / a^2 for
//! a normal force f on every contact of a cell of edge a.

#![allow(clippy::disallowed_methods)] // powi in expected values and tolerances, not in results

use std::collections::HashMap;

use granular_stats::{
    coordination_number, love_weber_stress, mechanical_coordination, porosity_in_sphere, Axis,
    Contact, Fabric, MeasurementSphere, RattlerConfig, StressInvariants,
};
use nalgebra::{Matrix3, Vector3};

/// FCC lattice of `m^3` cubic cells of edge `a` (m), periodic: sites at
/// half-cell integer coordinates with an even sum.
struct Fcc {
    positions: Vec<Vector3<f64>>,
    contacts: Vec<Contact>,
    radius: f64,
    volume: f64,
}

fn fcc(m: i64, a: f64, force: f64) -> Fcc {
    let n = 2 * m; // half-cell grid size
    let mut index = HashMap::new();
    let mut sites = vec![];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                if (i + j + k) % 2 == 0 {
                    index.insert((i, j, k), sites.len());
                    sites.push((i, j, k));
                }
            }
        }
    }
    let h = 0.5 * a;
    let positions: Vec<_> = sites
        .iter()
        .map(|&(i, j, k)| Vector3::new(i as f64, j as f64, k as f64) * h)
        .collect();
    // one of each +-pair of the 12 nearest-neighbour directions
    let half = [
        (1, 1, 0),
        (1, -1, 0),
        (1, 0, 1),
        (1, 0, -1),
        (0, 1, 1),
        (0, 1, -1),
    ];
    let mut contacts = vec![];
    for (p, &(i, j, k)) in sites.iter().enumerate() {
        for &(di, dj, dk) in &half {
            let q = index[&(
                (i + di).rem_euclid(n),
                (j + dj).rem_euclid(n),
                (k + dk).rem_euclid(n),
            )];
            let branch = Vector3::new(di as f64, dj as f64, dk as f64) * h;
            let normal = branch.normalize();
            contacts.push(Contact {
                i: p,
                j: q,
                normal,
                branch,
                force: normal * force,
            });
        }
    }
    Fcc {
        positions,
        contacts,
        radius: a / (2.0 * 2f64.sqrt()),
        volume: (m as f64 * a).powi(3),
    }
}

#[test]
fn fcc_coordination_is_twelve_with_no_rattlers() {
    let p = fcc(4, 1e-2, 5.0);
    let n = p.positions.len();
    assert_eq!(n, 4 * 64);
    assert_eq!(coordination_number(n, &p.contacts).unwrap(), 12.0);
    let m = mechanical_coordination(n, &p.contacts, None, &RattlerConfig::default()).unwrap();
    assert_eq!(m.n_rattlers, 0);
    assert_eq!(m.z_mech, 12.0);
}

#[test]
fn fcc_fabric_is_isotropic_for_every_axis() {
    let p = fcc(3, 1e-2, 5.0);
    let f = Fabric::from_contacts(&p.contacts, None).unwrap();
    assert!((f.tensor - Matrix3::identity() / 3.0).amax() < 1e-15);
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        assert!(f.anisotropy(axis).abs() < 1e-14);
    }
    assert!((f.principal_values.sum() - 1.0).abs() < 1e-15);
}

#[test]
fn fcc_love_weber_stress_is_isotropic_compression_with_exact_pressure() {
    let (a, force) = (1e-2, 5.0);
    let p = fcc(3, a, force);
    let s = love_weber_stress(&p.contacts, p.volume).unwrap();
    let inv = StressInvariants::from_tensor(&s, Axis::Z);
    let exact = 4.0 * 2f64.sqrt() * force / (a * a);
    assert!(inv.p > 0.0);
    assert!(
        (inv.p / exact - 1.0).abs() < 1e-14,
        "p = {}, exact {exact}",
        inv.p
    );
    assert!(inv.q.abs() < 1e-12 * exact);
    assert!((s - Matrix3::identity() * exact).amax() < 1e-12 * exact);
}

/// Porosity of FCC: 1 - pi / (3 sqrt 2) = 0.2595. A sphere of radius 4.6 cells
/// inside a 12-cell block (the measured error is printed).
#[test]
fn fcc_porosity_in_measurement_sphere_tends_to_close_packing_value() {
    let a = 1e-2;
    let p = fcc(12, a, 1.0);
    let radii = vec![p.radius; p.positions.len()];
    let sphere = MeasurementSphere {
        centre: Vector3::new(6.03, 5.98, 6.01) * a,
        radius: 4.6 * a,
    };
    let m = porosity_in_sphere(&p.positions, &radii, &sphere).unwrap();
    let exact = 1.0 - std::f64::consts::PI / (3.0 * 2f64.sqrt());
    println!(
        "FCC porosity {} vs {exact}: error {:e}",
        m.porosity,
        m.porosity - exact
    );
    assert!((m.porosity - exact).abs() < 1e-3);
    assert!((m.void_ratio - exact / (1.0 - exact)).abs() < 2e-3);
    // same bits for 1 and 2 threads
    let run = |t| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| porosity_in_sphere(&p.positions, &radii, &sphere).unwrap())
    };
    assert_eq!(run(1).porosity.to_bits(), run(2).porosity.to_bits());
}
