//! Geometry on plain data: triangle areas and normals, node normals, closing caps, the
//! divergence-theorem volume (Eq. 8) and the follower pressure load.
//!
//! All functions take node positions `&[Vector3<f64>]` \[m\] and triangles `&[[usize; 3]]`
//! that have been validated (e.g. by [`crate::Mesh::new`]); indices are not re-checked.

use std::collections::HashSet;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{MembraneError, Result};

/// Area \[m^2\], unit normal and centroid \[m\] of one triangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangleGeometry {
    /// Area \[m^2\].
    pub area: f64,
    /// Unit normal `(x_b - x_a) x (x_c - x_a) / |.|` (outward for the cylinder generator).
    pub normal: Vector3<f64>,
    /// Centroid \[m\].
    pub centroid: Vector3<f64>,
}

/// Area, normal and centroid of every triangle.
pub fn triangle_geometry(
    positions: &[Vector3<f64>],
    triangles: &[[usize; 3]],
) -> Vec<TriangleGeometry> {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i]);
            let n = (b - a).cross(&(c - a));
            let twice = n.norm();
            TriangleGeometry {
                area: 0.5 * twice,
                normal: if twice > 0.0 { n / twice } else { n },
                centroid: (a + b + c) / 3.0,
            }
        })
        .collect()
}

/// Unit node normals: area-weighted mean of the normals of the incident triangles
/// (zero vector for a node whose incident normals cancel).
pub fn node_normals(positions: &[Vector3<f64>], triangles: &[[usize; 3]]) -> Vec<Vector3<f64>> {
    let mut acc = vec![Vector3::zeros(); positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i]);
        let n = (b - a).cross(&(c - a));
        for &i in t {
            acc[i] += n;
        }
    }
    for n in &mut acc {
        let l = n.norm();
        if l > 0.0 {
            *n /= l;
        }
    }
    acc
}

/// Planar-fan caps closing boundary loops of a mesh (e.g. the two platen faces).
///
/// Each loop is closed by a fan of triangles `(b, a, c)` for every loop edge `a -> b`, with
/// `c` the mean of the loop's nodes. Because the fan reverses each boundary edge, cap and
/// membrane form a consistently oriented closed surface, so the cap normal is outward when
/// the membrane's is. For a planar ring (nodes clamped to a platen) the fan is exactly the
/// planar polygon. The cap has no stiffness and no nodes of its own: its centre follows the
/// ring.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ClosingCaps {
    loops: Vec<Vec<usize>>,
}

impl ClosingCaps {
    /// No caps (volume of the open surface, pressure on membrane triangles only).
    pub fn none() -> Self {
        Self::default()
    }

    /// Validates the loops against the mesh connectivity: every loop has >= 3 distinct
    /// nodes and each consecutive pair `a -> b` (cyclically) is a boundary edge traversed
    /// `a -> b` by a triangle. Errors: [`MembraneError::InvalidCap`] naming loop and position.
    pub fn new(triangles: &[[usize; 3]], loops: Vec<Vec<usize>>) -> Result<Self> {
        let mut directed: HashSet<(usize, usize)> = HashSet::with_capacity(3 * triangles.len());
        for t in triangles {
            for k in 0..3 {
                directed.insert((t[k], t[(k + 1) % 3]));
            }
        }
        for (ci, lp) in loops.iter().enumerate() {
            if lp.len() < 3 {
                return Err(MembraneError::InvalidCap {
                    cap: ci,
                    position: 0,
                    reason: "a loop needs at least 3 nodes",
                });
            }
            let mut seen = HashSet::with_capacity(lp.len());
            for (k, &a) in lp.iter().enumerate() {
                if !seen.insert(a) {
                    return Err(MembraneError::InvalidCap {
                        cap: ci,
                        position: k,
                        reason: "node repeated in the loop",
                    });
                }
                let b = lp[(k + 1) % lp.len()];
                if directed.contains(&(b, a)) {
                    return Err(MembraneError::InvalidCap {
                        cap: ci,
                        position: k,
                        reason:
                            "edge is interior or the loop runs against the triangles (reverse it)",
                    });
                }
                if !directed.contains(&(a, b)) {
                    return Err(MembraneError::InvalidCap {
                        cap: ci,
                        position: k,
                        reason: "consecutive nodes are not a mesh edge",
                    });
                }
            }
        }
        Ok(Self { loops })
    }

    /// The validated loops.
    pub fn loops(&self) -> &[Vec<usize>] {
        &self.loops
    }

    /// True when there is no cap.
    pub fn is_empty(&self) -> bool {
        self.loops.is_empty()
    }
}

fn loop_centre(positions: &[Vector3<f64>], lp: &[usize]) -> Vector3<f64> {
    lp.iter().map(|&i| positions[i]).sum::<Vector3<f64>>() / lp.len() as f64
}

/// Enclosed volume \[m^3\] by the divergence theorem (Eq. 8):
/// `V = 1/3 sum_c n_c . x_c A_c` over the triangles and the cap fans, evaluated as the
/// equivalent sum of signed tetrahedra `x_a . (x_b x x_c) / 6` (the same number, fewer
/// operations). Positive for outward normals. For a closed surface (or a surface closed
/// by caps) it is exact and independent of the origin; for an open surface it depends on
/// the origin, as Eq. 8 does.
///
/// $$ V = \frac{1}{3} \sum_{c \in S} \mathbf{n_c} \cdot \mathbf{x_c} A_c =
/// \frac{1}{6} \sum_{c \in S} \mathbf{x_i} \cdot \left( \mathbf{x_j} \times \mathbf{x_k} \right)
/// \tag{8} $$
///
/// with `n_c`, `A_c` and `x_c` the outward unit normal, area and centroid of triangle
/// `c` and `(i, j, k)` its nodes in order, over the membrane's triangles and the caps'
/// fans (each fan closes a ring with triangles from the ring's mean node position).
pub fn enclosed_volume(
    positions: &[Vector3<f64>],
    triangles: &[[usize; 3]],
    caps: &ClosingCaps,
) -> f64 {
    let mut v = 0.0;
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i]);
        v += a.dot(&b.cross(&c));
    }
    for lp in &caps.loops {
        let c = loop_centre(positions, lp);
        for k in 0..lp.len() {
            let a = positions[lp[k]];
            let b = positions[lp[(k + 1) % lp.len()]];
            v += b.dot(&a.cross(&c));
        }
    }
    v / 6.0
}

/// Adds the follower pressure on the cap fans to `forces` \[N\]: each fan triangle
/// `(b, a, c)` gives `-p A n / 3` to each of its corners, and the share of the centre `c`
/// goes in equal parts to the loop nodes (the centre is their mean, so this is the exact
/// virtual work of the cap pressure). Sign: `p > 0` pushes against the outward normal.
pub fn add_cap_pressure_forces(
    positions: &[Vector3<f64>],
    caps: &ClosingCaps,
    pressure: f64,
    forces: &mut [Vector3<f64>],
) {
    for lp in &caps.loops {
        let c = loop_centre(positions, lp);
        let n = lp.len();
        let mut centre_force = Vector3::zeros();
        for k in 0..n {
            let (ia, ib) = (lp[k], lp[(k + 1) % n]);
            let (a, b) = (positions[ia], positions[ib]);
            // -p (A n) / 3 with A n = (a - b) x (c - b) / 2
            let f = (a - b).cross(&(c - b)) * (-pressure / 6.0);
            forces[ia] += f;
            forces[ib] += f;
            centre_force += f;
        }
        let share = centre_force / n as f64;
        for &i in lp {
            forces[i] += share;
        }
    }
}
