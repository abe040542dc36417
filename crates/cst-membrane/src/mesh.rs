//! Triangle meshes: validated connectivity, boundary loops, and the cylinder generator of
//! the triaxial membrane.
//!
//! Orientation convention: a triangle `[a, b, c]` has the normal
//! `(x_b - x_a) x (x_c - x_a)` (right-hand rule, counter-clockwise seen from the side the
//! normal points to). Neighbouring triangles must agree (each interior edge is traversed in
//! opposite directions by its two triangles); [`Mesh::new`] rejects an inverted triangle.

use std::collections::HashMap;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{positive, MembraneError, Result};

/// A validated triangle mesh: node positions \[m\] and triangles (three node indices each).
///
/// Invariants checked by [`Mesh::new`]: at least one triangle, finite coordinates, indices
/// in range, three distinct nodes per triangle, no degenerate triangle, no duplicate
/// triangle, consistent orientation, at most two triangles per edge, every node used, no
/// two coincident nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    positions: Vec<Vector3<f64>>,
    triangles: Vec<[usize; 3]>,
}

/// Relative area below which a triangle is called degenerate: `2 A / l_max^2`.
pub const DEGENERACY_TOLERANCE: f64 = 1e-8;

/// Relative distance (to the bounding-box diagonal) below which two nodes coincide.
pub const COINCIDENCE_TOLERANCE: f64 = 1e-9;

impl Mesh {
    /// Builds and validates a mesh. `positions` in metres; `triangles` index into it.
    ///
    /// Errors: [`MembraneError::EmptyMesh`], [`MembraneError::NonFinite`],
    /// [`MembraneError::NodeIndexOutOfRange`], [`MembraneError::RepeatedNodeInElement`],
    /// [`MembraneError::DegenerateElement`], [`MembraneError::DuplicateElement`],
    /// [`MembraneError::InvertedElement`], [`MembraneError::NonManifoldEdge`],
    /// [`MembraneError::UnusedNode`], [`MembraneError::DuplicateNode`].
    pub fn new(positions: Vec<Vector3<f64>>, triangles: Vec<[usize; 3]>) -> Result<Self> {
        if positions.is_empty() || triangles.is_empty() {
            return Err(MembraneError::EmptyMesh {
                nodes: positions.len(),
                triangles: triangles.len(),
            });
        }
        for (i, p) in positions.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MembraneError::NonFinite {
                    what: "positions",
                    node: i,
                });
            }
        }
        let n = positions.len();
        let mut used = vec![false; n];
        for (e, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v >= n {
                    return Err(MembraneError::NodeIndexOutOfRange {
                        element: e,
                        node: v,
                        n_nodes: n,
                    });
                }
                used[v] = true;
            }
            if tri[0] == tri[1] || tri[0] == tri[2] {
                return Err(MembraneError::RepeatedNodeInElement {
                    element: e,
                    node: tri[0],
                });
            }
            if tri[1] == tri[2] {
                return Err(MembraneError::RepeatedNodeInElement {
                    element: e,
                    node: tri[1],
                });
            }
            let [a, b, c] = tri.map(|v| positions[v]);
            let area = 0.5 * (b - a).cross(&(c - a)).norm();
            let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
            if 2.0 * area <= DEGENERACY_TOLERANCE * longest * longest || area.is_nan() {
                return Err(MembraneError::DegenerateElement {
                    element: e,
                    area,
                    longest_edge: longest,
                });
            }
        }
        if let Some(node) = used.iter().position(|u| !u) {
            return Err(MembraneError::UnusedNode { node });
        }

        // Duplicate triangles (same node set, any order).
        let mut seen: HashMap<[usize; 3], usize> = HashMap::with_capacity(triangles.len());
        for (e, tri) in triangles.iter().enumerate() {
            let mut key = *tri;
            key.sort_unstable();
            if let Some(&first) = seen.get(&key) {
                return Err(MembraneError::DuplicateElement {
                    element: e,
                    duplicate_of: first,
                });
            }
            seen.insert(key, e);
        }

        // Orientation and manifoldness: directed edge -> element.
        let mut edges: HashMap<(usize, usize), (usize, bool, u8)> =
            HashMap::with_capacity(3 * triangles.len());
        for (e, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                let forward = a < b;
                match edges.get_mut(&key) {
                    None => {
                        edges.insert(key, (e, forward, 1));
                    }
                    Some(entry) => {
                        if entry.2 >= 2 {
                            return Err(MembraneError::NonManifoldEdge {
                                edge: [key.0, key.1],
                                element: e,
                            });
                        }
                        if entry.1 == forward {
                            return Err(MembraneError::InvertedElement {
                                element: e,
                                neighbour: entry.0,
                                edge: [a, b],
                            });
                        }
                        entry.2 += 1;
                    }
                }
            }
        }

        // Coincident nodes: sort along x and sweep a window of width tol.
        let (lo, hi) = positions.iter().fold(
            (positions[0], positions[0]),
            |(lo, hi): (Vector3<f64>, Vector3<f64>), p| (lo.inf(p), hi.sup(p)),
        );
        let tol = COINCIDENCE_TOLERANCE * (hi - lo).norm();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| positions[i].x.total_cmp(&positions[j].x).then(i.cmp(&j)));
        for w in 0..n {
            let i = order[w];
            for &j in &order[w + 1..] {
                if positions[j].x - positions[i].x > tol {
                    break;
                }
                let d = (positions[j] - positions[i]).norm();
                if d <= tol {
                    return Err(MembraneError::DuplicateNode {
                        node: i.max(j),
                        duplicate_of: i.min(j),
                        distance: d,
                    });
                }
            }
        }

        Ok(Self {
            positions,
            triangles,
        })
    }

    /// Node positions \[m\].
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Triangles (node indices, orientation as in the module docs).
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// The closed boundary loops of the mesh, each listed in the direction in which its
    /// triangles traverse the boundary edges (the order a pressure cap or a volume cap
    /// expects). Empty for a closed surface. Loops are sorted by their smallest node index
    /// and each starts at its smallest node, so the result is deterministic.
    pub fn boundary_loops(&self) -> Vec<Vec<usize>> {
        boundary_loops(&self.triangles)
    }
}

