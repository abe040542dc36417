//! One contact per sphere and surface patch on a triangle mesh, and the
//! per-sphere contact patches that carry the shear history from triangle to
//! triangle.
//!
//! # The problem
//!
//! A sphere over a shared edge or vertex is closest to the same point of every
//! triangle around it; counting one contact per triangle would multiply the
//! force. A sphere pressed into a *concave* patch (the inside of the membrane
//! cylinder is concave as seen from the grains, and wrinkles make creases)
//! overlaps the faces on both sides of a crease at once, and counting both
//! would double the force in a band along every crease.
//!
//! # The rule ([`sphere_mesh_contacts`])
//!
//! 1. Each candidate triangle reports its closest point to the sphere centre
//!    (face, edge or vertex, see [`crate::sphere_triangle`]) if it overlaps. Edge
//!    points are computed from the edge's end with the lower node id, so two
//!    triangles sharing an edge report bit-identical edge contacts.
//! 2. Reports are grouped into patches: take the deepest report (largest
//!    overlap; ties by [`FeatureKey`], then triangle id) as the seed, and grow
//!    its patch through reports whose triangles share a node with a report
//!    already in the patch and whose contact normal is within
//!    [`PatchConfig::max_normal_angle`] of the seed's. Repeat with what is left.
//! 3. Each patch gives ONE contact: its seed. Its owner triangle (which receives
//!    the nodal forces) is the lowest-id triangle of the patch reporting the
//!    seed's feature.
//!
//! Consequences. On a flat or convex (ridge) patch the triangles' closest points
//! coincide on the shared edge or vertex, so the rule keeps one of identical
//! contacts: force, overlap and normal are continuous when a sphere slides across
//! an edge (tested). On a concave patch the contact is the deepest face, so the
//! overlap (and the normal force) is continuous — it is the maximum of
//! continuous functions — while the normal turns by the crease's dihedral angle
//! at the point where the two faces are equally deep; that direction jump is
//! the faceting error of the mesh and shrinks with mesh refinement. Two contacts
//! are kept only for genuinely separate surfaces: normals more than
//! `max_normal_angle` apart (a sharp fold, the two sheets of a wrinkle) or
//! triangles not connected through touched triangles.
//!
//! # History ([`PatchTracker`])
//!
//! The tracker holds, per sphere, the current patches with a user history `H`
//! (the binding stores dem-core's shear-spring state there). After each
//! detection it matches each new contact of a sphere to an old patch of the same
//! sphere whose owner triangle shares a node with the new owner (or that has
//! the same feature), nearest contact point first; a matched patch keeps its
//! history and takes the new feature and owner ("migration" when the feature
//! changed). So a sphere sliding from one triangle to its neighbour keeps its
//! shear history; the contact law then rotates the stored shear force onto the
//! new tangent plane as it does every step. A patch that moves more than one
//! ring of triangles in one step is not followed (it restarts with a default
//! history); at a DEM time step the contact point moves far less than a
//! triangle.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::broad_phase::GridBroadPhase;
use crate::error::{check_finite_vec, CouplingError};
use crate::geometry::TriangleFrame;
use crate::sphere_triangle::{
    check_radius, closest_point_canonical, contact_from_closest, Feature, SphereTriangleContact,
};

/// Global identity of the mesh feature a contact lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FeatureKey {
    /// Interior of triangle `0` (triangle index).
    Face(u32),
    /// Interior of the edge between nodes `.0 < .1` (node indices).
    Edge(u32, u32),
    /// Node `0` (node index).
    Vertex(u32),
}

impl FeatureKey {
    /// The key of local feature `feature` of triangle `triangle` with nodes `ids`.
    pub fn from_local(triangle: u32, ids: [u32; 3], feature: Feature) -> Self {
        match feature {
            Feature::Face => FeatureKey::Face(triangle),
            Feature::Edge(k) => {
                let a = ids[k as usize];
                let b = ids[(k as usize + 1) % 3];
                FeatureKey::Edge(a.min(b), a.max(b))
            }
            Feature::Vertex(k) => FeatureKey::Vertex(ids[k as usize]),
        }
    }
}

