//! Patch test, rigid motion, uniaxial and biaxial stretch of flat sheets.

use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector3};

use crate::tests::{max_norm, rotation};
use crate::{cylinder, rectangle, CylinderSpec, Membrane, MembraneConfig, MembraneMaterial, Mesh};

/// Plane-stress St Venant–Kirchhoff law written out component-wise (Eq. 5 on the Green
/// strain, engineering shear `gamma = 2 E12`): an independent statement of the expected
/// stress.
fn eq5(mat: &MembraneMaterial, e: &Matrix2<f64>) -> Matrix2<f64> {
    let (y, nu) = (mat.young_modulus, mat.poisson_ratio);
    let d = y / (1.0 - nu * nu);
    let sxx = d * (e[(0, 0)] + nu * e[(1, 1)]);
    let syy = d * (nu * e[(0, 0)] + e[(1, 1)]);
    let sxy = y / (2.0 * (1.0 + nu)) * (2.0 * e[(0, 1)]);
    Matrix2::new(sxx, sxy, sxy, syy)
}

/// An irregular flat mesh: a 6x4 grid with interior nodes shifted by up to 0.25 of a cell
/// (deterministic pattern), so element shapes all differ.
fn irregular_sheet() -> Mesh {
    let base = rectangle(0.6, 0.4, 6, 4).unwrap();
    let mut p = base.positions().to_vec();
    for (k, q) in p.iter_mut().enumerate() {
        let interior = q.x > 1e-9 && q.x < 0.6 - 1e-9 && q.y > 1e-9 && q.y < 0.4 - 1e-9;
        if interior {
            q.x += 0.025 * (1.7 * k as f64).sin();
            q.y += 0.025 * (2.3 * k as f64 + 0.4).cos();
        }
    }
    Mesh::new(p, base.triangles().to_vec()).unwrap()
}

#[test]
fn patch_test_linear_displacement_gives_exact_constant_strain_and_stress() {
    let flat = irregular_sheet();
    // Place the sheet in a tilted plane: X = Q X_flat + c.
    let q = rotation(Vector3::new(0.3, -1.0, 0.5), 0.9);
    let c = Vector3::new(0.1, -0.2, 0.3);
    let refp: Vec<Vector3<f64>> = flat.positions().iter().map(|p| q * p + c).collect();
    let mesh = Mesh::new(refp.clone(), flat.triangles().to_vec()).unwrap();
    let mat = MembraneMaterial::default();
    let mut m = Membrane::new(mesh, MembraneConfig::default()).unwrap();
    // Linear field in the flat frame: in-plane gradient A, out-of-plane gradient w,
    // translation b; x = Q((I + A3) X_flat + b) + c. Strains of several percent.
    let a3 = Matrix3::new(0.03, 0.01, 0.0, -0.02, 0.05, 0.0, 0.04, -0.03, 0.0);
    let b = Vector3::new(0.01, 0.02, -0.03);
    let cur: Vec<Vector3<f64>> = flat
        .positions()
        .iter()
        .map(|p| q * ((Matrix3::identity() + a3) * p + b) + c)
        .collect();
    m.set_positions(&cur).unwrap();

    // Expected Green strain (flat frame, 2x2) and stress.
    let f3 = Matrix3::identity() + a3;
    let f = Matrix3x2::from_columns(&[f3.column(0).into_owned(), f3.column(1).into_owned()]);
    let e2 = (f.transpose() * f - Matrix2::identity()) * 0.5;
    let s2 = eq5(&mat, &e2);
    let frame = Matrix3x2::from_columns(&[q * Vector3::x(), q * Vector3::y()]);
    let green_expected = -(frame * e2 * frame.transpose());
    let fq = q * f; // current tangent map in global axes
    let j = (f.transpose() * f).determinant().sqrt();
    let force_expected = -(fq * s2 * fq.transpose()) * (mat.thickness / j);

    for (e, r) in m.triangle_resultants().iter().enumerate() {
        assert!(
            (r.green_strain - green_expected).norm() <= 1e-13,
            "element {e}: strain {} vs {}",
            r.green_strain,
            green_expected
        );
        assert!(
            (r.membrane_force - force_expected).norm() <= 1e-10 * force_expected.norm(),
            "element {e}: membrane force {} vs {}",
            r.membrane_force,
            force_expected
        );
    }
    // Constant stress is in equilibrium: zero net internal force on every interior node.
    let fint = m.internal_forces();
    let typical = max_norm(&fint);
    assert!(typical > 0.0);
    for (i, p) in flat.positions().iter().enumerate() {
        let interior = p.x > 1e-9 && p.x < 0.6 - 1e-9 && p.y > 1e-9 && p.y < 0.4 - 1e-9;
        if interior {
            assert!(fint[i].norm() <= 1e-12 * typical, "node {i}: {}", fint[i]);
        }
    }
}

