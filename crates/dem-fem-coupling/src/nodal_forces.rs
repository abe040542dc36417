//! Contact force and moment at a point of a triangle → three nodal forces
//! (paper Section 2.2, Fig. 1; design §5), solved in closed form.
//!
//! # The nine equations
//!
//! A force **F** (N) and a moment **M** (N·m) act at a point **c** of the triangle
//! `x_1 x_2 x_3` (in its plane, inside or on it). We look for the three nodal
//! forces **p**_i (N) that replace them. Each has three components in the local
//! frame (**n**, **s**, **t**): **n** the unit right-hand normal of the node
//! order, **s** = **F**_shear/|**F**_shear| with **F**_shear = **F** − (**F**·**n**)**n**
//! the in-plane part of **F**, and **t** = **n** × **s**. Nine unknowns
//! `P_i^n, P_i^s, P_i^t`, nine equations:
//!
//! * force balance (3): Σ **p**_i = **F**;
//! * moment balance about **c** (3): Σ (**x**_i − **c**) × **p**_i = **M**;
//! * barycentric shear weights (2 new ones, the third is force balance along
//!   **s**): `P_i^s = w_i F_s`, `w_i = A_i / A`, with `A_i` the sub-area opposite
//!   node i (so `w_i` are the barycentric coordinates λ_i of **c**);
//! * the t condition (1): Σ `P_i^t d_{i,t}` = 0, `d_{i,t}` = (**x**_i − **c**)·**t**.
//!
//! # Reduction
//!
//! Write **r**_i = **x**_i − **c** = a_i **s** + b_i **t** (in-plane, so no **n**
//! part). With **s**×**t** = **n**, **t**×**n** = **s**, **n**×**s** = **t**:
//!
//! **r**_i × **p**_i = (b_i P_i^n) **s** − (a_i P_i^n) **t** + (a_i P_i^t − b_i P_i^s) **n**.
//!
//! The equations split into three independent groups.
//!
//! 1. **Normal components.** Σ P_i^n = F_n, Σ a_i P_i^n = −M_t, Σ b_i P_i^n = M_s,
//!    i.e. Σ P_i^n = F_n and Σ P_i^n **r**_i = **n** × **M**. The matrix
//!    `[1 1 1; a_1 a_2 a_3; b_1 b_2 b_3]` is the barycentric one. Its inverse is
//!    known: the barycentric coordinate λ_i(**x**) is affine with in-plane gradient
//!    **g**_i = **n** × **e**_i / (2A), **e**_i = **x**_k − **x**_j for (i, j, k)
//!    cyclic (the edge opposite node i). Since Σ λ_i(**x**) = 1 and
//!    Σ λ_i(**x**) **r**_i = **x** − **c** for every **x**, we have Σ λ_i(**c**) = 1,
//!    Σ λ_i(**c**) **r**_i = 0, Σ **g**_i = 0 and Σ **r**_i **g**_iᵀ = identity on the
//!    plane. Hence `P_i = f λ_i + g_i · m` solves Σ P_i = f, Σ P_i **r**_i = **m**.
//!    With **m** = **n** × **M**, (**n** × **e**_i)·(**n** × **M**) = **e**_i·**M**, so
//!
//!    `P_i^n = F_n λ_i + (e_i · M) / (2A)`.
//!
//! 2. **Shear components**: prescribed, `P_i^s = λ_i F_s`. They sum to F_s and
//!    their moment about **c** is −Σ b_i λ_i F_s **n** = 0, because Σ λ_i **r**_i = 0.
//!
//! 3. **t components.** Σ P_i^t = F_t = 0 (by the choice of **s**), the t condition
//!    Σ b_i P_i^t = 0, and the normal moment Σ a_i P_i^t − Σ b_i P_i^s = M_n, which
//!    by group 2 is Σ a_i P_i^t = M_n. Same matrix, right-hand side
//!    (0, M_n, 0), i.e. **m** = M_n **s**:
//!
//!    `P_i^t = M_n (g_i · s) = −M_n (e_i · t) / (2A)`.
//!
//! So **p**_i = (F_n λ_i + **e**_i·**M**/(2A)) **n** + λ_i **F**_shear
//! − M_n (**e**_i·**t**)/(2A) **t**:
//!
//! $$ \mathbf{p_i} = \left( F_n \lambda_i + \frac{\mathbf{e_i} \cdot \mathbf{M}}{2A} \right)
//! \mathbf{n} + \lambda_i \mathbf{F_{shear}} - M_n \frac{\mathbf{e_i} \cdot \mathbf{t}}{2A}
//! \mathbf{t}, \qquad \lambda_i = \frac{A_i}{A}, \qquad \mathbf{e_i} = \mathbf{x_k} - \mathbf{x_j} $$
//!
//! with (i, j, k) cyclic. An in-plane moment (bending, e.g. rolling
//! resistance) is carried by the normal components; the twisting moment M_n by
//! the t components. The paper's membrane contact has no rolling resistance and
//! no twist, so in a triaxial run the only moment is the couple that moves the
//! force from the law's contact point to the triangle point (half the overlap
//! along the contact normal, see [`crate::binding`]); for a face contact it lies
//! in the plane (M_n = 0) and the split is the barycentric one plus its normal
//! correction. A general 3-D **M** is accepted here.
//!
//! # When F_shear = 0
//!
//! **s** is then undefined. We take **s** along the first edge, (**x**_2 − **x**_1)
//! normalised (node order as given; the rule is [`SHEAR_DIRECTION_FALLBACK`]).
//! The only term that depends on **s** is the t term, through **t** and M_n. It
//! vanishes when M_n = 0, so without a twisting moment the result does not depend
//! on the fallback direction (tested). With a twist and no shear force the t term
//! depends on that choice, as the paper's scheme itself does: all nine equations
//! hold for any **s**. The shear term is written λ_i **F**_shear (not λ_i F_s **s**),
//! so force balance is exact whichever **s** is used.
//!
//! # Tolerances
//!
//! **c** must be inside or on the triangle: each λ_i ≥ −[`NodalForceTolerance::barycentric`]
//! (default 1e-9), and within [`NodalForceTolerance::off_plane`] × longest edge of
//! the plane (default 1e-9). A point within the plane tolerance is projected onto
//! the plane before solving, so moment balance then holds about the projected
//! point; the difference is at most tolerance × longest edge × |**F**|.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite_vec, CouplingError};
use crate::geometry::TriangleFrame;

