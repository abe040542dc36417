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

/// Relative margin of [`ReachTest`]: a triangle is only declared out
/// of reach when a lower bound on its distance exceeds the reach by this much,
/// far above the round-off of both the bound and the exact closest-point
/// computation (analysis on [`ReachTest`]).
const FAR_MARGIN: f64 = 1e-6;

/// Whether triangles are certainly farther than `reach` (m) from the point `c`
/// (m), from a lower bound on the distance that needs no square root or
/// division: the distance from `c` to a triangle's plane, and to the half-plane
/// inside each of its edges. Built once per query point;
/// [`surely_farther`](Self::surely_farther) is then asked per triangle, and
/// `false` means "not sure" (the caller does the exact closest-point
/// computation), never "closer".
///
/// Why: the broad phase hands the narrow phase every triangle within
/// `radius + skin`, many per grain for one contact each, and
/// [`TriangleFrame::new`] plus the exact closest point are the costly part of a
/// candidate, most of it spent on
/// triangles next to the one touched: their plane is within the radius (the
/// membrane is nearly flat at the grain scale) but the centre projects outside
/// one of their edges by more than the contact circle. This bound rejects those
/// for a fraction of that cost, less again with the triangle's part shared
/// ([`TriangleBound`]), and most candidates never reach the exact computation
/// (instruction counts and rejection rate on the `coupled_step` bench scene:
/// docs/performance.md, "Grain–membrane detection (2026-12-17)").
/// It is not used in the broad
/// phase's rebuild: there, most triangles that pass the bounding-sphere and plane
/// tests are within `radius + skin`, and the bound cost more than it saved.
///
/// Exactness (results must not change by a bit): a triangle is declared far
/// only when the bound exceeds `reach` by the relative margin `FAR_MARGIN`
/// (1e-6), and only for a finite, well-shaped triangle (twice its area at least
/// 1e-2 times its longest edge squared, so its computed normal has a relative
/// error of order 1e-13), no farther than 1e3 `reach` from `c`, with `c`'s
/// coordinates below 1e6 `reach`. Then the bound's round-off is below 1e-9
/// `reach` (differences of nearby points are correctly rounded, so it does not
/// grow with the coordinates), and so is that of the exact path's distance
/// (which does grow with the coordinates, hence their limit): a triangle declared
/// far is one whose exact computation reports no overlap and no list membership.
/// Such a triangle also passes [`TriangleFrame::new`]'s checks, so skipping it
/// cannot hide an error. Anything else takes the exact path.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReachTest {
    c: Vector3<f64>,
    /// (reach (1 + margin))², m².
    r2: f64,
    /// (1e3 reach)², m²: beyond, the bound's round-off is not analysed.
    d2_max: f64,
    /// False for a query point with huge (or non-finite) coordinates.
    enabled: bool,
}

impl ReachTest {
    /// The test for query point `c` and distance `reach` (m).
    pub fn new(c: &Vector3<f64>, reach: f64) -> Self {
        let r = reach * (1.0 + FAR_MARGIN);
        let d_max = 1e3 * reach;
        Self {
            c: *c,
            r2: r * r,
            d2_max: d_max * d_max,
            // `<=` is false for NaN: never enabled then.
            enabled: c.amax() <= 1e6 * reach,
        }
    }

    /// Whether triangle `x` (m) is certainly farther than the reach (see the
    /// type's docs).
    pub fn surely_farther(&self, x: &[Vector3<f64>; 3]) -> bool {
        self.surely_farther_than_bound(&TriangleBound::new(x))
    }

    /// [`surely_farther`](Self::surely_farther) with the triangle's part
    /// precomputed (same arithmetic, same answer).
    pub fn surely_farther_than_bound(&self, t: &TriangleBound) -> bool {
        let d0 = self.c - t.x[0];
        // `!(a <= b)` is also true for NaN: not sure.
        if !(t.usable && self.enabled && d0.norm_squared() <= self.d2_max) {
            return false;
        }
        // Squared distances scaled by |nt|²: plane distance² = h² / n2.
        let k = self.r2 * t.n2;
        let h = d0.dot(&t.nt);
        let h2 = h * h;
        if h2 > k {
            return true;
        }
        let d = [d0, self.c - t.x[1], self.c - t.x[2]];
        for i in 0..3 {
            // s > 0 when c projects outside edge i, and then the distance² is
            // at least h² / n2 + s² / (|e_i|² n2).
            let s = d[i].dot(&t.out[i]);
            if s > 0.0 && h2 * t.l[i] + s * s > k * t.l[i] {
                return true;
            }
        }
        false
    }
}

/// The triangle's part of [`ReachTest`]: it does not depend on the query point,
/// so the narrow phase computes it once per triangle and step and shares it
/// between the grains that list the triangle (several each on the bench scene).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangleBound {
    x: [Vector3<f64>; 3],
    /// Right-hand normal (x1 − x0) × (x2 − x0), not normalised, m².
    nt: Vector3<f64>,
    /// |nt|², m⁴.
    n2: f64,
    /// e_i × nt with e_i = x_(i+1) − x_i: points out of the triangle across
    /// edge i, with length |e_i| |nt|, m³.
    out: [Vector3<f64>; 3],
    /// |e_i|², m².
    l: [f64; 3],
    /// Finite and well-shaped (see [`ReachTest`]); if not, never declared far.
    usable: bool,
}

