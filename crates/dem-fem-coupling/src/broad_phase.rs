//! Broad phase between spheres and the triangles of a deforming mesh: a uniform
//! grid (cell lists) with a Verlet skin.
//!
//! # Method
//!
//! At a build, each triangle's axis-aligned bounding box is binned into the
//! cells of a uniform grid covering all triangles; each sphere scans the cells
//! its box of half-side `radius + skin` overlaps and keeps the triangles whose
//! exact distance from its centre is at most `radius + skin`. The result is a
//! per-sphere candidate list (compressed rows, triangle ids ascending).
//!
//! The list stays valid until a sphere centre or a mesh node has moved more than
//! `skin / 2` since the build: a triangle point is a convex combination of its
//! nodes, so it has moved at most the largest node displacement, and a pair
//! that was farther than `radius + skin` cannot come within `radius` before the
//! two displacements add up to `skin`. [`GridBroadPhase::update`] checks the
//! displacements (an exact maximum, independent of thread count) and rebuilds
//! when needed. A rebuild costs one binning pass plus one parallel query per
//! sphere; the grid is not refitted in place because re-binning is as cheap as
//! refitting would be.
//!
//! Skin trade-off: a larger skin means fewer rebuilds but longer candidate lists
//! (more narrow-phase tests per step). The grid cell size defaults to the larger
//! of the largest query box (2 (r_max + skin)) and the mean triangle box extent,
//! enlarged if needed so the grid has at most 4 cells per triangle (plus 64).
//!
//! Why a grid rather than a refitted BVH: a rebuild happens only every ~0.5 mm of travel
//! with a 1 mm skin, so what a BVH refit saves per rebuild is small against the work of
//! every step, and the grid has no dependency and a fixed visiting order (figures in the
//! workspace's `docs/performance.md`, "Grain–membrane broad phase: grid against BVH"; the bench
//! `broad_phase` keeps the BVH variant for re-evaluation).
//!
//! Determinism: binning is a counting sort in triangle order, each sphere's query
//! is independent, lists are sorted; the result is the same for any number of
//! rayon threads.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite_vec, CouplingError};
use crate::geometry::validate_mesh;
use crate::geometry::TriangleFrame;
use crate::sphere_triangle::{check_radius, closest_point_canonical};

/// Broad-phase parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BroadPhaseConfig {
    /// Verlet skin, m (> 0): pairs within `radius + skin` are listed, and the list
    /// is rebuilt when a sphere or node has moved more than `skin / 2`.
    pub skin: f64,
    /// Grid cell edge, m (> 0); `None` chooses it from the scene (module docs).
    pub cell_size: Option<f64>,
}

impl Default for BroadPhaseConfig {
    /// Skin 1 mm (a tenth to a half of the grain radii of the paper's samples),
    /// automatic cell size.
    fn default() -> Self {
        Self {
            skin: 1e-3,
            cell_size: None,
        }
    }
}

/// Sphere–triangle candidate lists on a uniform grid with a Verlet skin.
///
/// Serde: the whole state (lists, positions at the last build, build count), so a
/// deserialised broad phase rebuilds at the same steps as the saved one would have.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct GridBroadPhase {
    config: BroadPhaseConfig,
    ref_centres: Vec<Vector3<f64>>,
    ref_radii: Vec<f64>,
    ref_nodes: Vec<Vector3<f64>>,
    ref_triangles: Vec<[u32; 3]>,
    start: Vec<u32>,
    list: Vec<u32>,
    builds: u64,
    cell_size: f64,
}

impl GridBroadPhase {
    /// A broad phase with no lists yet (the first [`update`](Self::update) builds).
    ///
    /// # Errors
    /// [`CouplingError::InvalidConfig`] for a skin or cell size that is not
    /// finite and > 0.
    pub fn new(config: BroadPhaseConfig) -> Result<Self, CouplingError> {
        if !(config.skin.is_finite() && config.skin > 0.0) {
            return Err(CouplingError::InvalidConfig {
                name: "BroadPhaseConfig::skin",
                value: config.skin,
                reason: "must be finite and > 0 m",
            });
        }
        if let Some(h) = config.cell_size {
            if !(h.is_finite() && h > 0.0) {
                return Err(CouplingError::InvalidConfig {
                    name: "BroadPhaseConfig::cell_size",
                    value: h,
                    reason: "must be finite and > 0 m",
                });
            }
        }
        Ok(Self {
            config,
            start: vec![0],
            ..Default::default()
        })
    }

