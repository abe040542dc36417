//! Divergence-theorem volume (Eq. 8), caps, normals.

use nalgebra::Vector3;

use crate::geometry::{enclosed_volume, node_normals, ClosingCaps};
use crate::tests::rotation;
use crate::{cylinder, CylinderSpec, MembraneError, Mesh};

/// A cube `[0, a]^3` shifted by `c`, 12 triangles with outward normals.
fn cube(a: f64, c: Vector3<f64>) -> Mesh {
    let p: Vec<Vector3<f64>> = (0..8)
        .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64) * a + c)
        .collect();
    // Faces as quads (outward, counter-clockwise seen from outside), split in two.
    let quads = [
        [0, 2, 3, 1], // z = 0
        [4, 5, 7, 6], // z = a
        [0, 1, 5, 4], // y = 0
        [2, 6, 7, 3], // y = a
        [0, 4, 6, 2], // x = 0
        [1, 3, 7, 5], // x = a
    ];
    let mut t = Vec::new();
    for q in quads {
        t.push([q[0], q[1], q[2]]);
        t.push([q[0], q[2], q[3]]);
    }
    Mesh::new(p, t).unwrap()
}

#[test]
fn cube_volume_is_exact_anywhere_and_rotated() {
    let a = 0.37;
    for c in [Vector3::zeros(), Vector3::new(10.0, -3.0, 7.5)] {
        let m = cube(a, c);
        assert!(m.boundary_loops().is_empty(), "cube is closed");
        let v = enclosed_volume(m.positions(), m.triangles(), &ClosingCaps::none());
        assert!(
            (v - a * a * a).abs() <= 1e-13 * (1.0 + c.norm()).powi(3),
            "v = {v}"
        );
        let q = rotation(Vector3::new(1.0, 2.0, 3.0), 1.1);
        let rp: Vec<Vector3<f64>> = m.positions().iter().map(|p| q * p).collect();
        let v = enclosed_volume(&rp, m.triangles(), &ClosingCaps::none());
        assert!(
            (v - a * a * a).abs() <= 1e-13 * (1.0 + c.norm()).powi(3),
            "rotated v = {v}"
        );
    }
}

#[test]
fn capped_cylinder_volume_converges_to_pi_r2_h() {
    let (r, h) = (0.1, 0.3);
    let exact = std::f64::consts::PI * r * r * h;
    let mut errors = Vec::new();
    for nc in [8, 16, 32, 64] {
        let c = cylinder(&CylinderSpec::square_cells(r, h, -0.1, nc)).unwrap();
        let caps = ClosingCaps::new(
            c.mesh.triangles(),
            vec![c.bottom_ring.clone(), c.top_ring.clone()],
        )
        .unwrap();
        let v = enclosed_volume(c.mesh.positions(), c.mesh.triangles(), &caps);
        // The inscribed prism is exact for the discrete surface: n/2 sin(2 pi / n) R^2 H.
        let prism = nc as f64 / 2.0 * (2.0 * std::f64::consts::PI / nc as f64).sin() * r * r * h;
        assert!((v - prism).abs() <= 1e-14, "n = {nc}: {v} vs prism {prism}");
        // Origin independence of a closed surface.
        let shifted: Vec<Vector3<f64>> = c
            .mesh
            .positions()
            .iter()
            .map(|p| p + Vector3::new(3.0, -2.0, 5.0))
            .collect();
        let vs = enclosed_volume(&shifted, c.mesh.triangles(), &caps);
        assert!((vs - v).abs() <= 1e-12, "shifted volume {vs} vs {v}");
        errors.push((v - exact).abs() / exact);
    }
    for w in errors.windows(2) {
        // Second-order convergence: each halving of the size divides the error by ~4.
        assert!(w[1] < 0.3 * w[0], "errors {errors:?}");
    }
    assert!(errors[3] < 2e-3, "errors {errors:?}");
}

#[test]
fn cap_loops_are_validated() {
    let c = cylinder(&CylinderSpec::square_cells(0.1, 0.2, 0.0, 8)).unwrap();
    let mut reversed = c.bottom_ring.clone();
    reversed.reverse();
    match ClosingCaps::new(c.mesh.triangles(), vec![reversed]).unwrap_err() {
        MembraneError::InvalidCap { cap, .. } => assert_eq!(cap, 0),
        e => panic!("wrong error {e:?}"),
    }
    let broken = vec![c.bottom_ring[0], c.bottom_ring[2], c.bottom_ring[4]];
    assert!(matches!(
        ClosingCaps::new(c.mesh.triangles(), vec![c.top_ring.clone(), broken]),
        Err(MembraneError::InvalidCap { cap: 1, .. })
    ));
}

#[test]
fn node_normals_of_cylinder_are_radial() {
    let c = cylinder(&CylinderSpec::square_cells(0.1, 0.2, 0.0, 32)).unwrap();
    for (p, n) in c
        .mesh
        .positions()
        .iter()
        .zip(node_normals(c.mesh.positions(), c.mesh.triangles()))
    {
        let radial = Vector3::new(p.x, p.y, 0.0).normalize();
        assert!((n.norm() - 1.0).abs() < 1e-12);
        assert!(n.dot(&radial) > 0.99, "normal {n} at {p}");
    }
}