#[test]
fn rigid_translation_and_90_degree_rotation_of_curved_mesh_gives_zero_force() {
    let c = cylinder(&CylinderSpec {
        radius: 0.1,
        height: 0.2,
        z0: 0.0,
        n_circ: 24,
        n_axial: 8,
    })
    .unwrap();
    let mat = MembraneMaterial::default();
    let mut m = Membrane::new(c.mesh.clone(), MembraneConfig::default()).unwrap();
    let q = rotation(Vector3::new(1.0, 1.0, 0.2), std::f64::consts::FRAC_PI_2);
    let shift = Vector3::new(0.5, -1.0, 2.0);
    let moved: Vec<Vector3<f64>> = c.mesh.positions().iter().map(|p| q * p + shift).collect();
    m.set_positions(&moved).unwrap();
    let f = m.internal_forces();
    // Force scale of a unit strain on one element edge: E t h.
    let unit = mat.young_modulus * mat.thickness * 0.025;
    assert!(max_norm(&f) <= 1e-12 * unit, "max force {}", max_norm(&f));
    assert!(m.strain_energy() <= 1e-25 * unit * 0.025);
    // Control: a 1e-6 stretch on top of the rotation is clearly seen.
    let stretched: Vec<Vector3<f64>> = moved.iter().map(|p| p * (1.0 + 1e-6)).collect();
    m.set_positions(&stretched).unwrap();
    assert!(max_norm(&m.internal_forces()) > 1e-8 * unit);
}

/// Traction `sx` on the x edges and `sy` on the y edges of a `lx x ly` sheet, as
/// consistent nodal loads (corner nodes get half a share per edge) \[N\].
fn edge_loads(
    mesh: &Mesh,
    lx: f64,
    ly: f64,
    nx: usize,
    ny: usize,
    t: f64,
    sx: f64,
    sy: f64,
) -> Vec<Vector3<f64>> {
    let tol = 1e-12;
    mesh.positions()
        .iter()
        .map(|p| {
            let mut f = Vector3::zeros();
            let wy = if p.y < tol || p.y > ly - tol {
                0.5
            } else {
                1.0
            } * ly
                / ny as f64;
            let wx = if p.x < tol || p.x > lx - tol {
                0.5
            } else {
                1.0
            } * lx
                / nx as f64;
            if p.x < tol {
                f.x -= sx * t * wy;
            }
            if p.x > lx - tol {
                f.x += sx * t * wy;
            }
            if p.y < tol {
                f.y -= sy * t * wx;
            }
            if p.y > ly - tol {
                f.y += sy * t * wx;
            }
            f
        })
        .collect()
}

/// Exact St Venant–Kirchhoff stretches of a sheet under nominal tractions (force per
/// reference area) `sx`, `sy`: `lambda_i S_ii = s_i` with `S = C E`, solved by fixed point.
fn svk_stretches(mat: &MembraneMaterial, sx: f64, sy: f64) -> (f64, f64) {
    let (y, nu) = (mat.young_modulus, mat.poisson_ratio);
    let (mut lx, mut ly) = (1.0f64, 1.0f64);
    for _ in 0..200 {
        let (sxx, syy) = (sx / lx, sy / ly);
        let exx = (sxx - nu * syy) / y;
        let eyy = (syy - nu * sxx) / y;
        lx = (1.0 + 2.0 * exx).sqrt();
        ly = (1.0 + 2.0 * eyy).sqrt();
    }
    (lx, ly)
}