/// Boundary loops of a consistently oriented triangle list; see [`Mesh::boundary_loops`].
pub(crate) fn boundary_loops(triangles: &[[usize; 3]]) -> Vec<Vec<usize>> {
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for tri in triangles {
        for k in 0..3 {
            *directed.entry((tri[k], tri[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    // Boundary edge a->b: no triangle has b->a.
    let mut next: HashMap<usize, usize> = HashMap::new();
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            next.insert(a, b);
        }
    }
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut done: std::collections::HashSet<usize> = std::collections::HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        if done.contains(&s) {
            continue;
        }
        let mut lp = vec![s];
        done.insert(s);
        let mut cur = next[&s];
        while cur != s {
            if !done.insert(cur) {
                break; // pinched boundary (vertex on two loops): stop this loop here
            }
            lp.push(cur);
            match next.get(&cur) {
                Some(&n) => cur = n,
                None => break,
            }
        }
        loops.push(lp);
    }
    loops
}

/// Parameters of the open cylinder of the triaxial membrane (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderSpec {
    /// Radius R \[m\], > 0.
    pub radius: f64,
    /// Height H \[m\], > 0; the cylinder spans z0 <= z <= z0 + H.
    pub height: f64,
    /// Bottom elevation z0 \[m\].
    pub z0: f64,
    /// Divisions around the circumference, >= 3.
    pub n_circ: usize,
    /// Divisions along the axis, >= 1 (even gives as many diagonals of each direction).
    pub n_axial: usize,
}

impl CylinderSpec {
    /// Divisions chosen so the quads are about square: `n_axial = round(n_circ H / (2 pi R))`.
    pub fn square_cells(radius: f64, height: f64, z0: f64, n_circ: usize) -> Self {
        let n_axial = ((n_circ as f64 * height / (2.0 * std::f64::consts::PI * radius)).round()
            as usize)
            .max(1);
        Self {
            radius,
            height,
            z0,
            n_circ,
            n_axial,
        }
    }
}

/// An open cylinder mesh with its two end rings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CylinderMesh {
    /// The validated mesh; triangle normals point outward (away from the Z axis).
    pub mesh: Mesh,
    /// Nodes of the bottom ring (z = z0), ordered as the boundary loop (increasing angle):
    /// usable directly as a pressure/volume cap.
    pub bottom_ring: Vec<usize>,
    /// Nodes of the top ring (z = z0 + H), ordered as the boundary loop (decreasing angle).
    pub top_ring: Vec<usize>,
}