/// Patch grouping parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PatchConfig {
    /// Largest angle, rad, between a report's contact normal and its patch
    /// seed's for the two to count as one contact. Default π/4 (45°): far above
    /// the dihedral angle between neighbouring facets of a membrane cylinder
    /// (360°/64 ≈ 5.6° at 64 nodes per ring), far below that of a fold. Range
    /// [0, π].
    pub max_normal_angle: f64,
}

impl Default for PatchConfig {
    fn default() -> Self {
        Self {
            max_normal_angle: std::f64::consts::FRAC_PI_4,
        }
    }
}

impl PatchConfig {
    fn validate(&self) -> Result<f64, CouplingError> {
        let a = self.max_normal_angle;
        if !(a.is_finite() && (0.0..=std::f64::consts::PI).contains(&a)) {
            return Err(CouplingError::InvalidConfig {
                name: "PatchConfig::max_normal_angle",
                value: a,
                reason: "must be in [0, pi] rad",
            });
        }
        Ok(a.cos())
    }
}

/// One sphere–mesh contact after de-duplication.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshContact {
    /// Global feature touched.
    pub key: FeatureKey,
    /// Owner triangle: the contact's nodal forces go to its three nodes;
    /// `contact.feature` and `contact.barycentric` refer to its local node order.
    pub triangle: u32,
    /// Geometry of the contact on the owner triangle.
    pub contact: SphereTriangleContact,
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

#[derive(Debug, Clone, Copy)]
struct Report {
    triangle: u32,
    ids: [u32; 3],
    key: FeatureKey,
    contact: SphereTriangleContact,
}

fn share_node(a: &[u32; 3], b: &[u32; 3]) -> bool {
    a.iter().any(|n| b.contains(n))
}

/// The de-duplicated contacts of one sphere (`centre`, `radius`, m) with the
/// mesh (`nodes`, m; `triangles`, node indices), examining the triangles listed
/// in `candidates` (any order, duplicates allowed; e.g. from
/// [`GridBroadPhase::candidates`]). The rule is in the module docs. Returned in
/// increasing [`FeatureKey`] order; the result does not depend on the order of
/// `candidates`.
///
/// # Errors
/// [`CouplingError::InvalidRadius`], [`CouplingError::NonFinite`],
/// [`CouplingError::TriangleIndexOutOfRange`],
/// [`CouplingError::NodeIndexOutOfRange`], [`CouplingError::DegenerateTriangle`]
/// (for a candidate triangle), [`CouplingError::InvalidConfig`].
pub fn sphere_mesh_contacts(
    centre: &Vector3<f64>,
    radius: f64,
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    candidates: &[u32],
    config: &PatchConfig,
) -> Result<Vec<MeshContact>, CouplingError> {
    let cos_max = config.validate()?;
    check_radius(0, radius)?;
    check_finite_vec("sphere centre", centre)?;
    let mut cand = candidates.to_vec();
    cand.sort_unstable();
    cand.dedup();
    let mut reports = Vec::new();
    for &t in &cand {
        let ids = *triangles
            .get(t as usize)
            .ok_or(CouplingError::TriangleIndexOutOfRange {
                triangle: t,
                triangle_count: triangles.len(),
            })?;
        let mut x = [Vector3::zeros(); 3];
        for k in 0..3 {
            x[k] = *nodes
                .get(ids[k] as usize)
                .ok_or(CouplingError::NodeIndexOutOfRange {
                    triangle: t as usize,
                    node: ids[k],
                    node_count: nodes.len(),
                })?;
        }
        let frame = TriangleFrame::new(&x)?;
        let cp = closest_point_canonical(centre, &x, &frame, ids);
        if let Some(contact) = contact_from_closest(centre, radius, &frame, &cp) {
            reports.push(Report {
                triangle: t,
                ids,
                key: FeatureKey::from_local(t, ids, contact.feature),
                contact,
            });
        }
    }
    Ok(group_reports(reports, cos_max))
}