/// Relative size of |**F**_shear| against |**F**| below which the shear force
/// counts as zero and **s** falls back to the direction of edge `x_1 → x_2`
/// (local nodes 0 → 1), projected on the plane.
pub const SHEAR_DIRECTION_FALLBACK: f64 = 1e-12;

/// How far outside the triangle a contact point may be (round-off of the
/// caller's geometry) before it is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NodalForceTolerance {
    /// Smallest accepted barycentric coordinate is `-barycentric`; dimensionless.
    /// Default 1e-9.
    pub barycentric: f64,
    /// Largest accepted distance from the plane, relative to the longest edge;
    /// dimensionless. Default 1e-9.
    pub off_plane: f64,
}

impl Default for NodalForceTolerance {
    fn default() -> Self {
        Self {
            barycentric: 1e-9,
            off_plane: 1e-9,
        }
    }
}

/// Result of [`nodal_forces`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodalForces {
    /// Force on each node, N, global frame, same order as the nodes given.
    /// Sign: these are the forces the contact applies to the triangle (pass −F
    /// and −M of the sphere's force if you hold the sphere's side).
    pub forces: [Vector3<f64>; 3],
    /// Barycentric coordinates λ_i = A_i/A of the contact point (after projection
    /// onto the plane), summing to 1; dimensionless.
    pub barycentric: [f64; 3],
    /// Unit right-hand normal **n** of the node order.
    pub normal: Vector3<f64>,
    /// Unit shear direction **s** used (F_shear/|F_shear|, or the fallback).
    pub shear_direction: Vector3<f64>,
}

