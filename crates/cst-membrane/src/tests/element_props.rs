//! Element-level properties: equilibrium, objectivity, energy consistency, the
//! critical-step bound, wrinkling.

use nalgebra::{DMatrix, Matrix2, SymmetricEigen, Vector3};
use proptest::prelude::*;

use crate::element::{element_state, linear_critical_step};
use crate::strategies;
use crate::tests::rotation;
use crate::{element_internal_forces, ElementReference, MembraneMaterial, Wrinkling};

fn forces(
    r: &ElementReference,
    x: &[Vector3<f64>; 3],
    mat: &MembraneMaterial,
    w: Wrinkling,
) -> [Vector3<f64>; 3] {
    element_internal_forces(r, x, mat, w).0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Internal forces of any triangle in any displaced state sum to zero and carry no
    /// net moment (about the origin, hence about any point).
    #[test]
    fn internal_forces_sum_to_zero_and_carry_no_moment(
        tri in strategies::triangle(1.0),
        du in strategies::displacements(3, 0.3),
        tension_field in any::<bool>(),
    ) {
        let mat = MembraneMaterial::default();
        let w = if tension_field { Wrinkling::TensionField } else { Wrinkling::Elastic };
        let r = ElementReference::new(&tri).unwrap();
        let x = [tri[0] + du[0], tri[1] + du[1], tri[2] + du[2]];
        let f = forces(&r, &x, &mat, w);
        let scale: f64 = f.iter().map(|v| v.norm()).sum::<f64>() + 1e-300;
        let lever = x.iter().map(|p| p.norm()).fold(0.0, f64::max) + 1.0;
        let sum = f[0] + f[1] + f[2];
        let moment = x[0].cross(&f[0]) + x[1].cross(&f[1]) + x[2].cross(&f[2]);
        prop_assert!(sum.norm() <= 1e-13 * scale, "sum {sum:?} vs {scale}");
        prop_assert!(moment.norm() <= 1e-12 * scale * lever, "moment {moment:?}");
    }

    /// Objectivity: a rigid rotation Q and translation of the deformed triangle rotates
    /// the forces by Q and leaves the energy unchanged.
    #[test]
    fn forces_rotate_with_the_body_and_energy_is_invariant(
        tri in strategies::triangle(1.0),
        du in strategies::displacements(3, 0.2),
        axis in strategies::point(1.0).prop_filter("axis", |a| a.norm() > 0.1),
        angle in -6.3f64..6.3,
        shift in strategies::point(10.0),
    ) {
        let mat = MembraneMaterial::default();
        let r = ElementReference::new(&tri).unwrap();
        let x = [tri[0] + du[0], tri[1] + du[1], tri[2] + du[2]];
        let q = rotation(axis, angle);
        let y = x.map(|p| q * p + shift);
        let (fx, ux) = element_internal_forces(&r, &x, &mat, Wrinkling::Elastic);
        let (fy, uy) = element_internal_forces(&r, &y, &mat, Wrinkling::Elastic);
        let scale: f64 = fx.iter().map(|v| v.norm()).sum::<f64>() + 1e-300;
        for k in 0..3 {
            prop_assert!((fy[k] - q * fx[k]).norm() <= 1e-11 * scale);
        }
        prop_assert!((uy - ux).abs() <= 1e-11 * ux.abs().max(1e-300));
    }

    /// The forces are the gradient of the strain energy (central finite differences),
    /// so the discrete system is conservative; checked for both wrinkling models.
    #[test]
    fn forces_are_the_energy_gradient(
        tri in strategies::triangle(1.0),
        du in strategies::displacements(3, 0.1),
        tension_field in any::<bool>(),
    ) {
        let mat = MembraneMaterial::default();
        let w = if tension_field { Wrinkling::TensionField } else { Wrinkling::Elastic };
        let r = ElementReference::new(&tri).unwrap();
        let x = [tri[0] + du[0], tri[1] + du[1], tri[2] + du[2]];
        let f = forces(&r, &x, &mat, w);
        let scale: f64 = f.iter().map(|v| v.norm()).sum::<f64>();
        prop_assume!(scale > 1e-6);
        let h = 1e-6;
        for a in 0..3 {
            for d in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[a][d] += h;
                xm[a][d] -= h;
                let up = element_internal_forces(&r, &xp, &mat, w).1;
                let um = element_internal_forces(&r, &xm, &mat, w).1;
                let g = (up - um) / (2.0 * h);
                prop_assert!((g - f[a][d]).abs() <= 1e-5 * scale, "node {a} dir {d}: {g} vs {}", f[a][d]);
            }
        }
    }

    /// The per-element critical step equals the exact central-difference limit
    /// `2 / w_max` of the element with lumped mass, w_max from the 9x9 eigenproblem of the
    /// element stiffness obtained by differentiating the nonlinear forces at the reference
    /// state (an independent route), for any shape and Poisson ratio. The assembled
    /// mesh's w_max is bounded by the element maximum, so the mesh estimate is safe.
    #[test]
    fn critical_step_estimate_equals_exact_element_limit(
        tri in strategies::triangle(1.0),
        nu in 0.0f64..0.499,
    ) {
        let mat = MembraneMaterial { poisson_ratio: nu, ..MembraneMaterial::default() };
        let r = ElementReference::new(&tri).unwrap();
        // Linearized stiffness by central differences of the exact forces.
        let h = 1e-7 * r.min_altitude;
        let mut k = DMatrix::<f64>::zeros(9, 9);
        for b in 0..3 {
            for e in 0..3 {
                let mut xp = tri;
                let mut xm = tri;
                xp[b][e] += h;
                xm[b][e] -= h;
                let fp = forces(&r, &xp, &mat, Wrinkling::Elastic);
                let fm = forces(&r, &xm, &mat, Wrinkling::Elastic);
                for a in 0..3 {
                    for d in 0..3 {
                        k[(3 * a + d, 3 * b + e)] = (fp[a][d] - fm[a][d]) / (2.0 * h);
                    }
                }
            }
        }
        let k = (&k + k.transpose()) * 0.5;
        let m = mat.density * mat.thickness * r.area / 3.0;
        let w2max = SymmetricEigen::new(k / m).eigenvalues.max();
        let exact = 2.0 / w2max.sqrt();
        let est = linear_critical_step(&r, &mat);
        prop_assert!((est - exact).abs() <= 1e-5 * exact, "estimate {est} exact {exact}");
    }
}