fn group_reports(mut reports: Vec<Report>, cos_max: f64) -> Vec<MeshContact> {
    // Deepest first; ties broken by key then triangle, so the outcome is a
    // function of the set of reports only.
    reports.sort_by(|a, b| {
        b.contact
            .overlap
            .total_cmp(&a.contact.overlap)
            .then(a.key.cmp(&b.key))
            .then(a.triangle.cmp(&b.triangle))
    });
    let mut assigned = vec![false; reports.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..reports.len() {
        if assigned[seed] {
            continue;
        }
        assigned[seed] = true;
        let seed_normal = reports[seed].contact.normal;
        let seed_key = reports[seed].key;
        let mut owner = seed;
        stack.clear();
        stack.push(seed);
        while let Some(i) = stack.pop() {
            for j in 0..reports.len() {
                if !assigned[j]
                    && share_node(&reports[i].ids, &reports[j].ids)
                    && reports[j].contact.normal.dot(&seed_normal) >= cos_max
                {
                    assigned[j] = true;
                    stack.push(j);
                    if reports[j].key == seed_key && reports[j].triangle < reports[owner].triangle {
                        owner = j;
                    }
                }
            }
        }
        out.push(MeshContact {
            key: seed_key,
            triangle: reports[owner].triangle,
            contact: reports[owner].contact,
        });
    }
    out.sort_by(|a, b| a.key.cmp(&b.key).then(a.triangle.cmp(&b.triangle)));
    out
}

/// Contacts of all spheres with the mesh, using the broad phase's candidate
/// lists (call [`GridBroadPhase::update`] first with the same positions).
/// Spheres are processed in parallel with rayon; the output is sorted by
/// (sphere, key) and identical for any thread count.
///
/// Units: `centres` and `nodes` in m, `radii` in m.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] if the slices or the broad phase disagree
/// on the sphere count, and the errors of [`sphere_mesh_contacts`].
pub fn mesh_contacts_all(
    centres: &[Vector3<f64>],
    radii: &[f64],
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    broad_phase: &GridBroadPhase,
    config: &PatchConfig,
) -> Result<Vec<(u32, MeshContact)>, CouplingError> {
    if radii.len() != centres.len() {
        return Err(CouplingError::LengthMismatch {
            what: "sphere radii",
            expected: centres.len(),
            got: radii.len(),
        });
    }
    if broad_phase.sphere_count() != centres.len() {
        return Err(CouplingError::LengthMismatch {
            what: "broad-phase sphere count",
            expected: centres.len(),
            got: broad_phase.sphere_count(),
        });
    }
    let per_sphere: Vec<Vec<MeshContact>> = (0..centres.len())
        .into_par_iter()
        .map(|i| {
            let cand = broad_phase.candidates(i);
            if cand.is_empty() {
                return Ok(Vec::new());
            }
            sphere_mesh_contacts(&centres[i], radii[i], nodes, triangles, cand, config).map_err(
                |e| match e {
                    CouplingError::InvalidRadius { radius, .. } => {
                        CouplingError::InvalidRadius { sphere: i, radius }
                    }
                    other => other,
                },
            )
        })
        .collect::<Result<_, _>>()?;
    Ok(per_sphere
        .into_iter()
        .enumerate()
        .flat_map(|(i, v)| v.into_iter().map(move |c| (i as u32, c)))
        .collect())
}

/// A sphere's contact with one surface patch, with its history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactPatch<H> {
    /// Sphere index.
    pub sphere: u32,
    /// Current contact (feature, owner triangle, geometry).
    pub contact: MeshContact,
    /// History carried across steps and triangles (e.g. the shear spring).
    pub history: H,
}

/// What one [`PatchTracker::update`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PatchUpdate {
    /// Contacts with no previous patch (history = `H::default()`).
    pub created: usize,
    /// Patches continued on the same feature.
    pub continued: usize,
    /// Patches continued on a different feature (edge crossed, etc.).
    pub migrated: usize,
    /// Old patches with no contact any more (history dropped).
    pub broken: usize,
}

/// Persistent per-sphere contact patches. See the module docs for the matching
/// rule.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PatchTracker<H> {
    patches: Vec<ContactPatch<H>>,
}