/// Nodal forces equivalent to force `f` (N) and moment `m` (N·m) applied at
/// point `c` (m) of triangle `x` (m), with the default tolerances. See the module
/// docs for the equations and their closed-form solution.
///
/// # Errors
/// [`CouplingError::NonFinite`], [`CouplingError::DegenerateTriangle`],
/// [`CouplingError::ContactPointOffPlane`], [`CouplingError::ContactPointOutside`].
pub fn nodal_forces(
    x: &[Vector3<f64>; 3],
    c: &Vector3<f64>,
    f: &Vector3<f64>,
    m: &Vector3<f64>,
) -> Result<NodalForces, CouplingError> {
    nodal_forces_with_tolerance(x, c, f, m, &NodalForceTolerance::default())
}

/// [`nodal_forces`] with explicit tolerances.
///
/// # Errors
/// As [`nodal_forces`]; also [`CouplingError::InvalidConfig`] for a negative or
/// non-finite tolerance.
pub fn nodal_forces_with_tolerance(
    x: &[Vector3<f64>; 3],
    c: &Vector3<f64>,
    f: &Vector3<f64>,
    m: &Vector3<f64>,
    tol: &NodalForceTolerance,
) -> Result<NodalForces, CouplingError> {
    check_tolerance(tol)?;
    let frame = TriangleFrame::new(x)?;
    check_finite_vec("contact point", c)?;
    let centroid = (x[0] + x[1] + x[2]) / 3.0;
    let distance = frame.normal.dot(&(c - centroid));
    let allowed = tol.off_plane * frame.longest_edge;
    if distance.is_nan() || distance.abs() > allowed {
        return Err(CouplingError::ContactPointOffPlane {
            distance,
            tolerance: allowed,
        });
    }
    let l = frame.barycentric(x, c);
    solve(x, &frame, l, f, m, tol, None)
}

/// Nodal forces for a contact point given by its barycentric coordinates
/// `barycentric` (dimensionless, summing to 1 within 1e-9) on triangle `x`,
/// e.g. from [`crate::sphere_triangle::closest_point_on_triangle`]. Cheaper than
/// [`nodal_forces`] and exactly in the plane.
///
/// # Errors
/// [`CouplingError::NonFinite`], [`CouplingError::DegenerateTriangle`],
/// [`CouplingError::BarycentricSum`], [`CouplingError::ContactPointOutside`].
pub fn nodal_forces_at_barycentric(
    x: &[Vector3<f64>; 3],
    barycentric: &[f64; 3],
    f: &Vector3<f64>,
    m: &Vector3<f64>,
) -> Result<NodalForces, CouplingError> {
    let tol = NodalForceTolerance::default();
    let frame = TriangleFrame::new(x)?;
    for &value in barycentric {
        if !value.is_finite() {
            return Err(CouplingError::NonFinite {
                what: "barycentric coordinate",
                value,
            });
        }
    }
    let sum = barycentric[0] + barycentric[1] + barycentric[2];
    if (sum - 1.0).abs() > 1e-9 {
        return Err(CouplingError::BarycentricSum {
            sum,
            tolerance: 1e-9,
        });
    }
    let l = [
        barycentric[0] / sum,
        barycentric[1] / sum,
        barycentric[2] / sum,
    ];
    solve(x, &frame, l, f, m, &tol, None)
}

fn check_tolerance(tol: &NodalForceTolerance) -> Result<(), CouplingError> {
    for (name, value) in [
        ("NodalForceTolerance::barycentric", tol.barycentric),
        ("NodalForceTolerance::off_plane", tol.off_plane),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(CouplingError::InvalidConfig {
                name,
                value,
                reason: "must be finite and >= 0",
            });
        }
    }
    Ok(())
}

