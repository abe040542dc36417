//! The closed sphere: mesh, volume, and the pressurised balloon against the analytic
//! thin-sphere solution (no caps, no constraints: a free closed vessel).

use nalgebra::Vector3;

use crate::geometry::{enclosed_volume, triangle_geometry, ClosingCaps};
use crate::{sphere, Membrane, MembraneConfig, MembraneMaterial};

#[test]
fn sphere_is_closed_outward_and_its_volume_converges() {
    let r: f64 = 0.07;
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let mut errors = Vec::new();
    for s in 0..5 {
        let m = sphere(r, s).unwrap();
        assert_eq!(m.n_triangles(), 20 * 4usize.pow(s as u32));
        assert!(m.boundary_loops().is_empty());
        for g in triangle_geometry(m.positions(), m.triangles()) {
            assert!(g.normal.dot(&g.centroid.normalize()) > 0.9);
        }
        let v = enclosed_volume(m.positions(), m.triangles(), &ClosingCaps::none());
        errors.push((exact - v) / exact);
    }
    for w in errors.windows(2) {
        assert!(w[0] > 0.0 && w[1] < 0.35 * w[0], "errors {errors:?}");
    }
    assert!(errors[4] < 3e-3, "errors {errors:?}");
}

/// Internal pressure p on a free sphere: membrane stress `p R / (2 t)` in every direction,
/// radial displacement `p R^2 (1 - nu) / (2 E t)`.
fn pressurised_sphere(subdivisions: usize) -> (f64, f64) {
    let r = 0.05;
    let mat = MembraneMaterial::default();
    let p = 2e-4 * mat.young_modulus * mat.thickness / r; // membrane strain ~ 5e-5
    let cfg = MembraneConfig {
        damping: 2.0 * mat.wave_speed() / r,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(sphere(r, subdivisions).unwrap(), cfg).unwrap();
    m.set_pressure(-p).unwrap(); // outward normals: internal pressure is negative
    let dt = 0.9 * m.critical_time_step().dt;
    let steps = (40.0 * 2.0 * std::f64::consts::PI * r / mat.wave_speed() / dt) as usize;
    for _ in 0..steps {
        m.step(dt, &[]).unwrap();
    }
    let pos = m.positions();
    let centre = pos.iter().sum::<Vector3<f64>>() / pos.len() as f64;
    let radius0: Vec<f64> = m.reference_positions().iter().map(|q| q.norm()).collect();
    let u = pos
        .iter()
        .zip(&radius0)
        .map(|(q, r0)| (q - centre).norm() - r0)
        .sum::<f64>()
        / pos.len() as f64;
    let res = m.triangle_resultants();
    // Mean of the two principal membrane forces (tension negative in the output).
    let n = -res
        .iter()
        .map(|t| 0.5 * (t.principal_forces[0] + t.principal_forces[1]))
        .sum::<f64>()
        / res.len() as f64;
    let sigma_exact = p * r / (2.0 * mat.thickness);
    let u_exact = p * r * r * (1.0 - mat.poisson_ratio) / (2.0 * mat.young_modulus * mat.thickness);
    let e_sigma = (n / mat.thickness - sigma_exact).abs() / sigma_exact;
    let e_u = (u - u_exact).abs() / u_exact;
    eprintln!(
        "sphere s = {subdivisions}: {} triangles, {steps} steps: stress err {e_sigma:.3e}, radial displacement err {e_u:.3e}",
        m.n_triangles()
    );
    (e_sigma, e_u)
}

#[test]
fn pressurised_sphere_matches_thin_sphere_solution_with_refinement() {
    let errors: Vec<(f64, f64)> = [1, 2, 3].into_iter().map(pressurised_sphere).collect();
    for w in errors.windows(2) {
        assert!(w[1].0 < w[0].0 && w[1].1 < w[0].1, "errors {errors:?}");
    }
    assert!(
        errors[2].0 < 0.01 && errors[2].1 < 0.01,
        "errors {errors:?}"
    );
}
