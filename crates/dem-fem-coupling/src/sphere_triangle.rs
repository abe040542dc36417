//! Narrow phase: closest point of a triangle to a point, and sphere–triangle
//! contact (overlap, normal, feature touched).
//!
//! # Method
//!
//! The closest point of a triangle to **p** is the projection of **p** on the
//! plane when that projection is strictly inside (all barycentric coordinates
//! above [`FACE_TOLERANCE`]); otherwise it lies on the boundary, and it is the
//! nearest of the three closest points on the edges (each a clamped projection
//! on a segment, which is a vertex when the clamp is active). The boundary branch
//! is taken slightly *inside* the face too (within `FACE_TOLERANCE`), so a point
//! right above an edge is reported as `Edge`, not as `Face` by both triangles
//! sharing that edge.
//!
//! Robustness near edges and vertices: the segment projections are computed from
//! the edge's end with the lower global node id (see `closest_point_canonical`),
//! so two triangles sharing an edge compute the same bits for the same edge point
//! and classify edge-versus-vertex identically; the de-duplication in
//! [`crate::mesh_contacts`] relies on it. The point found is continuous in **p**
//! across all region boundaries.
//!
//! Sidedness: the contact is two-sided (the normal follows the centre), so a
//! sphere whose centre crossed the triangle would be pushed on through. That
//! needs an overlap above the radius; with the membrane contact stiffness
//! K_n = E_mod π R1 (Eq. A2, R2 = 0) it takes a force of about E_mod π R1², i.e.
//! 5.7 kN for E_mod = 450 MPa and R1 = 2 mm, against a few newtons per grain at
//! 400 kPa. The binding should still treat an overlap above the radius as an
//! error (time step too large) rather than carry on.
//!
//! Conventions: lengths in m. The contact normal points from the closest point
//! towards the sphere centre (the direction of the force on the sphere). The
//! overlap is radius − distance, positive when the sphere penetrates.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite_vec, CouplingError};
use crate::geometry::TriangleFrame;

/// Smallest barycentric coordinate (dimensionless) for which the projection of
/// the query point counts as strictly inside the face.
pub const FACE_TOLERANCE: f64 = 1e-12;

/// Distance from the triangle, relative to its longest edge, below which the
/// centre is taken to lie on the triangle and the contact normal falls back to
/// the triangle's right-hand normal.
pub const NORMAL_FALLBACK: f64 = 1e-12;

/// The part of a triangle the closest point lies on (local indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Feature {
    /// Interior of the face.
    Face,
    /// Interior of edge `k`, which joins local nodes `k` and `(k + 1) % 3`.
    Edge(u8),
    /// Local node `k`.
    Vertex(u8),
}

/// Closest point of a triangle to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point, m.
    pub point: Vector3<f64>,
    /// Its barycentric coordinates (dimensionless, ≥ 0, sum 1).
    pub barycentric: [f64; 3],
    /// Feature it lies on.
    pub feature: Feature,
    /// Distance from the query point, m (≥ 0).
    pub distance: f64,
}

/// A sphere overlapping a triangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SphereTriangleContact {
    /// Contact point: the closest point of the triangle to the centre, m.
    pub point: Vector3<f64>,
    /// Unit normal from the contact point to the centre (force direction on the
    /// sphere). Falls back to the triangle's right-hand normal when the centre is
    /// on the triangle (distance below [`NORMAL_FALLBACK`] × longest edge).
    pub normal: Vector3<f64>,
    /// Overlap radius − distance, m (> 0 for a contact).
    pub overlap: f64,
    /// Distance from the centre to the contact point, m.
    pub distance: f64,
    /// Feature touched (local indices of this triangle).
    pub feature: Feature,
    /// Barycentric coordinates of the contact point on this triangle.
    pub barycentric: [f64; 3],
}