fn solve(
    x: &[Vector3<f64>; 3],
    frame: &TriangleFrame,
    l: [f64; 3],
    f: &Vector3<f64>,
    m: &Vector3<f64>,
    tol: &NodalForceTolerance,
    shear_direction_override: Option<Vector3<f64>>,
) -> Result<NodalForces, CouplingError> {
    check_finite_vec("contact force", f)?;
    check_finite_vec("contact moment", m)?;
    for (node, &barycentric) in l.iter().enumerate() {
        if barycentric.is_nan() || barycentric < -tol.barycentric {
            return Err(CouplingError::ContactPointOutside {
                node,
                barycentric,
                tolerance: tol.barycentric,
            });
        }
    }
    let n = frame.normal;
    let f_n = f.dot(&n);
    let f_shear = f - n * f_n;
    let f_shear_norm = f_shear.norm();
    let s = if let Some(s) = shear_direction_override {
        s
    } else if f_shear_norm > SHEAR_DIRECTION_FALLBACK * f.norm() && f_shear_norm > 0.0 {
        f_shear / f_shear_norm
    } else {
        let e = x[1] - x[0];
        let e = e - n * n.dot(&e);
        e / e.norm()
    };
    let t = n.cross(&s);
    let m_n = m.dot(&n);
    let inv_2a = 1.0 / frame.doubled_area;
    // Edge opposite node i, e_i = x_k - x_j with (i, j, k) cyclic.
    let e = [x[2] - x[1], x[0] - x[2], x[1] - x[0]];
    let mut forces = [Vector3::zeros(); 3];
    for i in 0..3 {
        let p_n = f_n * l[i] + e[i].dot(m) * inv_2a;
        let p_t = -m_n * e[i].dot(&t) * inv_2a;
        forces[i] = n * p_n + f_shear * l[i] + t * p_t;
    }
    Ok(NodalForces {
        forces,
        barycentric: l,
        normal: n,
        shear_direction: s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strategies::{barycentric, triangle, vector};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn point(x: &[Vector3<f64>; 3], l: &[f64; 3]) -> Vector3<f64> {
        x[0] * l[0] + x[1] * l[1] + x[2] * l[2]
    }

    fn moment_about(
        x: &[Vector3<f64>; 3],
        p: &[Vector3<f64>; 3],
        o: &Vector3<f64>,
    ) -> Vector3<f64> {
        (0..3).map(|i| (x[i] - o).cross(&p[i])).sum()
    }

    fn longest(x: &[Vector3<f64>; 3]) -> f64 {
        (x[1] - x[0])
            .norm()
            .max((x[2] - x[1]).norm())
            .max((x[0] - x[2]).norm())
    }

    /// Worst error seen by the proptests, relative to |F| L + |M|; printed by
    /// `--nocapture` and asserted below 1e-12.
    const ROUND_OFF: f64 = 1e-12;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn nodal_forces_reproduce_force_and_moment_about_any_point(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f in vector(100.0),
            m in vector(1.0),
            o in vector(1.0),
        ) {
            let c = point(&x, &l);
            let r = nodal_forces(&x, &c, &f, &m).unwrap();
            let scale = f.norm() * (longest(&x) + (c - o).norm()) + m.norm();
            let sum: Vector3<f64> = r.forces.iter().sum();
            prop_assert!((sum - f).norm() <= ROUND_OFF * (f.norm() + m.norm() / longest(&x)),
                "force balance error {}", (sum - f).norm());
            let expected = (c - o).cross(&f) + m;
            let got = moment_about(&x, &r.forces, &o);
            prop_assert!((got - expected).norm() <= ROUND_OFF * scale,
                "moment error {} (scale {scale})", (got - expected).norm());
        }

        #[test]
        fn shear_components_are_barycentric_and_t_condition_holds(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f in vector(100.0),
            m in vector(1.0),
        ) {
            let c = point(&x, &l);
            let r = nodal_forces(&x, &c, &f, &m).unwrap();
            let n = r.normal;
            let s = r.shear_direction;
            let t = n.cross(&s);
            let f_s = f.dot(&s);
            let scale = f.norm() + m.norm() / longest(&x);
            for i in 0..3 {
                prop_assert!((r.forces[i].dot(&s) - r.barycentric[i] * f_s).abs() <= ROUND_OFF * scale);
                prop_assert!((r.barycentric[i] - l[i]).abs() <= 1e-9);
            }
            let t_moment: f64 = (0..3).map(|i| r.forces[i].dot(&t) * (x[i] - c).dot(&t)).sum();
            prop_assert!(t_moment.abs() <= ROUND_OFF * scale * longest(&x), "t condition {t_moment}");
            // s is the shear direction of F, so F has no t component.
            prop_assert!(f.dot(&t).abs() <= ROUND_OFF * f.norm());
        }

        #[test]
        fn pure_normal_force_splits_exactly_barycentrically(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f_n in -100.0..100.0f64,
        ) {
            let frame = TriangleFrame::new(&x).unwrap();
            let f = frame.normal * f_n;
            let r = nodal_forces_at_barycentric(&x, &l, &f, &Vector3::zeros()).unwrap();
            for i in 0..3 {
                prop_assert!((r.forces[i] - f * l[i]).norm() <= 1e-14 * f_n.abs());
            }
        }

        #[test]
        fn without_shear_or_twist_the_fallback_direction_does_not_matter(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f_n in -100.0..100.0f64,
            m in vector(1.0),
            angle in 0.0..std::f64::consts::TAU,
        ) {
            let frame = TriangleFrame::new(&x).unwrap();
            let n = frame.normal;
            let f = n * f_n;
            let m_in_plane = m - n * n.dot(&m);
            let base = nodal_forces_at_barycentric(&x, &l, &f, &m_in_plane).unwrap();
            let e1 = (x[1] - x[0]).normalize();
            let e2 = n.cross(&e1);
            let s = e1 * angle.cos() + e2 * angle.sin();
            let other = solve(&x, &frame, base.barycentric, &f, &m_in_plane,
                &NodalForceTolerance::default(), Some(s)).unwrap();
            let scale = f_n.abs() + m.norm() / longest(&x);
            for i in 0..3 {
                prop_assert!((base.forces[i] - other.forces[i]).norm() <= ROUND_OFF * scale);
            }
        }

        #[test]
        fn any_shear_direction_satisfies_balance_when_twisted_without_shear(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f_n in -100.0..100.0f64,
            m in vector(1.0),
            angle in 0.0..std::f64::consts::TAU,
        ) {
            let frame = TriangleFrame::new(&x).unwrap();
            let n = frame.normal;
            let f = n * f_n;
            let e1 = (x[1] - x[0]).normalize();
            let s = e1 * angle.cos() + n.cross(&e1) * angle.sin();
            let r = solve(&x, &frame, l, &f, &m, &NodalForceTolerance::default(), Some(s)).unwrap();
            let c = point(&x, &l);
            let scale = f_n.abs() * longest(&x) + m.norm();
            prop_assert!((moment_about(&x, &r.forces, &c) - m).norm() <= ROUND_OFF * scale);
            let sum: Vector3<f64> = r.forces.iter().sum();
            prop_assert!((sum - f).norm() <= ROUND_OFF * scale / longest(&x));
        }

        #[test]
        fn permuting_the_nodes_permutes_the_forces(
            x in triangle(0.01, 0.5, 0.05),
            l in barycentric(),
            f in vector(100.0),
            m in vector(1.0),
        ) {
            let r = nodal_forces_at_barycentric(&x, &l, &f, &m).unwrap();
            // Reversing the order flips the right-hand normal.
            let xr = [x[2], x[1], x[0]];
            let lr = [l[2], l[1], l[0]];
            let rr = nodal_forces_at_barycentric(&xr, &lr, &f, &m).unwrap();
            let scale = f.norm() + m.norm() / longest(&x);
            for i in 0..3 {
                prop_assert!((r.forces[i] - rr.forces[2 - i]).norm() <= ROUND_OFF * scale);
            }
        }
    }

    #[test]
    fn twisting_moment_is_carried_by_in_plane_t_forces() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let c = Vector3::new(0.25, 0.25, 0.0);
        let f = Vector3::new(3.0, 0.0, 0.0); // s = +x, t = +y
        let m = Vector3::new(0.0, 0.0, 2.0); // pure twist
        let r = nodal_forces(&x, &c, &f, &m).unwrap();
        for p in &r.forces {
            assert_eq!(p.z, 0.0, "a twist produces no normal force");
        }
        // x components are the barycentric shear split; y components carry M_n.
        assert_relative_eq!(r.forces[0].x, 1.5, epsilon = 1e-14);
        assert_relative_eq!(r.forces[1].x, 0.75, epsilon = 1e-14);
        assert_relative_eq!(r.forces[2].x, 0.75, epsilon = 1e-14);
        // P_i^t = -M_n (e_i . t) / 2A with 2A = 1: e_0 = x2-x1 = (-1,1), e_1 = x0-x2 = (0,-1), e_2 = (1,0).
        assert_relative_eq!(r.forces[0].y, -2.0, epsilon = 1e-14);
        assert_relative_eq!(r.forces[1].y, 2.0, epsilon = 1e-14);
        assert_relative_eq!(r.forces[2].y, 0.0, epsilon = 1e-14);
        let mz: f64 = (0..3).map(|i| (x[i] - c).cross(&r.forces[i]).z).sum();
        assert_relative_eq!(mz, 2.0, epsilon = 1e-14);
    }

    #[test]
    fn bending_moment_on_the_centroid_is_a_normal_force_couple() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let c = Vector3::new(1.0 / 3.0, 1.0 / 3.0, 0.0);
        let m = Vector3::new(0.0, 1.0, 0.0);
        let r = nodal_forces(&x, &c, &Vector3::zeros(), &m).unwrap();
        // P_i^n = e_i . M / 2A: (1, -1, 0).
        assert_relative_eq!(r.forces[0], Vector3::new(0.0, 0.0, 1.0), epsilon = 1e-14);
        assert_relative_eq!(r.forces[1], Vector3::new(0.0, 0.0, -1.0), epsilon = 1e-14);
        assert_relative_eq!(r.forces[2], Vector3::zeros(), epsilon = 1e-14);
    }

    #[test]
    fn bad_inputs_return_named_errors() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let z = Vector3::zeros();
        let f = Vector3::new(0.0, 0.0, 1.0);
        let collinear = [x[0], x[1], Vector3::new(2.0, 0.0, 0.0)];
        assert!(matches!(
            nodal_forces(&collinear, &z, &f, &z),
            Err(CouplingError::DegenerateTriangle { .. })
        ));
        assert!(matches!(
            nodal_forces(&x, &Vector3::new(0.6, 0.6, 0.0), &f, &z),
            Err(CouplingError::ContactPointOutside { node: 0, .. })
        ));
        assert!(matches!(
            nodal_forces(&x, &Vector3::new(0.2, 0.2, 1e-6), &f, &z),
            Err(CouplingError::ContactPointOffPlane { .. })
        ));
        // Within the plane tolerance: accepted.
        assert!(nodal_forces(&x, &Vector3::new(0.2, 0.2, 1e-12), &f, &z).is_ok());
        assert!(matches!(
            nodal_forces(
                &x,
                &Vector3::new(0.2, 0.2, 0.0),
                &Vector3::new(f64::NAN, 0.0, 0.0),
                &z
            ),
            Err(CouplingError::NonFinite {
                what: "contact force",
                ..
            })
        ));
        assert!(matches!(
            nodal_forces_at_barycentric(&x, &[0.5, 0.5, 0.5], &f, &z),
            Err(CouplingError::BarycentricSum { .. })
        ));
        let bad = NodalForceTolerance {
            barycentric: -1.0,
            off_plane: 0.0,
        };
        assert!(matches!(
            nodal_forces_with_tolerance(&x, &z, &f, &z, &bad),
            Err(CouplingError::InvalidConfig { .. })
        ));
    }
}