impl TriangleBound {
    /// The bound's data for triangle `x` (m).
    pub fn new(x: &[Vector3<f64>; 3]) -> Self {
        let e = [x[1] - x[0], x[2] - x[1], x[0] - x[2]];
        let l = [
            e[0].norm_squared(),
            e[1].norm_squared(),
            e[2].norm_squared(),
        ];
        let l_max = l[0].max(l[1]).max(l[2]);
        // (x1 - x0) x (x2 - x0) = e2 x e0.
        let nt = e[2].cross(&e[0]);
        let n2 = nt.norm_squared();
        Self {
            x: *x,
            nt,
            n2,
            out: [e[0].cross(&nt), e[1].cross(&nt), e[2].cross(&nt)],
            l,
            // `>=` is false for NaN.
            usable: n2.is_finite() && l_max.is_finite() && n2 >= 1e-4 * l_max * l_max,
        }
    }

    /// The data of triangle `ids` of the mesh `nodes` (m); never declared far if
    /// a node index is out of range (the caller reports that error).
    pub fn from_mesh(nodes: &[Vector3<f64>], ids: &[u32; 3]) -> Self {
        match (
            nodes.get(ids[0] as usize),
            nodes.get(ids[1] as usize),
            nodes.get(ids[2] as usize),
        ) {
            (Some(a), Some(b), Some(c)) => Self::new(&[*a, *b, *c]),
            _ => Self {
                x: [Vector3::zeros(); 3],
                nt: Vector3::zeros(),
                n2: 0.0,
                out: [Vector3::zeros(); 3],
                l: [0.0; 3],
                usable: false,
            },
        }
    }
}

/// Σ λ_i v_i.
pub(crate) fn combine(l: &[f64; 3], v: &[Vector3<f64>; 3]) -> Vector3<f64> {
    v[0] * l[0] + v[1] * l[1] + v[2] * l[2]
}

/// Checks that every triangle's nodes exist and every node is finite.
///
/// # Errors
/// [`CouplingError::NodeIndexOutOfRange`], [`CouplingError::NonFinite`].
pub fn validate_mesh(nodes: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Result<(), CouplingError> {
    for v in nodes {
        check_finite_vec("mesh node", v)?;
    }
    for (t, tri) in triangles.iter().enumerate() {
        for &node in tri {
            if node as usize >= nodes.len() {
                return Err(CouplingError::NodeIndexOutOfRange {
                    triangle: t,
                    node,
                    node_count: nodes.len(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere_triangle::closest_point_on_triangle;
    use crate::strategies::{triangle, vector};
    use proptest::prelude::*;

    fn surely_farther_than(c: &Vector3<f64>, x: &[Vector3<f64>; 3], reach: f64) -> bool {
        ReachTest::new(c, reach).surely_farther(x)
    }

    #[test]
    fn far_bound_rejects_face_and_edge_regions_beyond_the_reach() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        // Above the face at 1.01: the plane bound is exact there.
        assert!(surely_farther_than(&Vector3::new(0.2, 0.2, 1.01), &x, 1.0));
        assert!(!surely_farther_than(&Vector3::new(0.2, 0.2, 0.99), &x, 1.0));
        // Just beyond the margin is still "not sure".
        assert!(!surely_farther_than(
            &Vector3::new(0.2, 0.2, 1.0 + 1e-7),
            &x,
            1.0
        ));
        // In the region of edge 0 (the x axis): 0.6 below in y, 0.8 up in z.
        let c = Vector3::new(0.5, -0.6, 0.8);
        assert!(surely_farther_than(&c, &x, 0.99));
        assert!(!surely_farther_than(&c, &x, 1.01));
        // Beyond the hypotenuse, in its plane.
        assert!(surely_farther_than(&Vector3::new(1.0, 1.0, 0.0), &x, 0.7));
        assert!(!surely_farther_than(&Vector3::new(1.0, 1.0, 0.0), &x, 0.71));
        // Degenerate, non-finite or far: never declared far.
        let sliver = [x[0], x[1], Vector3::new(0.5, 1e-3, 0.0)];
        assert!(!surely_farther_than(
            &Vector3::new(0.5, 0.0, 5.0),
            &sliver,
            1.0
        ));
        let bad = [x[0], x[1], Vector3::new(f64::NAN, 0.0, 0.0)];
        assert!(!surely_farther_than(
            &Vector3::new(0.2, 0.2, 5.0),
            &bad,
            1.0
        ));
        assert!(!surely_farther_than(&Vector3::new(0.2, 0.2, 2e3), &x, 1.0));
        // A query point at huge coordinates (1e7 reach) is not tested either.
        let far_x = x.map(|v| v + Vector3::new(1e7, 0.0, 0.0));
        assert!(!surely_farther_than(
            &Vector3::new(1e7 + 0.2, 0.2, 5.0),
            &far_x,
            1.0
        ));
        assert!(surely_farther_than(
            &Vector3::new(1e5 + 0.2, 0.2, 5.0),
            &x.map(|v| v + Vector3::new(1e5, 0.0, 0.0)),
            1.0
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        /// Declared far implies the exact closest point is beyond the reach (by
        /// the margin).
        #[test]
        fn declared_far_is_farther_than_the_reach(
            x in triangle(0.01, 0.02, 0.02),
            p in vector(0.03),
            reach in 0.001..0.03f64,
        ) {
            let exact = closest_point_on_triangle(&p, &x).unwrap().distance;
            if surely_farther_than(&p, &x, reach) {
                prop_assert!(exact > reach * (1.0 + 0.5 * FAR_MARGIN), "{exact} {reach}");
            }
        }
    }
}