/// Generates the triaxial membrane: an open cylinder about the Z axis.
///
/// Node `(i, j)` (angle index `i < n_circ`, level `j <= n_axial`) has index
/// `j * n_circ + i` and position `(R cos(2 pi i / n_circ), R sin(..), z0 + j H / n_axial)`.
/// Each quad is split along one of its two diagonals, alternating from one row of quads to
/// the next (herringbone: rows with even `j` use the diagonal rising to +theta, odd rows the
/// one rising to -theta), so the mesh has no handedness: a single diagonal direction would
/// make the discrete cylinder respond to axial load with a spurious torsion. Row
/// alternation (rather than a checkerboard) gives every interior node six triangles; a
/// checkerboard makes nodes of four and eight triangles whose consistent pressure loads
/// differ 2:1 and drive a zig-zag mode a membrane without bending stiffness barely resists
/// (observed: a 4 % radial-displacement error of a pressurised cylinder that did not
/// shrink with refinement). With rows alternating, uniform expansion of the polygonal
/// prism is an exact discrete equilibrium.
///
/// Errors: [`MembraneError::InvalidParameter`] for a non-positive or non-finite radius or
/// height, non-finite z0, `n_circ < 3` or `n_axial < 1`.
pub fn cylinder(spec: &CylinderSpec) -> Result<CylinderMesh> {
    let r = positive("radius", spec.radius)?;
    let h = positive("height", spec.height)?;
    if !spec.z0.is_finite() {
        return Err(MembraneError::InvalidParameter {
            name: "z0",
            value: spec.z0,
            reason: "must be finite",
        });
    }
    if spec.n_circ < 3 {
        return Err(MembraneError::InvalidParameter {
            name: "n_circ",
            value: spec.n_circ as f64,
            reason: "must be >= 3",
        });
    }
    if spec.n_axial < 1 {
        return Err(MembraneError::InvalidParameter {
            name: "n_axial",
            value: spec.n_axial as f64,
            reason: "must be >= 1",
        });
    }
    let (nc, na) = (spec.n_circ, spec.n_axial);
    let mut positions = Vec::with_capacity(nc * (na + 1));
    for j in 0..=na {
        let z = spec.z0 + h * j as f64 / na as f64;
        for i in 0..nc {
            let th = 2.0 * std::f64::consts::PI * i as f64 / nc as f64;
            positions.push(Vector3::new(r * th.cos(), r * th.sin(), z));
        }
    }
    let id = |i: usize, j: usize| j * nc + (i % nc);
    let mut triangles = Vec::with_capacity(2 * nc * na);
    for j in 0..na {
        for i in 0..nc {
            let (p00, p10, p01, p11) = (id(i, j), id(i + 1, j), id(i, j + 1), id(i + 1, j + 1));
            // (b - a) along +theta and (c - a) along +z gives e_theta x e_z = e_r: outward.
            if j % 2 == 0 {
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            } else {
                triangles.push([p00, p10, p01]);
                triangles.push([p10, p11, p01]);
            }
        }
    }
    let mesh = Mesh::new(positions, triangles)?;
    let bottom_ring = (0..nc).map(|i| id(i, 0)).collect();
    let top_ring = (0..nc).map(|i| id(nc - i, na)).collect();
    Ok(CylinderMesh {
        mesh,
        bottom_ring,
        top_ring,
    })
}

/// A flat rectangular sheet in the XY plane, `[0, lx] x [0, ly]` at z = 0, with `nx x ny`
/// quads split along diagonals alternating by row (as in [`cylinder`]); normals point to +Z. Node `(i, j)` has index
/// `j (nx + 1) + i`. Useful for strips, drums and patch tests.
///
/// Errors: [`MembraneError::InvalidParameter`] for non-positive sizes or zero divisions.
pub fn rectangle(lx: f64, ly: f64, nx: usize, ny: usize) -> Result<Mesh> {
    positive("lx", lx)?;
    positive("ly", ly)?;
    if nx < 1 || ny < 1 {
        return Err(MembraneError::InvalidParameter {
            name: "nx/ny",
            value: nx.min(ny) as f64,
            reason: "must be >= 1",
        });
    }
    let mut positions = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            positions.push(Vector3::new(
                lx * i as f64 / nx as f64,
                ly * j as f64 / ny as f64,
                0.0,
            ));
        }
    }
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut triangles = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (p00, p10, p01, p11) = (id(i, j), id(i + 1, j), id(i, j + 1), id(i + 1, j + 1));
            if j % 2 == 0 {
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            } else {
                triangles.push([p00, p10, p01]);
                triangles.push([p10, p11, p01]);
            }
        }
    }
    Mesh::new(positions, triangles)
}

/// A closed sphere (balloon) of radius `radius` \[m\] centred at the origin: an icosahedron
/// whose faces are split `subdivisions` times into four (20 * 4^s triangles), with the new
/// nodes projected onto the sphere. Normals point outward. Useful as a closed vessel
/// (no caps needed) and as a second analytic check (pressurised sphere).
///
/// Errors: [`MembraneError::InvalidParameter`] for a non-positive radius or more than 7
/// subdivisions (327,680 triangles).
pub fn sphere(radius: f64, subdivisions: usize) -> Result<Mesh> {
    let r = positive("radius", radius)?;
    if subdivisions > 7 {
        return Err(MembraneError::InvalidParameter {
            name: "subdivisions",
            value: subdivisions as f64,
            reason: "must be <= 7",
        });
    }
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<Vector3<f64>> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vector3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut next = Vec::with_capacity(4 * t.len());
        for tri in &t {
            let mut m = [0usize; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    p.push(((p[a] + p[b]) * 0.5).normalize());
                    p.len() - 1
                });
            }
            next.push([tri[0], m[0], m[2]]);
            next.push([m[0], tri[1], m[1]]);
            next.push([m[2], m[1], tri[2]]);
            next.push([m[0], m[1], m[2]]);
        }
        t = next;
    }
    for q in &mut p {
        *q *= r;
    }
    Mesh::new(p, t)
}
