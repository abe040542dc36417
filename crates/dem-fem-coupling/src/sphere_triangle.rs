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
    if !(overlap > 0.0) {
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