impl<H: Clone + Default> PatchTracker<H> {
    /// An empty tracker.
    pub fn new() -> Self {
        Self {
            patches: Vec::new(),
        }
    }

    /// Current patches, sorted by (sphere, feature key).
    pub fn patches(&self) -> &[ContactPatch<H>] {
        &self.patches
    }

    /// Current patches, mutable (to update histories after the contact law).
    /// Do not change `sphere` or `contact`; the order must stay sorted.
    pub fn patches_mut(&mut self) -> &mut [ContactPatch<H>] {
        &mut self.patches
    }

    /// Replaces the patches by `detected` (as from [`mesh_contacts_all`]: sorted
    /// by sphere), carrying each old patch's history to the new contact it
    /// matches. `triangles` is the mesh connectivity (node indices).
    ///
    /// # Errors
    /// [`CouplingError::TriangleIndexOutOfRange`] if a contact's owner triangle
    /// is not in `triangles`; [`CouplingError::InvalidConfig`] if `detected` is
    /// not sorted by sphere.
    pub fn update(
        &mut self,
        triangles: &[[u32; 3]],
        detected: &[(u32, MeshContact)],
    ) -> Result<PatchUpdate, CouplingError> {
        let tri = |t: u32| {
            triangles
                .get(t as usize)
                .copied()
                .ok_or(CouplingError::TriangleIndexOutOfRange {
                    triangle: t,
                    triangle_count: triangles.len(),
                })
        };
        for w in detected.windows(2) {
            if w[1].0 < w[0].0 {
                return Err(CouplingError::InvalidConfig {
                    name: "detected contacts sphere order",
                    value: w[1].0 as f64,
                    reason: "contacts must be sorted by sphere index",
                });
            }
        }
        for (_, c) in detected {
            tri(c.triangle)?;
        }
        let old = std::mem::take(&mut self.patches);
        let mut summary = PatchUpdate::default();
        let mut new_patches = Vec::with_capacity(detected.len());
        let (mut i, mut j) = (0, 0);
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        while i < old.len() || j < detected.len() {
            let sphere = match (old.get(i), detected.get(j)) {
                (Some(o), Some(d)) => o.sphere.min(d.0),
                (Some(o), None) => o.sphere,
                (None, Some(d)) => d.0,
                (None, None) => break,
            };
            let i0 = i;
            while i < old.len() && old[i].sphere == sphere {
                i += 1;
            }
            let j0 = j;
            while j < detected.len() && detected[j].0 == sphere {
                j += 1;
            }
            let olds = &old[i0..i];
            let news = &detected[j0..j];
            pairs.clear();
            for (a, o) in olds.iter().enumerate() {
                let ot = tri(o.contact.triangle).ok();
                for (b, (_, n)) in news.iter().enumerate() {
                    let nt = tri(n.triangle)?;
                    let adjacent =
                        o.contact.key == n.key || ot.is_some_and(|ot| share_node(&ot, &nt));
                    if adjacent {
                        let d = (o.contact.contact.point - n.contact.point).norm();
                        pairs.push((d, a, b));
                    }
                }
            }
            pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
            let mut old_used = vec![false; olds.len()];
            let mut new_from: Vec<Option<usize>> = vec![None; news.len()];
            for &(_, a, b) in &pairs {
                if !old_used[a] && new_from[b].is_none() {
                    old_used[a] = true;
                    new_from[b] = Some(a);
                }
            }
            for (b, (s, n)) in news.iter().enumerate() {
                let history = match new_from[b] {
                    Some(a) => {
                        if olds[a].contact.key == n.key {
                            summary.continued += 1;
                        } else {
                            summary.migrated += 1;
                        }
                        olds[a].history.clone()
                    }
                    None => {
                        summary.created += 1;
                        H::default()
                    }
                };
                new_patches.push(ContactPatch {
                    sphere: *s,
                    contact: *n,
                    history,
                });
            }
            summary.broken += old_used.iter().filter(|u| !**u).count();
        }
        self.patches = new_patches;
        Ok(summary)
    }
}