/// Closest point of triangle `x` (m) to `p` (m).
///
/// # Errors
/// [`CouplingError::NonFinite`], [`CouplingError::DegenerateTriangle`].
pub fn closest_point_on_triangle(
    p: &Vector3<f64>,
    x: &[Vector3<f64>; 3],
) -> Result<ClosestPoint, CouplingError> {
    let frame = TriangleFrame::new(x)?;
    check_finite_vec("query point", p)?;
    Ok(closest_point_canonical(p, x, &frame, [0, 1, 2]))
}

/// Contact between the sphere (`centre`, m; `radius`, m) and triangle `x`;
/// `None` when the sphere does not overlap it (overlap ≤ 0).
///
/// # Errors
/// [`CouplingError::InvalidRadius`], [`CouplingError::NonFinite`],
/// [`CouplingError::DegenerateTriangle`].
pub fn sphere_triangle(
    centre: &Vector3<f64>,
    radius: f64,
    x: &[Vector3<f64>; 3],
) -> Result<Option<SphereTriangleContact>, CouplingError> {
    check_radius(0, radius)?;
    let frame = TriangleFrame::new(x)?;
    check_finite_vec("sphere centre", centre)?;
    let cp = closest_point_canonical(centre, x, &frame, [0, 1, 2]);
    Ok(contact_from_closest(centre, radius, &frame, &cp))
}

pub(crate) fn check_radius(sphere: usize, radius: f64) -> Result<(), CouplingError> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(CouplingError::InvalidRadius { sphere, radius });
    }
    Ok(())
}

pub(crate) fn contact_from_closest(
    centre: &Vector3<f64>,
    radius: f64,
    frame: &TriangleFrame,
    cp: &ClosestPoint,
) -> Option<SphereTriangleContact> {
    let overlap = radius - cp.distance;
    if overlap.is_nan() || overlap <= 0.0 {
        return None;
    }
    let normal = if cp.distance > NORMAL_FALLBACK * frame.longest_edge {
        (centre - cp.point) / cp.distance
    } else {
        frame.normal
    };
    Some(SphereTriangleContact {
        point: cp.point,
        normal,
        overlap,
        distance: cp.distance,
        feature: cp.feature,
        barycentric: cp.barycentric,
    })
}