    /// The configuration.
    pub fn config(&self) -> &BroadPhaseConfig {
        &self.config
    }

    /// Number of spheres in the current lists.
    pub fn sphere_count(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Number of mesh nodes at the last build.
    pub fn node_count(&self) -> usize {
        self.ref_nodes.len()
    }

    /// Total number of listed sphere–triangle pairs.
    pub fn pair_count(&self) -> usize {
        self.list.len()
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Cell size used at the last build, m.
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Candidate triangles of sphere `sphere` (ascending ids): every triangle
    /// within `radius + skin` at the last build, hence every triangle the sphere
    /// can overlap until the next rebuild. Empty for an unknown sphere index.
    pub fn candidates(&self, sphere: usize) -> &[u32] {
        if sphere + 1 >= self.start.len() {
            return &[];
        }
        &self.list[self.start[sphere] as usize..self.start[sphere + 1] as usize]
    }

    /// Largest displacement, m, of a sphere centre and of a node since the last
    /// build; `None` if the counts changed (a rebuild is required).
    pub fn displacement_since_build(
        &self,
        centres: &[Vector3<f64>],
        nodes: &[Vector3<f64>],
    ) -> Option<(f64, f64)> {
        if centres.len() != self.ref_centres.len() || nodes.len() != self.ref_nodes.len() {
            return None;
        }
        Some((
            max_distance(centres, &self.ref_centres),
            max_distance(nodes, &self.ref_nodes),
        ))
    }

    /// Rebuilds the lists if any sphere or node moved more than `skin / 2` since
    /// the last build, or the radii or the connectivity changed. Returns whether
    /// it rebuilt. Units: m.
    ///
    /// # Errors
    /// As [`rebuild`](Self::rebuild).
    pub fn update(
        &mut self,
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        triangles: &[[u32; 3]],
    ) -> Result<bool, CouplingError> {
        let half = 0.5 * self.config.skin;
        let fresh = self.builds > 0
            && radii == self.ref_radii.as_slice()
            && triangles == self.ref_triangles.as_slice()
            && self
                .displacement_since_build(centres, nodes)
                // `<=` is false for NaN, which then goes to rebuild's checks.
                .is_some_and(|(ds, dn)| ds <= half && dn <= half);
        if fresh {
            return Ok(false);
        }
        self.rebuild(centres, radii, nodes, triangles)?;
        Ok(true)
    }

    /// Unconditional rebuild. Units: m.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] (radii vs centres),
    /// [`CouplingError::InvalidRadius`], [`CouplingError::NonFinite`],
    /// [`CouplingError::NodeIndexOutOfRange`].
    pub fn rebuild(
        &mut self,
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        triangles: &[[u32; 3]],
    ) -> Result<(), CouplingError> {
        if radii.len() != centres.len() {
            return Err(CouplingError::LengthMismatch {
                what: "sphere radii",
                expected: centres.len(),
                got: radii.len(),
            });
        }
        for (i, (c, &r)) in centres.iter().zip(radii).enumerate() {
            check_radius(i, r)?;
            check_finite_vec("sphere centre", c)?;
        }
        validate_mesh(nodes, triangles)?;
        let skin = self.config.skin;

        let tri_x: Vec<[Vector3<f64>; 3]> = triangles
            .iter()
            .map(|t| {
                [
                    nodes[t[0] as usize],
                    nodes[t[1] as usize],
                    nodes[t[2] as usize],
                ]
            })
            .collect();
        let boxes: Vec<(Vector3<f64>, Vector3<f64>)> = tri_x
            .iter()
            .map(|x| (x[0].inf(&x[1]).inf(&x[2]), x[0].sup(&x[1]).sup(&x[2])))
            .collect();
        let per_sphere: Vec<Vec<u32>> = if triangles.is_empty() || centres.is_empty() {
            vec![Vec::new(); centres.len()]
        } else {
            // Per triangle: bounding sphere about the centroid and the frame,
            // so most box-overlapping pairs are rejected by two cheap tests
            // before the exact distance.
            let shapes: Vec<TriangleShape> = tri_x.par_iter().map(TriangleShape::new).collect();
            let grid = Grid::build(boxes, radii, skin, self.config.cell_size);
            self.cell_size = grid.h;
            centres
                .par_iter()
                .zip(radii.par_iter())
                .map(|(c, &r)| {
                    let reach = r + skin;
                    grid.query(c, reach, |t| {
                        let sh = &shapes[t as usize];
                        let d = c - sh.centroid;
                        let outer = reach + sh.bound;
                        if d.norm_squared() > outer * outer {
                            return false;
                        }
                        match &sh.frame {
                            Some(f) => {
                                if f.normal.dot(&d).abs() > reach {
                                    return false;
                                }
                                let x = &tri_x[t as usize];
                                closest_point_canonical(c, x, f, triangles[t as usize]).distance
                                    <= reach
                            }
                            // A degenerate triangle cannot be measured exactly;
                            // it stays a candidate and the narrow phase reports it.
                            None => true,
                        }
                    })
                })
                .collect()
        };
        self.start.clear();
        self.start.push(0);
        self.list.clear();
        for v in &per_sphere {
            self.list.extend_from_slice(v);
            self.start.push(self.list.len() as u32);
        }
        self.ref_centres = centres.to_vec();
        self.ref_radii = radii.to_vec();
        self.ref_nodes = nodes.to_vec();
        self.ref_triangles = triangles.to_vec();
        self.builds += 1;
        Ok(())
    }
}

struct TriangleShape {
    centroid: Vector3<f64>,
    /// Largest node distance from the centroid (with a relative margin for
    /// round-off), m.
    bound: f64,
    frame: Option<TriangleFrame>,
}

impl TriangleShape {
    fn new(x: &[Vector3<f64>; 3]) -> Self {
        let centroid = (x[0] + x[1] + x[2]) / 3.0;
        let bound = x.iter().map(|v| (v - centroid).norm()).fold(0.0, f64::max) * (1.0 + 1e-12);
        Self {
            centroid,
            bound,
            frame: TriangleFrame::new(x).ok(),
        }
    }
}

/// Largest |a_i − b_i| (NaN if any is NaN). The maximum is taken over squared
/// distances and rooted once: the square root is correctly rounded and
/// monotonic, so this is bitwise the maximum of the distances, without a root
/// per sphere and node at every step.
fn max_distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.par_iter()
        .zip(b.par_iter())
        .map(|(x, y)| (x - y).norm_squared())
        .reduce(|| 0.0, |p, q| if q > p || q.is_nan() { q } else { p })
        .sqrt()
}

struct Grid {
    origin: Vector3<f64>,
    h: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    /// Lowest cell index per axis covered by each triangle's box.
    first_cell: Vec<[usize; 3]>,
    boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// Per cell, the bounding box of its triangles' boxes clipped to the cell:
    /// a query that misses it skips the cell's list (most grains are far from
    /// the membrane, in cells that its triangles only graze).
    content: Vec<(Vector3<f64>, Vector3<f64>)>,
}

impl Grid {
    fn build(
        boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
        radii: &[f64],
        skin: f64,
        cell_size: Option<f64>,
    ) -> Self {
        let mut lo = boxes[0].0;
        let mut hi = boxes[0].1;
        let mut extent_sum = 0.0;
        for (a, b) in &boxes {
            lo = lo.inf(a);
            hi = hi.sup(b);
            extent_sum += (b - a).max();
        }
        let r_max = radii.iter().fold(0.0f64, |m, &r| m.max(r));
        let span = hi - lo;
        let mut h = cell_size
            .unwrap_or_else(|| (2.0 * (r_max + skin)).max(extent_sum / boxes.len() as f64));
        let max_cells = 4 * boxes.len() + 64;
        let count = |h: f64| -> [usize; 3] {
            [0, 1, 2].map(|k| ((span[k] / h).floor() as usize).saturating_add(1))
        };
        loop {
            let d = count(h);
            let cells = d[0].saturating_mul(d[1]).saturating_mul(d[2]);
            if cells <= max_cells {
                break;
            }
            h *= (cells as f64 / max_cells as f64).cbrt().max(1.01);
        }
        let dims = count(h);
        let ncell = dims[0] * dims[1] * dims[2];
        let cell_range = |a: &Vector3<f64>, b: &Vector3<f64>| -> [(usize, usize); 3] {
            [0, 1, 2].map(|k| {
                let i0 = ((a[k] - lo[k]) / h).floor().max(0.0) as usize;
                let i1 = ((b[k] - lo[k]) / h).floor().max(0.0) as usize;
                (i0.min(dims[k] - 1), i1.min(dims[k] - 1))
            })
        };
        let mut counts = vec![0u32; ncell + 1];
        let mut ranges = Vec::with_capacity(boxes.len());
        for (a, b) in &boxes {
            let r = cell_range(a, b);
            for i in r[0].0..=r[0].1 {
                for j in r[1].0..=r[1].1 {
                    for k in r[2].0..=r[2].1 {
                        counts[(i * dims[1] + j) * dims[2] + k + 1] += 1;
                    }
                }
            }
            ranges.push(r);
        }
        for c in 1..=ncell {
            counts[c] += counts[c - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[ncell] as usize];
        let empty = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        let mut content = vec![empty; ncell];
        // Cell bounds, widened by a margin far above the round-off of the index
        // computation, and open at the domain faces (where indices are clamped).
        let margin = 1e-6 * h;
        let bound = |k: usize, i: usize| -> (f64, f64) {
            let a = if i == 0 {
                f64::NEG_INFINITY
            } else {
                lo[k] + i as f64 * h - margin
            };
            let b = if i + 1 == dims[k] {
                f64::INFINITY
            } else {
                lo[k] + (i + 1) as f64 * h + margin
            };
            (a, b)
        };
        for (t, r) in ranges.iter().enumerate() {
            let (bl, bh) = &boxes[t];
            for i in r[0].0..=r[0].1 {
                let bx = bound(0, i);
                for j in r[1].0..=r[1].1 {
                    let by = bound(1, j);
                    for k in r[2].0..=r[2].1 {
                        let bz = bound(2, k);
                        let c = (i * dims[1] + j) * dims[2] + k;
                        items[fill[c] as usize] = t as u32;
                        fill[c] += 1;
                        let clip_lo = Vector3::new(bl.x.max(bx.0), bl.y.max(by.0), bl.z.max(bz.0));
                        let clip_hi = Vector3::new(bh.x.min(bx.1), bh.y.min(by.1), bh.z.min(bz.1));
                        content[c].0 = content[c].0.inf(&clip_lo);
                        content[c].1 = content[c].1.sup(&clip_hi);
                    }
                }
            }
        }
        Self {
            origin: lo,
            h,
            dims,
            start: counts,
            items,
            first_cell: ranges.iter().map(|r| [r[0].0, r[1].0, r[2].0]).collect(),
            boxes,
            content,
        }
    }

    /// Triangles whose boxes overlap the box `c ± reach` and pass `keep`, in
    /// ascending id order. A triangle listed in several scanned cells is visited
    /// only in the first cell (per axis) that both its box and the query box
    /// cover, so no de-duplication pass is needed.
    fn query(&self, c: &Vector3<f64>, reach: f64, mut keep: impl FnMut(u32) -> bool) -> Vec<u32> {
        let mut r = [(0usize, 0usize); 3];
        for k in 0..3 {
            let a = ((c[k] - reach - self.origin[k]) / self.h).floor();
            let b = ((c[k] + reach - self.origin[k]) / self.h).floor();
            if b < 0.0 || a > (self.dims[k] - 1) as f64 {
                return Vec::new();
            }
            r[k] = (a.max(0.0) as usize, (b as usize).min(self.dims[k] - 1));
        }
        let lo = c - Vector3::repeat(reach);
        let hi = c + Vector3::repeat(reach);
        let mut out = Vec::new();
        for i in r[0].0..=r[0].1 {
            for j in r[1].0..=r[1].1 {
                for k in r[2].0..=r[2].1 {
                    let cell = (i * self.dims[1] + j) * self.dims[2] + k;
                    let (cl, ch) = &self.content[cell];
                    if !(0..3).all(|d| hi[d] >= cl[d] && lo[d] <= ch[d]) {
                        continue;
                    }
                    for &t in &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
                    {
                        let first = self.first_cell[t as usize];
                        if i != first[0].max(r[0].0)
                            || j != first[1].max(r[1].0)
                            || k != first[2].max(r[2].0)
                        {
                            continue;
                        }
                        let (bl, bh) = &self.boxes[t as usize];
                        let overlap = (0..3).all(|d| hi[d] >= bl[d] && lo[d] <= bh[d]);
                        if overlap && keep(t) {
                            out.push(t);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere_triangle::closest_point_on_triangle;
    use crate::strategies::vector;
    use proptest::prelude::*;

    fn brute_force(
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        tris: &[[u32; 3]],
        reach_extra: f64,
    ) -> Vec<Vec<u32>> {
        centres
            .iter()
            .zip(radii)
            .map(|(c, r)| {
                (0..tris.len() as u32)
                    .filter(|&t| {
                        let tri = tris[t as usize];
                        let x = [
                            nodes[tri[0] as usize],
                            nodes[tri[1] as usize],
                            nodes[tri[2] as usize],
                        ];
                        closest_point_on_triangle(c, &x).unwrap().distance <= r + reach_extra
                    })
                    .collect()
            })
            .collect()
    }

    /// A soup of small well-shaped triangles and spheres in a 0.1 m box.
    /// Sphere centres, radii, mesh nodes, triangles.
    type Scene = (
        Vec<Vector3<f64>>,
        Vec<f64>,
        Vec<Vector3<f64>>,
        Vec<[u32; 3]>,
    );

    fn scene() -> impl Strategy<Value = Scene> {
        let tri = (vector(0.05), vector(0.01), vector(0.01), vector(0.01))
            .prop_map(|(o, a, b, c)| [o + a, o + b, o + c])
            .prop_filter("shape", |x| crate::strategies::shape_quality(x) > 0.05);
        (
            proptest::collection::vec(tri, 1..60),
            proptest::collection::vec((vector(0.06), 0.001..0.01f64), 1..60),
        )
            .prop_map(|(tris, spheres)| {
                let mut nodes = Vec::new();
                let mut ids = Vec::new();
                for x in tris {
                    let b = nodes.len() as u32;
                    nodes.extend_from_slice(&x);
                    ids.push([b, b + 1, b + 2]);
                }
                let (c, r) = spheres.into_iter().unzip();
                (c, r, nodes, ids)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn grid_lists_equal_brute_force_pairs_within_radius_plus_skin(
            (c, r, nodes, tris) in scene(),
            skin in 0.0005..0.01f64,
            cell in proptest::option::of(0.002..0.05f64),
        ) {
            let mut bp = GridBroadPhase::new(BroadPhaseConfig { skin, cell_size: cell }).unwrap();
            prop_assert!(bp.update(&c, &r, &nodes, &tris).unwrap());
            let expected = brute_force(&c, &r, &nodes, &tris, skin);
            for i in 0..c.len() {
                prop_assert_eq!(bp.candidates(i), expected[i].as_slice(), "sphere {}", i);
            }
        }

        #[test]
        fn lists_stay_complete_while_displacements_are_below_half_the_skin(
            (c, r, nodes, tris) in scene(),
            moves in proptest::collection::vec(vector(1.0), 240),
        ) {
            let skin = 0.004;
            let mut bp = GridBroadPhase::new(BroadPhaseConfig { skin, cell_size: None }).unwrap();
            bp.update(&c, &r, &nodes, &tris).unwrap();
            // Move every sphere and node by less than skin / 2 (random directions).
            let shift = |v: &Vector3<f64>, k: usize| {
                let d = moves[k % moves.len()];
                v + d.normalize() * (0.499 * skin) * (0.5 + 0.5 * (k as f64).sin().abs())
            };
            let c2: Vec<_> = c.iter().enumerate().map(|(k, v)| shift(v, k)).collect();
            let n2: Vec<_> = nodes.iter().enumerate().map(|(k, v)| shift(v, k + 7)).collect();
            prop_assert!(!bp.update(&c2, &r, &n2, &tris).unwrap(), "no rebuild needed");
            let touching = brute_force(&c2, &r, &n2, &tris, 0.0);
            for i in 0..c2.len() {
                for t in &touching[i] {
                    prop_assert!(bp.candidates(i).contains(t), "sphere {} misses triangle {}", i, t);
                }
            }
        }
    }

    #[test]
    fn rebuilds_when_a_node_or_a_sphere_moves_more_than_half_the_skin() {
        let nodes = vec![Vector3::zeros(), Vector3::x(), Vector3::y()];
        let tris = vec![[0, 1, 2]];
        let c = vec![Vector3::new(0.2, 0.2, 0.5)];
        let r = vec![0.3];
        let mut bp = GridBroadPhase::new(BroadPhaseConfig {
            skin: 0.1,
            cell_size: None,
        })
        .unwrap();
        assert!(bp.update(&c, &r, &nodes, &tris).unwrap());
        assert!(bp.candidates(0).is_empty(), "0.5 > 0.3 + 0.1");
        let mut n2 = nodes.clone();
        n2[0].z = 0.049;
        assert!(!bp.update(&c, &r, &n2, &tris).unwrap());
        n2[0].z = 0.051;
        assert!(bp.update(&c, &r, &n2, &tris).unwrap());
        let c2 = vec![Vector3::new(0.2, 0.2, 0.39)];
        assert!(bp.update(&c2, &r, &n2, &tris).unwrap());
        assert_eq!(bp.candidates(0), &[0]);
        assert_eq!(bp.builds(), 3);
        // Topology or radius change forces a rebuild.
        assert!(bp.update(&c2, &[0.31], &n2, &tris).unwrap());
        assert!(bp.update(&c2, &[0.31], &n2, &[[0, 2, 1]]).unwrap());
    }

    #[test]
    fn lists_are_identical_on_1_and_3_threads() {
        let mut nodes = Vec::new();
        let mut tris = Vec::new();
        // A 40 x 40 wavy sheet and 1000 spheres around it.
        for j in 0..=40 {
            for i in 0..=40 {
                let (x, y) = (i as f64 * 0.005, j as f64 * 0.005);
                nodes.push(Vector3::new(
                    x,
                    y,
                    0.003 * (50.0 * x).sin() * (30.0 * y).cos(),
                ));
            }
        }
        for j in 0..40u32 {
            for i in 0..40u32 {
                let a = j * 41 + i;
                tris.push([a, a + 1, a + 42]);
                tris.push([a, a + 42, a + 41]);
            }
        }
        let c: Vec<_> = (0..1000)
            .map(|k| {
                let k = k as f64;
                Vector3::new(
                    (k * 0.618).fract() * 0.2,
                    (k * 0.414).fract() * 0.2,
                    ((k * 0.732).fract() - 0.5) * 0.02,
                )
            })
            .collect();
        let r: Vec<_> = (0..1000)
            .map(|k| 0.002 + 0.006 * ((k as f64) * 0.377).fract())
            .collect();
        let lists = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
                    bp.update(&c, &r, &nodes, &tris).unwrap();
                    (0..c.len())
                        .map(|i| bp.candidates(i).to_vec())
                        .collect::<Vec<_>>()
                })
        };
        let one = lists(1);
        assert!(one.iter().map(Vec::len).sum::<usize>() > 1000);
        assert_eq!(one, lists(3));
    }

    #[test]
    fn bad_inputs_return_named_errors() {
        assert!(matches!(
            GridBroadPhase::new(BroadPhaseConfig {
                skin: 0.0,
                cell_size: None
            }),
            Err(CouplingError::InvalidConfig {
                name: "BroadPhaseConfig::skin",
                ..
            })
        ));
        assert!(matches!(
            GridBroadPhase::new(BroadPhaseConfig {
                skin: 1e-3,
                cell_size: Some(f64::NAN)
            }),
            Err(CouplingError::InvalidConfig {
                name: "BroadPhaseConfig::cell_size",
                ..
            })
        ));
        let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
        let nodes = vec![Vector3::zeros(), Vector3::x(), Vector3::y()];
        let c = vec![Vector3::zeros()];
        assert!(matches!(
            bp.update(&c, &[0.0], &nodes, &[[0, 1, 2]]),
            Err(CouplingError::InvalidRadius { sphere: 0, .. })
        ));
        assert!(matches!(
            bp.update(&c, &[0.1, 0.2], &nodes, &[[0, 1, 2]]),
            Err(CouplingError::LengthMismatch { .. })
        ));
        assert!(matches!(
            bp.update(&c, &[0.1], &nodes, &[[0, 1, 3]]),
            Err(CouplingError::NodeIndexOutOfRange { node: 3, .. })
        ));
        assert!(matches!(
            bp.update(
                &[Vector3::new(f64::NAN, 0.0, 0.0)],
                &[0.1],
                &nodes,
                &[[0, 1, 2]]
            ),
            Err(CouplingError::NonFinite { .. })
        ));
    }
}
