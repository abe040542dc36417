//! Thin-walled closed-end cylinder under internal pressure, reached by dynamic
//! relaxation, against the analytic membrane solution.
//!
//! Ends: the two rings are closed by pressure caps ([`crate::ClosingCaps`]): the internal
//! pressure acting on each planar end is carried to its ring nodes, giving the end thrust
//! `p pi R^2` (of the discrete polygon) while leaving the rings free to expand radially.
//! That is exactly the closed-end boundary condition of the analytic solution (uniform
//! axial resultant `p R / 2`, no radial restraint), whereas stiff cap triangles would
//! restrain the rings and add an end disturbance, and a flat membrane cap would bulge.

use nalgebra::Vector3;

use crate::{cylinder, CylinderSpec, Membrane, MembraneConfig, MembraneMaterial};

struct Errors {
    hoop: f64,
    axial: f64,
    radial: f64,
}

fn pressurised_cylinder(n_circ: usize) -> Errors {
    let (r, h) = (0.1, 0.2);
    let mat = MembraneMaterial::default();
    // Hoop strain of 1e-4: small-strain regime of the analytic solution.
    let p = 1e-4 * mat.young_modulus * mat.thickness / r;
    let c = cylinder(&CylinderSpec::square_cells(r, h, 0.0, n_circ)).unwrap();
    // Near-critical damping of the breathing mode (w = c / R).
    let cfg = MembraneConfig {
        damping: 2.0 * mat.wave_speed() / r,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(c.mesh.clone(), cfg).unwrap();
    m.set_pressure_caps(vec![c.bottom_ring.clone(), c.top_ring.clone()])
        .unwrap();
    m.set_pressure(-p).unwrap(); // outward normals: internal pressure is negative
    let dt = 0.9 * m.critical_time_step().dt;
    // About 40 breathing periods of simulated time.
    let steps = (40.0 * 2.0 * std::f64::consts::PI * r / mat.wave_speed() / dt) as usize;
    for _ in 0..steps {
        m.step(dt, &[]).unwrap();
    }
    let pos = m.positions();
    let centre = pos.iter().sum::<Vector3<f64>>() / pos.len() as f64;
    let radial = pos
        .iter()
        .map(|q| ((q - centre).xy()).norm() - r)
        .sum::<f64>()
        / pos.len() as f64;
    let (mut hoop, mut axial) = (0.0, 0.0);
    let res = m.triangle_resultants();
    for t in &res {
        let d = t.centroid - centre;
        let e_theta = Vector3::new(-d.y, d.x, 0.0).normalize();
        // Compression positive in the output: tension is negative.
        let ez: Vector3<f64> = Vector3::z();
        hoop += -e_theta.dot(&(t.membrane_force * e_theta)) / mat.thickness;
        axial += -ez.dot(&(t.membrane_force * ez)) / mat.thickness;
    }
    hoop /= res.len() as f64;
    axial /= res.len() as f64;
    let hoop_exact = p * r / mat.thickness;
    let axial_exact = p * r / (2.0 * mat.thickness);
    let radial_exact =
        p * r * r * (1.0 - mat.poisson_ratio / 2.0) / (mat.young_modulus * mat.thickness);
    let e = Errors {
        hoop: (hoop - hoop_exact).abs() / hoop_exact,
        axial: (axial - axial_exact).abs() / axial_exact,
        radial: (radial - radial_exact).abs() / radial_exact,
    };
    eprintln!(
        "n_circ {n_circ}: {} triangles, dt {dt:.3e} s, {steps} steps: hoop {hoop:.6e} (exact {hoop_exact:.6e}, err {:.3e}), axial err {:.3e}, radial {radial:.6e} (exact {radial_exact:.6e}, err {:.3e})",
        m.n_triangles(), e.hoop, e.axial, e.radial
    );
    e
}

#[test]
fn closed_cylinder_under_pressure_matches_thin_wall_solution_with_refinement() {
    let errors: Vec<Errors> = [12, 24, 48].into_iter().map(pressurised_cylinder).collect();
    for w in errors.windows(2) {
        assert!(w[1].hoop < w[0].hoop, "hoop error does not shrink");
        assert!(w[1].radial < w[0].radial, "radial error does not shrink");
    }
    let fine = &errors[2];
    assert!(fine.hoop < 0.01, "hoop error {}", fine.hoop);
    assert!(fine.radial < 0.01, "radial error {}", fine.radial);
    assert!(fine.axial < 0.01, "axial error {}", fine.axial);
}

/// Longer validation: one more refinement keeps the second-order rate (error / 4 per
/// halving of the element size).
#[test]
#[ignore = "about 6 s in release; run with: cargo test -p cst-membrane --release -- --ignored cylinder_fine_mesh_keeps_second_order"]
fn cylinder_fine_mesh_keeps_second_order() {
    let coarse = pressurised_cylinder(48);
    let fine = pressurised_cylinder(96);
    assert!(
        fine.hoop < 0.35 * coarse.hoop,
        "{} vs {}",
        fine.hoop,
        coarse.hoop
    );
    assert!(
        fine.radial < 0.35 * coarse.radial,
        "{} vs {}",
        fine.radial,
        coarse.radial
    );
    assert!(fine.hoop < 1e-3 && fine.radial < 1e-3);
}