/// Closest point with the edge computations oriented by `ids` (global node ids):
/// each segment is parametrised from its end with the smaller id, so triangles
/// sharing an edge get identical bits for it.
pub(crate) fn closest_point_canonical(
    p: &Vector3<f64>,
    x: &[Vector3<f64>; 3],
    frame: &TriangleFrame,
    ids: [u32; 3],
) -> ClosestPoint {
    let l = frame.barycentric(x, p);
    if l[0] > FACE_TOLERANCE && l[1] > FACE_TOLERANCE && l[2] > FACE_TOLERANCE {
        let point = x[0] * l[0] + x[1] * l[1] + x[2] * l[2];
        return ClosestPoint {
            point,
            barycentric: l,
            feature: Feature::Face,
            distance: (p - point).norm(),
        };
    }
    let mut best: Option<(f64, ClosestPoint)> = None;
    for k in 0..3 {
        let k1 = (k + 1) % 3;
        let (a, b) = if ids[k] <= ids[k1] { (k, k1) } else { (k1, k) };
        let ab = x[b] - x[a];
        let t = (p - x[a]).dot(&ab) / ab.norm_squared();
        let mut bary = [0.0; 3];
        let (point, feature) = if t <= 0.0 {
            bary[a] = 1.0;
            (x[a], Feature::Vertex(a as u8))
        } else if t >= 1.0 {
            bary[b] = 1.0;
            (x[b], Feature::Vertex(b as u8))
        } else {
            bary[a] = 1.0 - t;
            bary[b] = t;
            (x[a] + ab * t, Feature::Edge(k as u8))
        };
        let d2 = (p - point).norm_squared();
        if best.as_ref().is_none_or(|(bd2, _)| d2 < *bd2) {
            best = Some((
                d2,
                ClosestPoint {
                    point,
                    barycentric: bary,
                    feature,
                    distance: d2.sqrt(),
                },
            ));
        }
    }
    // Three edges were examined, so `best` is set.
    best.map(|(_, cp)| cp).unwrap_or(ClosestPoint {
        point: x[0],
        barycentric: [1.0, 0.0, 0.0],
        feature: Feature::Vertex(0),
        distance: (p - x[0]).norm(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strategies::{triangle, vector};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn unit_right() -> [Vector3<f64>; 3] {
        [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn hand_cases_face_edge_vertex() {
        let x = unit_right();
        // Above the face.
        let c = closest_point_on_triangle(&Vector3::new(0.25, 0.25, 2.0), &x).unwrap();
        assert_eq!(c.feature, Feature::Face);
        assert_relative_eq!(c.point, Vector3::new(0.25, 0.25, 0.0), epsilon = 1e-15);
        assert_relative_eq!(c.distance, 2.0, epsilon = 1e-15);
        assert_relative_eq!(c.barycentric[0], 0.5, epsilon = 1e-15);
        // Below edge 0 (nodes 0-1, the x axis).
        let c = closest_point_on_triangle(&Vector3::new(0.3, -1.0, 1.0), &x).unwrap();
        assert_eq!(c.feature, Feature::Edge(0));
        assert_relative_eq!(c.point, Vector3::new(0.3, 0.0, 0.0), epsilon = 1e-15);
        assert_relative_eq!(c.distance, 2f64.sqrt(), epsilon = 1e-15);
        assert_relative_eq!(c.barycentric[1], 0.3, epsilon = 1e-15);
        // Beyond the hypotenuse (edge 1, nodes 1-2).
        let c = closest_point_on_triangle(&Vector3::new(1.0, 1.0, 0.0), &x).unwrap();
        assert_eq!(c.feature, Feature::Edge(1));
        assert_relative_eq!(c.point, Vector3::new(0.5, 0.5, 0.0), epsilon = 1e-15);
        // Vertex regions.
        let c = closest_point_on_triangle(&Vector3::new(-1.0, -2.0, 0.5), &x).unwrap();
        assert_eq!(c.feature, Feature::Vertex(0));
        assert_eq!(c.point, x[0]);
        let c = closest_point_on_triangle(&Vector3::new(3.0, -0.5, 0.0), &x).unwrap();
        assert_eq!(c.feature, Feature::Vertex(1));
        let c = closest_point_on_triangle(&Vector3::new(-0.1, 1.5, -3.0), &x).unwrap();
        assert_eq!(c.feature, Feature::Vertex(2));
        assert_eq!(c.barycentric, [0.0, 0.0, 1.0]);
    }

    #[test]
    fn sphere_contact_overlap_and_normal() {
        let x = unit_right();
        let c = sphere_triangle(&Vector3::new(0.2, 0.3, -0.1), 0.25, &x)
            .unwrap()
            .unwrap();
        assert_relative_eq!(c.overlap, 0.15, epsilon = 1e-15);
        assert_relative_eq!(c.normal, Vector3::new(0.0, 0.0, -1.0), epsilon = 1e-15);
        // Touching exactly is not a contact; just outside neither.
        assert!(sphere_triangle(&Vector3::new(0.2, 0.3, 0.25), 0.25, &x)
            .unwrap()
            .is_none());
        // Edge contact: normal is in the plane of the edge, away from it.
        let c = sphere_triangle(&Vector3::new(0.5, -0.3, 0.4), 1.0, &x)
            .unwrap()
            .unwrap();
        assert_eq!(c.feature, Feature::Edge(0));
        assert_relative_eq!(c.normal, Vector3::new(0.0, -0.6, 0.8), epsilon = 1e-15);
        assert_relative_eq!(c.overlap, 0.5, epsilon = 1e-15);
        // Centre on the face: the right-hand normal is used.
        let c = sphere_triangle(&Vector3::new(0.2, 0.2, 0.0), 0.1, &x)
            .unwrap()
            .unwrap();
        assert_eq!(c.normal, Vector3::new(0.0, 0.0, 1.0));
        assert_relative_eq!(c.overlap, 0.1);
    }

    #[test]
    fn bad_inputs_return_named_errors() {
        let x = unit_right();
        assert!(matches!(
            sphere_triangle(&Vector3::zeros(), -1.0, &x),
            Err(CouplingError::InvalidRadius { radius, .. }) if radius == -1.0
        ));
        assert!(matches!(
            sphere_triangle(&Vector3::zeros(), f64::NAN, &x),
            Err(CouplingError::InvalidRadius { .. })
        ));
        assert!(matches!(
            sphere_triangle(&Vector3::new(f64::INFINITY, 0.0, 0.0), 1.0, &x),
            Err(CouplingError::NonFinite { .. })
        ));
        let flat = [x[0], x[0], x[1]];
        assert!(matches!(
            closest_point_on_triangle(&Vector3::zeros(), &flat),
            Err(CouplingError::DegenerateTriangle { .. })
        ));
    }

    #[test]
    fn closest_point_is_continuous_across_region_boundaries() {
        // Walk a point along a line through face, edge and vertex regions in
        // tiny steps: the closest point must move by at most the step.
        let x = [
            Vector3::new(0.1, -0.2, 0.0),
            Vector3::new(1.3, 0.1, 0.2),
            Vector3::new(0.2, 0.9, -0.1),
        ];
        let a = Vector3::new(-1.0, -1.0, 0.3);
        let b = Vector3::new(2.0, 1.5, -0.2);
        let steps = 20_000;
        let step = (b - a).norm() / steps as f64;
        let mut prev = closest_point_on_triangle(&a, &x).unwrap().point;
        let mut seen = std::collections::BTreeSet::new();
        for i in 1..=steps {
            let p = a + (b - a) * (i as f64 / steps as f64);
            let c = closest_point_on_triangle(&p, &x).unwrap();
            seen.insert(c.feature);
            assert!(
                (c.point - prev).norm() <= step * (1.0 + 1e-9),
                "jump at step {i}"
            );
            prev = c.point;
        }
        assert!(
            seen.len() >= 3,
            "the walk should cross several regions: {seen:?}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        #[test]
        fn closest_point_is_on_the_triangle_and_no_sampled_point_is_closer(
            x in triangle(0.01, 0.02, 0.02),
            p in vector(0.03),
        ) {
            let c = closest_point_on_triangle(&p, &x).unwrap();
            let l = c.barycentric;
            prop_assert!(l.iter().all(|&v| v >= 0.0));
            prop_assert!((l[0] + l[1] + l[2] - 1.0).abs() <= 1e-12);
            let from_bary = x[0] * l[0] + x[1] * l[1] + x[2] * l[2];
            prop_assert!((from_bary - c.point).norm() <= 1e-15);
            prop_assert!(((p - c.point).norm() - c.distance).abs() <= 1e-15);
            match c.feature {
                Feature::Face => prop_assert!(l.iter().all(|&v| v > 0.0)),
                Feature::Edge(k) => prop_assert!(l[(k as usize + 2) % 3] == 0.0),
                Feature::Vertex(k) => prop_assert!(l[k as usize] == 1.0),
            }
            let n = 24;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let u = i as f64 / n as f64;
                    let v = j as f64 / n as f64;
                    let q = x[0] * (1.0 - u - v) + x[1] * u + x[2] * v;
                    prop_assert!(c.distance <= (p - q).norm() + 1e-15,
                        "sample {q:?} is closer than {:?}", c.point);
                }
            }
        }

        #[test]
        fn contact_normal_points_to_the_centre_and_overlap_is_consistent(
            x in triangle(0.01, 0.02, 0.02),
            p in vector(0.03),
            r in 0.001..0.05f64,
        ) {
            if let Some(c) = sphere_triangle(&p, r, &x).unwrap() {
                prop_assert!((c.overlap - (r - c.distance)).abs() <= 1e-16);
                prop_assert!(c.overlap > 0.0);
                prop_assert!((c.normal.norm() - 1.0).abs() <= 1e-12);
                prop_assert!((c.point + c.normal * c.distance - p).norm() <= 1e-14);
            } else {
                let d = closest_point_on_triangle(&p, &x).unwrap().distance;
                prop_assert!(d >= r);
            }
        }
    }
}