/// Tension field: equal biaxial compression is slack (zero stress), a uniaxial stretch
/// with free lateral contraction is unaffected (taut boundary), and a stretch with
/// lateral compression beyond the Poisson contraction carries exactly the uniaxial stress
/// `E E1` with no transverse stress (wrinkled).
#[test]
fn tension_field_is_slack_in_compression_and_uniaxial_when_wrinkled() {
    let mat = MembraneMaterial::default();
    let tri = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.2, 0.9, 0.0),
    ];
    let r = ElementReference::new(&tri).unwrap();
    let map = |sx: f64, sy: f64| tri.map(|p| Vector3::new(sx * p.x, sy * p.y, 0.0));
    // Slack.
    let st = element_state(&r, &map(0.95, 0.97), &mat, Wrinkling::TensionField);
    assert_eq!(st.pk2, Matrix2::zeros());
    let el = element_state(&r, &map(0.95, 0.97), &mat, Wrinkling::Elastic);
    assert!(el.pk2[(0, 0)] < 0.0);
    // Wrinkled: stretch 2 % in x, compress 3 % in y (more than nu * 2 %).
    let st = element_state(&r, &map(1.02, 0.97), &mat, Wrinkling::TensionField);
    let e1 = st.green[(0, 0)];
    assert!((st.pk2[(0, 0)] - mat.young_modulus * e1).abs() <= 1e-9 * mat.young_modulus * e1);
    assert!(st.pk2[(1, 1)].abs() <= 1e-9 * st.pk2[(0, 0)]);
    assert!(st.pk2[(0, 1)].abs() <= 1e-9 * st.pk2[(0, 0)]);
    // Continuity across the taut/wrinkled boundary (E_yy = -nu E_xx, smaller principal
    // stress zero): just inside either state the stresses agree.
    let lx: f64 = 1.02;
    let exx = 0.5 * (lx * lx - 1.0);
    let ly = (1.0 - 2.0 * mat.poisson_ratio * exx).sqrt();
    let taut = element_state(
        &r,
        &map(lx, ly * (1.0 + 1e-7)),
        &mat,
        Wrinkling::TensionField,
    );
    let wrinkled = element_state(
        &r,
        &map(lx, ly * (1.0 - 1e-7)),
        &mat,
        Wrinkling::TensionField,
    );
    assert!(taut.pk2[(1, 1)] > 0.0);
    assert!((taut.pk2 - wrinkled.pk2).norm() <= 1e-4 * taut.pk2.norm());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On random small cylinder meshes with random nodal displacements: the assembled
    /// internal forces balance (zero resultant and moment), and with both rings capped the
    /// follower pressure is the exact negative gradient of `p V` (so it sums to zero on the
    /// closed surface and is conservative), checked by central differences of the volume.
    #[test]
    fn assembled_forces_balance_and_capped_pressure_is_minus_p_grad_v(
        mesh in strategies::small_cylinder_mesh(),
        seed in 0u64..1_000_000,
        pressure in -1e3f64..1e3,
    ) {
        let loops = mesh.boundary_loops();
        let mut m = crate::Membrane::new(mesh.clone(), crate::MembraneConfig::default()).unwrap();
        // Deterministic pseudo-random displacements of 5 % of the node spread.
        let scale = 0.05 * mesh.positions().iter().map(|p| p.norm()).fold(0.0, f64::max);
        let mut s = seed;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let x: Vec<Vector3<f64>> = mesh
            .positions()
            .iter()
            .map(|p| p + Vector3::new(rnd(), rnd(), rnd()) * scale)
            .collect();
        m.set_positions(&x).unwrap();
        let f = m.internal_forces();
        let fmax = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let lever = x.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let sum: Vector3<f64> = f.iter().sum();
        let moment: Vector3<f64> = x.iter().zip(&f).map(|(p, v)| p.cross(v)).sum();
        prop_assert!(sum.norm() <= 1e-12 * fmax * f.len() as f64);
        prop_assert!(moment.norm() <= 1e-12 * fmax * lever * f.len() as f64);

        m.set_pressure(pressure).unwrap();
        m.set_pressure_caps(loops.clone()).unwrap();
        let caps = m.closing_caps(loops).unwrap();
        let fp = m.pressure_forces();
        let pmax = fp.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let psum: Vector3<f64> = fp.iter().sum();
        prop_assert!(psum.norm() <= 1e-12 * pmax.max(1e-300) * fp.len() as f64);
        let node = (seed as usize) % x.len();
        let h = 1e-6 * scale.max(1e-9);
        for d in 0..3 {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[node][d] += h;
            xm[node][d] -= h;
            let vp = crate::geometry::enclosed_volume(&xp, m.triangles(), &caps);
            let vm = crate::geometry::enclosed_volume(&xm, m.triangles(), &caps);
            let grad = (vp - vm) / (2.0 * h);
            prop_assert!(
                (fp[node][d] + pressure * grad).abs() <= 1e-6 * pmax.max(1e-300),
                "node {node} dir {d}: {} vs {}", fp[node][d], -pressure * grad
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// At a stretched state (in-plane principal stretches up to 1.3, any orientation, plus a
    /// rigid rotation) the step estimate `base_dt / sqrt(k)` stays below the exact limit
    /// `2 / w_max` of the element's *tangent* stiffness (material + geometric, by central
    /// differences of the nonlinear forces at that state).
    #[test]
    fn stretched_critical_step_estimate_is_below_the_tangent_limit(
        tri in strategies::triangle(1.0),
        l1 in 0.9f64..1.3,
        l2 in 0.9f64..1.3,
        angle in 0.0f64..3.2,
        nu in 0.0f64..0.499,
        axis in strategies::point(1.0).prop_filter("axis", |a| a.norm() > 0.1),
        turn in -3.2f64..3.2,
    ) {
        let mat = MembraneMaterial { poisson_ratio: nu, ..MembraneMaterial::default() };
        let r = ElementReference::new(&tri).unwrap();
        // In-plane stretch U = Q diag(l1, l2) Q^T in the reference frame, then a rotation.
        let (c, s) = (angle.cos(), angle.sin());
        let u2 = nalgebra::Matrix2::new(c, -s, s, c)
            * nalgebra::Matrix2::new(l1, 0.0, 0.0, l2)
            * nalgebra::Matrix2::new(c, s, -s, c);
        let rot = rotation(axis, turn);
        let x: [Vector3<f64>; 3] = tri.map(|p| {
            let local = r.frame.transpose() * (p - tri[0]);
            rot * (r.frame * (u2 * local))
        });
        let h = 1e-7 * r.min_altitude;
        let mut k = DMatrix::<f64>::zeros(9, 9);
        for b in 0..3 {
            for e in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[b][e] += h;
                xm[b][e] -= h;
                let fp = forces(&r, &xp, &mat, Wrinkling::Elastic);
                let fm = forces(&r, &xm, &mat, Wrinkling::Elastic);
                for a in 0..3 {
                    for d in 0..3 {
                        k[(3 * a + d, 3 * b + e)] = (fp[a][d] - fm[a][d]) / (2.0 * h);
                    }
                }
            }
        }
        let k = (&k + k.transpose()) * 0.5;
        let m = mat.density * mat.thickness * r.area / 3.0;
        let w2max = SymmetricEigen::new(k / m).eigenvalues.max();
        let exact = 2.0 / w2max.sqrt();
        let st = element_state(&r, &x, &mat, Wrinkling::Elastic);
        let est = linear_critical_step(&r, &mat) / crate::element::stiffening(&st.green).sqrt();
        prop_assert!(est <= exact * (1.0 + 1e-6), "estimate {est} exact {exact} (l1 {l1}, l2 {l2})");
    }
}