fn stretch_sheet(
    sx_over_e: f64,
    sy_over_e: f64,
    lx: f64,
    ly: f64,
    nx: usize,
    ny: usize,
    small_strain: bool,
) {
    let mat = MembraneMaterial::default();
    let mesh = rectangle(lx, ly, nx, ny).unwrap();
    let (sx, sy) = (sx_over_e * mat.young_modulus, sy_over_e * mat.young_modulus);
    let loads = edge_loads(&mesh, lx, ly, nx, ny, mat.thickness, sx, sy);
    // Damping near critical for the lowest stretching mode (w = pi c / L).
    let w1 = std::f64::consts::PI * mat.wave_speed() / lx.max(ly);
    let cfg = MembraneConfig {
        damping: 2.0 * w1,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(mesh, cfg).unwrap();
    // The stable step shrinks as the sheet stiffens under large stretch: re-estimate it.
    for _ in 0..6000 {
        let dt = 0.9 * m.critical_time_step().dt;
        m.step(dt, &loads).unwrap();
    }
    let (lam_x, lam_y) = svk_stretches(&mat, sx, sy);
    let p = m.positions();
    let span = |axis: usize| {
        let max = p.iter().map(|q| q[axis]).fold(f64::MIN, f64::max);
        let min = p.iter().map(|q| q[axis]).fold(f64::MAX, f64::min);
        max - min
    };
    let (mx, my) = (span(0) / lx, span(1) / ly);
    assert!((mx - lam_x).abs() <= 1e-6, "stretch x {mx} vs SVK {lam_x}");
    assert!((my - lam_y).abs() <= 1e-6, "stretch y {my} vs SVK {lam_y}");
    if small_strain {
        // Small-strain plane-stress elasticity (Hooke), to the strain's own order.
        let hooke_x = (sx - mat.poisson_ratio * sy) / mat.young_modulus;
        let hooke_y = (sy - mat.poisson_ratio * sx) / mat.young_modulus;
        assert!(((mx - 1.0) - hooke_x).abs() <= 2e-3 * hooke_x.abs().max(hooke_y.abs()));
        assert!(((my - 1.0) - hooke_y).abs() <= 2e-3 * hooke_x.abs().max(hooke_y.abs()));
    }
    // Every element carries the uniform true membrane force: applied force over current
    // length, i.e. t s_x / lambda_y along x and t s_y / lambda_x along y (compression
    // positive, so negative here).
    let nx_expected = -mat.thickness * sx / lam_y;
    let ny_expected = -mat.thickness * sy / lam_x;
    let scale = nx_expected.abs().max(ny_expected.abs());
    for (e, r) in m.triangle_resultants().iter().enumerate() {
        let n = r.membrane_force;
        assert!(
            (n[(0, 0)] - nx_expected).abs() <= 1e-5 * scale,
            "element {e}: Nxx {}",
            n[(0, 0)]
        );
        assert!(
            (n[(1, 1)] - ny_expected).abs() <= 1e-5 * scale,
            "element {e}: Nyy {}",
            n[(1, 1)]
        );
        assert!(
            n[(0, 1)].abs() <= 1e-5 * scale,
            "element {e}: Nxy {}",
            n[(0, 1)]
        );
    }
}

#[test]
fn uniaxial_strip_matches_plane_stress_elasticity() {
    stretch_sheet(1e-3, 0.0, 0.2, 0.02, 20, 2, true);
}

/// Large strain (stretch ~1.17): the exact St Venant–Kirchhoff response, no small-strain
/// approximation, to 1e-6 in the stretch.
#[test]
fn uniaxial_strip_at_large_stretch_matches_exact_svk_response() {
    stretch_sheet(0.2, 0.0, 0.2, 0.02, 20, 2, false);
}

#[test]
fn biaxial_sheet_matches_plane_stress_elasticity() {
    stretch_sheet(1e-3, 0.5e-3, 0.1, 0.1, 8, 8, true);
}

#[test]
fn public_strains_and_forces_are_compression_positive() {
    let mesh = rectangle(0.1, 0.1, 2, 2).unwrap();
    let mut m = Membrane::new(mesh.clone(), MembraneConfig::default()).unwrap();
    for (scale, sign) in [(0.99, 1.0), (1.01, -1.0)] {
        let x: Vec<Vector3<f64>> = mesh.positions().iter().map(|p| p * scale).collect();
        m.set_positions(&x).unwrap();
        for r in m.triangle_resultants() {
            for k in 0..2 {
                assert!(sign * r.principal_strains[k] > 0.0, "{r:?}");
                assert!(sign * r.principal_forces[k] > 0.0, "{r:?}");
            }
            assert!(sign * r.green_strain.trace() > 0.0);
            assert!(sign * r.membrane_force.trace() > 0.0);
            assert!(r.principal_strains[0] >= r.principal_strains[1]);
        }
    }
}

#[test]
fn tension_field_sheet_carries_tension_but_no_compression() {
    let mesh = rectangle(0.2, 0.05, 8, 2).unwrap();
    let mat = MembraneMaterial::default();
    let run = |wrinkling: crate::Wrinkling, strain: f64| {
        let cfg = MembraneConfig {
            wrinkling,
            ..MembraneConfig::default()
        };
        let mut m = Membrane::new(mesh.clone(), cfg).unwrap();
        // Plane strain along x (y held): strain `strain` in x.
        let x: Vec<Vector3<f64>> = mesh
            .positions()
            .iter()
            .map(|p| Vector3::new(p.x * (1.0 + strain), p.y, 0.0))
            .collect();
        m.set_positions(&x).unwrap();
        let f = m.internal_forces();
        // Force the right edge exerts on the rest: sum of R_int on the right-edge nodes.
        mesh.positions()
            .iter()
            .zip(&f)
            .filter(|(p, _)| p.x > 0.2 - 1e-12)
            .map(|(_, f)| f.x)
            .sum::<f64>()
    };
    // Exact SVK plane-strain resultant: P_xx = lambda S_xx, S_xx = E/(1-nu^2) E_xx.
    let expected = |eps: f64| {
        let exx = 0.5 * ((1.0 + eps) * (1.0 + eps) - 1.0);
        (1.0 + eps) * mat.young_modulus / (1.0 - mat.poisson_ratio.powi(2))
            * exx
            * mat.thickness
            * 0.05
    };
    for eps in [0.01, -0.01] {
        let elastic = run(crate::Wrinkling::Elastic, eps);
        assert!(
            (elastic - expected(eps)).abs() <= 1e-9 * expected(eps).abs(),
            "{elastic}"
        );
    }
    let taut = run(crate::Wrinkling::TensionField, 0.01);
    assert!((taut - expected(0.01)).abs() <= 1e-9 * expected(0.01));
    assert_eq!(run(crate::Wrinkling::TensionField, -0.01), 0.0);
}
