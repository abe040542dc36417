//! Small shared triangle geometry (normal, area, degeneracy check).

use nalgebra::Vector3;

use crate::error::{check_finite_vec, CouplingError};

/// Relative degeneracy threshold: a triangle whose doubled area is at most this
/// times its longest edge squared is rejected (the sine of its smallest angle is
/// then of order 1e-12, and barycentric coordinates would carry no digits).
pub const DEGENERACY_TOLERANCE: f64 = 1e-12;

/// A validated triangle: unit right-hand normal `(x1-x0) x (x2-x0)`, doubled
/// area and longest edge.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangleFrame {
    /// Unit normal by the right-hand rule on the node order.
    pub normal: Vector3<f64>,
    /// Twice the area, m².
    pub doubled_area: f64,
    /// Longest edge, m.
    pub longest_edge: f64,
}

impl TriangleFrame {
    /// Validates the nodes (finite, non-degenerate) and builds the frame.
    pub fn new(x: &[Vector3<f64>; 3]) -> Result<Self, CouplingError> {
        check_finite_vec("triangle node 0", &x[0])?;
        check_finite_vec("triangle node 1", &x[1])?;
        check_finite_vec("triangle node 2", &x[2])?;
        let cross = (x[1] - x[0]).cross(&(x[2] - x[0]));
        let doubled_area = cross.norm();
        let longest_edge = (x[1] - x[0])
            .norm()
            .max((x[2] - x[1]).norm())
            .max((x[0] - x[2]).norm());
        // The NaN test catches overflow of huge coordinates.
        if doubled_area.is_nan()
            || doubled_area <= DEGENERACY_TOLERANCE * longest_edge * longest_edge
        {
            return Err(CouplingError::DegenerateTriangle {
                doubled_area,
                longest_edge,
                tolerance: DEGENERACY_TOLERANCE,
            });
        }
        Ok(Self {
            normal: cross / doubled_area,
            doubled_area,
            longest_edge,
        })
    }

    /// Barycentric coordinates of the projection of `p` on the triangle's plane,
    /// normalised to sum to one. Each is the signed sub-area opposite the node,
    /// which does not depend on the distance of `p` from the plane.
    pub fn barycentric(&self, x: &[Vector3<f64>; 3], p: &Vector3<f64>) -> [f64; 3] {
        let r = [x[0] - p, x[1] - p, x[2] - p];
        let mut l = [
            self.normal.dot(&r[1].cross(&r[2])),
            self.normal.dot(&r[2].cross(&r[0])),
            self.normal.dot(&r[0].cross(&r[1])),
        ];
        let sum = l[0] + l[1] + l[2];
        for li in &mut l {
            *li /= sum;
        }
        l
    }
}

/// Σ λ_i v_i.
pub(crate) fn combine(l: &[f64; 3], v: &[Vector3<f64>; 3]) -> Vector3<f64> {
    v[0] * l[0] + v[1] * l[1] + v[2] * l[2]
}
