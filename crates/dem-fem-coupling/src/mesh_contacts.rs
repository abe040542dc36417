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
//! 2. A report on an edge or vertex is dropped if another reporting triangle
//!    contains that edge or vertex but reports a different feature closer by
//!    more than 1e-10 × radius: that triangle has a closer point, so the edge
//!    or vertex point is not a local minimum of the distance over the surface
//!    (the margin keeps round-off ties near a vertex from eliminating each
//!    other; near-ties are merged in step 3). (On a flat sheet this removes the
//!    neighbours' edge points that surround a face contact; on a concave patch
//!    it removes the edge that a deeper face already contains.)
//! 3. The remaining reports (local minima) are grouped into patches: take the deepest report (largest
//!    overlap; ties by [`FeatureKey`], then triangle id) as the seed, and grow
//!    its patch through reports whose triangles share a node with a report
//!    already in the patch and whose contact normal is within
//!    [`PatchConfig::max_normal_angle`] of the seed's. Repeat with what is left.
//! 4. Each patch gives ONE contact: its seed. Its owner triangle (which receives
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
//! changed). When patches split (a sphere entering a sharp groove), the new
//! contact nearest the old one inherits the history and the other starts fresh;
//! when they merge, the nearest old patch's history survives and the other is
//! counted as broken. So a sphere sliding from one triangle to its neighbour keeps its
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
pub use crate::geometry::validate_mesh;
use crate::geometry::{ReachTest, TriangleBound, TriangleFrame};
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
    pub(crate) fn validate(&self) -> Result<f64, CouplingError> {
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
    let mut out = Vec::new();
    sphere_contacts_into(
        0,
        centre,
        radius,
        nodes,
        triangles,
        candidates,
        cos_max,
        &[],
        &mut Scratch::default(),
        &mut out,
    )?;
    Ok(out.into_iter().map(|(_, c)| c).collect())
}

/// Work buffers of [`sphere_contacts_into`], reused from sphere to sphere: with
/// fresh vectors per sphere, allocation and freeing (often on another thread
/// than the one that allocated) took a sizeable share of a grain–membrane step
/// (measured: docs/performance.md, "Grain–membrane detection (2026-12-17)").
#[derive(Debug, Default)]
struct Scratch {
    /// Sorted, de-duplicated copy of candidates that were not strictly ascending.
    cand: Vec<u32>,
    reports: Vec<Report>,
    /// Per report: dominated, then assigned to a patch.
    flags: Vec<bool>,
    stack: Vec<usize>,
}

/// [`sphere_mesh_contacts`] for a centre, radius and patch cosine already
/// validated, appending `(sphere, contact)` to `out` in increasing key order.
/// `bounds` holds every triangle's [`TriangleBound`], or is empty (then each
/// candidate's is computed on the spot; same answer).
#[allow(clippy::too_many_arguments)]
fn sphere_contacts_into(
    sphere: u32,
    centre: &Vector3<f64>,
    radius: f64,
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    candidates: &[u32],
    cos_max: f64,
    bounds: &[TriangleBound],
    scratch: &mut Scratch,
    out: &mut Vec<(u32, MeshContact)>,
) -> Result<(), CouplingError> {
    let Scratch {
        cand,
        reports,
        flags,
        stack,
    } = scratch;
    // The broad phase's lists are strictly ascending already (no copy needed);
    // any other list is sorted and de-duplicated, so that the first error met
    // is that of the lowest triangle id whatever the order given.
    let cand: &[u32] = if candidates.windows(2).all(|w| w[0] < w[1]) {
        candidates
    } else {
        cand.clear();
        cand.extend_from_slice(candidates);
        cand.sort_unstable();
        cand.dedup();
        cand
    };
    let far = ReachTest::new(centre, radius);
    reports.clear();
    for &t in cand {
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
        // Most candidates are out of reach (on the bench scene 16.6 listed per
        // grain in contact, 2.2 left after this test): skip those the cheap bound
        // proves would report no overlap, before the frame and the exact closest
        // point.
        let out_of_reach = match bounds.get(t as usize) {
            Some(b) => far.surely_farther_than_bound(b),
            None => far.surely_farther(&x),
        };
        if out_of_reach {
            continue;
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
    group_reports(sphere, reports, flags, stack, cos_max, radius, out);
    Ok(())
}

/// Whether report `r`'s feature is also a part of a reporting triangle whose
/// closest point is elsewhere: then `r`'s point is not a local minimum of the
/// distance over the surface (one can move from it into that triangle towards
/// that triangle's closest point), so it is not a contact of its own.
///
/// "Elsewhere" means closer by more than `margin` (m): near a vertex the edge
/// and vertex distances of neighbouring triangles can round to the same value,
/// and two reports must not eliminate each other; near-ties survive this step
/// and are merged by the patch grouping.
fn dominated(r: &Report, reports: &[Report], margin: f64) -> bool {
    let nodes: &[u32] = match &r.key {
        FeatureKey::Face(_) => return false,
        FeatureKey::Edge(a, b) => &[*a, *b],
        FeatureKey::Vertex(a) => &[*a],
    };
    reports.iter().any(|o| {
        o.key != r.key
            && o.contact.distance < r.contact.distance - margin
            && nodes.iter().all(|n| o.ids.contains(n))
    })
}

/// Margin of [`dominated`], relative to the sphere radius.
const DOMINANCE_MARGIN: f64 = 1e-10;

/// Steps 2–4 of the rule on one sphere's `reports` (consumed as scratch, like
/// `flags` and `stack`), appending its contacts to `out` in (key, triangle) order.
fn group_reports(
    sphere: u32,
    reports: &mut Vec<Report>,
    flags: &mut Vec<bool>,
    stack: &mut Vec<usize>,
    cos_max: f64,
    radius: f64,
    out: &mut Vec<(u32, MeshContact)>,
) {
    let margin = DOMINANCE_MARGIN * radius;
    // Decide for all reports first (dominance is judged against the full set),
    // then drop the dominated ones, keeping the order.
    flags.clear();
    flags.extend(reports.iter().map(|r| dominated(r, reports, margin)));
    let mut k = 0;
    reports.retain(|_| {
        k += 1;
        !flags[k - 1]
    });
    // Deepest first; ties broken by key then triangle, so the outcome is a
    // function of the set of reports only (a triangle reports once, so the
    // order is total and an unstable sort gives it).
    reports.sort_unstable_by(|a, b| {
        b.contact
            .overlap
            .total_cmp(&a.contact.overlap)
            .then(a.key.cmp(&b.key))
            .then(a.triangle.cmp(&b.triangle))
    });
    let assigned = flags;
    assigned.clear();
    assigned.resize(reports.len(), false);
    let start = out.len();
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
        out.push((
            sphere,
            MeshContact {
                key: seed_key,
                triangle: reports[owner].triangle,
                contact: reports[owner].contact,
            },
        ));
    }
    out[start..]
        .sort_unstable_by(|a, b| a.1.key.cmp(&b.1.key).then(a.1.triangle.cmp(&b.1.triangle)));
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
/// on the sphere or node count; [`CouplingError::StaleBroadPhase`] if a sphere
/// or node has moved more than half the skin since the lists were built (they
/// could miss contacts); and the errors of [`sphere_mesh_contacts`].
pub fn mesh_contacts_all(
    centres: &[Vector3<f64>],
    radii: &[f64],
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    broad_phase: &GridBroadPhase,
    config: &PatchConfig,
) -> Result<Vec<(u32, MeshContact)>, CouplingError> {
    contacts_all(centres, radii, nodes, triangles, broad_phase, config, true)
}

/// [`mesh_contacts_all`]; `check_stale = false` when the caller has just
/// updated the broad phase with these positions.
pub(crate) fn contacts_all(
    centres: &[Vector3<f64>],
    radii: &[f64],
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    broad_phase: &GridBroadPhase,
    config: &PatchConfig,
    check_stale: bool,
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
    if check_stale {
        let half = 0.5 * broad_phase.config().skin;
        match broad_phase.displacement_since_build(centres, nodes) {
            Some((ds, dn)) if ds <= half && dn <= half => {}
            Some((ds, dn)) => {
                return Err(CouplingError::StaleBroadPhase {
                    displacement: ds.max(dn),
                    limit: half,
                })
            }
            None => {
                return Err(CouplingError::LengthMismatch {
                    what: "mesh nodes (broad phase built with another count)",
                    expected: nodes.len(),
                    got: broad_phase.node_count(),
                })
            }
        }
    }
    // No candidates: nothing is examined, not even the patch angle.
    if broad_phase.pair_count() == 0 {
        return Ok(Vec::new());
    }
    let cos_max = config.validate()?;
    // The triangles' part of the reach test once per triangle rather than once
    // per listed pair, when the lists name each triangle at least once on
    // average (a membrane wrapped round grains: 4.7 times on the bench scene);
    // for a few spheres on a large mesh, per candidate instead.
    let bounds: Vec<TriangleBound> = if broad_phase.pair_count() >= triangles.len() {
        triangles
            .par_iter()
            .map(|ids| TriangleBound::from_mesh(nodes, ids))
            .collect()
    } else {
        Vec::new()
    };
    // One output vector and one set of work buffers per rayon split (not per
    // sphere), concatenated in split order: the sphere order, whatever the
    // number of threads.
    let parts: Vec<Vec<(u32, MeshContact)>> = (0..centres.len())
        .into_par_iter()
        .try_fold(
            || (Scratch::default(), Vec::new()),
            |(mut scratch, mut out), i| {
                let cand = broad_phase.candidates(i);
                if !cand.is_empty() {
                    check_radius(i, radii[i])?;
                    check_finite_vec("sphere centre", &centres[i])?;
                    sphere_contacts_into(
                        i as u32,
                        &centres[i],
                        radii[i],
                        nodes,
                        triangles,
                        cand,
                        cos_max,
                        &bounds,
                        &mut scratch,
                        &mut out,
                    )?;
                }
                Ok::<_, CouplingError>((scratch, out))
            },
        )
        .map(|r| r.map(|(_, out)| out))
        .collect::<Result<_, _>>()?;
    let mut all = Vec::with_capacity(parts.iter().map(Vec::len).sum());
    for p in parts {
        all.extend(p);
    }
    Ok(all)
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

impl<H: Clone + Default + Send + Sync> PatchTracker<H> {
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
    /// Spheres are matched in parallel (each sphere's patches depend on its own
    /// old and new contacts only) and concatenated in sphere order: the same
    /// result for any number of threads.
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
        check_detected(triangles, detected)?;
        let old = std::mem::take(&mut self.patches);
        // Chunks of about 512 new contacts, cut at sphere boundaries; chunk k holds the
        // spheres from that of its first new contact to that of the next chunk's (the
        // first chunk from sphere 0, the last to the end), old and new.
        let cuts = cuts_at_sphere_boundaries(detected.len(), 512, |i| detected[i].0);
        let start_old = |k: usize| match k {
            0 => 0,
            _ if cuts[k] == detected.len() => old.len(),
            _ => old.partition_point(|p| p.sphere < detected[cuts[k]].0),
        };
        let ranges: Vec<((usize, usize), (usize, usize))> = cuts
            .windows(2)
            .enumerate()
            .map(|(k, w)| ((start_old(k), start_old(k + 1)), (w[0], w[1])))
            .collect();
        // Per new contact, the old patch (index into `old`) whose history it takes;
        // each chunk fills its own stretch.
        let mut from: Vec<Option<u32>> = vec![None; detected.len()];
        let stretches = split_at_cuts(&mut from, &cuts);
        let summary = ranges
            .par_iter()
            .zip(stretches)
            .map(|(&((o0, o1), (n0, n1)), from)| {
                let mut scratch = MatchScratch::default();
                let mut summary = PatchUpdate::default();
                let (old, new) = (&old[o0..o1], &detected[n0..n1]);
                let (mut i, mut j) = (0, 0);
                while i < old.len() || j < new.len() {
                    let sphere = match (old.get(i), new.get(j)) {
                        (Some(o), Some(d)) => o.sphere.min(d.0),
                        (Some(o), None) => o.sphere,
                        (None, Some(d)) => d.0,
                        (None, None) => break,
                    };
                    let (i0, j0) = (i, j);
                    while i < old.len() && old[i].sphere == sphere {
                        i += 1;
                    }
                    while j < new.len() && new[j].0 == sphere {
                        j += 1;
                    }
                    let (olds, news) = (&old[i0..i], &new[j0..j]);
                    match_sphere(triangles, olds, news, &mut scratch);
                    for (b, (_, c)) in news.iter().enumerate() {
                        match scratch.new_from[b] {
                            Some(a) if olds[a].contact.key == c.key => summary.continued += 1,
                            Some(_) => summary.migrated += 1,
                            None => summary.created += 1,
                        }
                        from[j0 + b] = scratch.new_from[b].map(|a| (o0 + i0 + a) as u32);
                    }
                    summary.broken += scratch.old_used.iter().filter(|u| !**u).count();
                }
                summary
            })
            .reduce(PatchUpdate::default, |x, y| PatchUpdate {
                created: x.created + y.created,
                continued: x.continued + y.continued,
                migrated: x.migrated + y.migrated,
                broken: x.broken + y.broken,
            });
        // Written in place, in parallel (an indexed collect).
        self.patches = detected
            .par_iter()
            .zip(&from)
            .map(|((s, c), f)| ContactPatch {
                sphere: *s,
                contact: *c,
                history: f.map_or_else(H::default, |a| old[a as usize].history.clone()),
            })
            .collect();
        Ok(summary)
    }

    /// Replaces the patches by `detected` (sorted by sphere, as for
    /// [`update`](Self::update)), each with a default history and without
    /// matching them to the old ones: for a contact law that keeps no history
    /// (`dem_core::ContactLaw::carries_history` false), whose patches would only
    /// carry zeros. The patches are those `update` would give, in the same order.
    ///
    /// # Errors
    /// As [`update`](Self::update).
    pub fn replace(
        &mut self,
        triangles: &[[u32; 3]],
        detected: &[(u32, MeshContact)],
    ) -> Result<(), CouplingError> {
        check_detected(triangles, detected)?;
        self.patches.clear();
        self.patches
            .extend(detected.iter().map(|&(sphere, contact)| ContactPatch {
                sphere,
                contact,
                history: H::default(),
            }));
        Ok(())
    }
}

/// The input checks of [`PatchTracker::update`] and [`PatchTracker::replace`].
fn check_detected(
    triangles: &[[u32; 3]],
    detected: &[(u32, MeshContact)],
) -> Result<(), CouplingError> {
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
        if c.triangle as usize >= triangles.len() {
            return Err(CouplingError::TriangleIndexOutOfRange {
                triangle: c.triangle,
                triangle_count: triangles.len(),
            });
        }
    }
    Ok(())
}

/// Cuts `0..len` (items sorted by `sphere(i)`) into stretches of about `chunk` items,
/// each ending at a change of sphere: `[0, c1, ..., len]` (just `[0, 0]` when empty), so
/// that per-sphere work on the stretches can run in parallel.
pub(crate) fn cuts_at_sphere_boundaries(
    len: usize,
    chunk: usize,
    sphere: impl Fn(usize) -> u32,
) -> Vec<usize> {
    let mut cuts = vec![0];
    loop {
        let last = *cuts.last().unwrap_or(&0);
        if last >= len {
            break;
        }
        let mut end = (last + chunk).min(len);
        while end < len && sphere(end) == sphere(end - 1) {
            end += 1;
        }
        cuts.push(end);
    }
    if cuts.len() == 1 {
        cuts.push(0);
    }
    cuts
}

/// `v` split into the stretches between consecutive `cuts` (which end at `v.len()`).
pub(crate) fn split_at_cuts<'a, T>(v: &'a mut [T], cuts: &[usize]) -> Vec<&'a mut [T]> {
    let mut stretches = Vec::with_capacity(cuts.len().saturating_sub(1));
    let mut rest = v;
    for w in cuts.windows(2) {
        let (head, tail) = rest.split_at_mut(w[1] - w[0]);
        stretches.push(head);
        rest = tail;
    }
    stretches
}

/// Work buffers of [`match_sphere`], reused from sphere to sphere.
#[derive(Default)]
struct MatchScratch {
    pairs: Vec<(f64, usize, usize)>,
    dist: Vec<f64>,
    old_used: Vec<bool>,
    /// Per new contact, the old patch it continues.
    new_from: Vec<Option<usize>>,
}

/// Matches one sphere's new contacts to its old patches: candidate pairs are
/// those on the same feature or on owner triangles sharing a node, taken
/// nearest contact point first (ties by old, then new index), each patch and
/// contact used once. Fills `s.new_from` and `s.old_used`.
///
/// Fast path, same result: when the new contacts are on the old features in the
/// same order (the common case from one step to the next) and each same-feature
/// pair is strictly nearer than every other pair in its row and column, the
/// nearest-first greedy assigns exactly those pairs (the first off-diagonal pair
/// it could take would be preceded by the diagonal pairs of its row and column,
/// which use up its patch), so the sort is skipped.
fn match_sphere<H>(
    triangles: &[[u32; 3]],
    olds: &[ContactPatch<H>],
    news: &[(u32, MeshContact)],
    s: &mut MatchScratch,
) {
    let m = olds.len();
    let d = |a: usize, b: usize| (olds[a].contact.contact.point - news[b].1.contact.point).norm();
    if m == news.len()
        && olds
            .iter()
            .zip(news)
            .all(|(o, (_, n))| o.contact.key == n.key)
    {
        s.dist.clear();
        for a in 0..m {
            for b in 0..m {
                s.dist.push(d(a, b));
            }
        }
        let dist = &s.dist;
        let diagonal = (0..m).all(|a| {
            let daa = dist[a * m + a];
            (0..m).all(|b| b == a || (daa < dist[a * m + b] && daa < dist[b * m + a]))
        });
        if diagonal {
            s.old_used.clear();
            s.old_used.resize(m, true);
            s.new_from.clear();
            s.new_from.extend((0..m).map(Some));
            return;
        }
    }
    match_nearest_first(triangles, olds, news, s);
}

/// [`match_sphere`] without its fast path: every candidate pair sorted.
fn match_nearest_first<H>(
    triangles: &[[u32; 3]],
    olds: &[ContactPatch<H>],
    news: &[(u32, MeshContact)],
    s: &mut MatchScratch,
) {
    s.old_used.clear();
    s.old_used.resize(olds.len(), false);
    s.new_from.clear();
    s.new_from.resize(news.len(), None);
    let d = |a: usize, b: usize| (olds[a].contact.contact.point - news[b].1.contact.point).norm();
    s.pairs.clear();
    for (a, o) in olds.iter().enumerate() {
        let ot = triangles.get(o.contact.triangle as usize);
        for (b, (_, n)) in news.iter().enumerate() {
            let nt = &triangles[n.triangle as usize];
            let adjacent = o.contact.key == n.key || ot.is_some_and(|ot| share_node(ot, nt));
            if adjacent {
                s.pairs.push((d(a, b), a, b));
            }
        }
    }
    // (distance, a, b) is unique per pair: an unstable sort gives the same order.
    s.pairs
        .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    for &(_, a, b) in &s.pairs {
        if !s.old_used[a] && s.new_from[b].is_none() {
            s.old_used[a] = true;
            s.new_from[b] = Some(a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::broad_phase::BroadPhaseConfig;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Flat `nx` × `ny` grid of squares of side `h` in the plane z = 0, each split
    /// along alternating diagonals; interior nodes are moved in-plane by up to
    /// `jitter` × h so that edges are not axis-aligned.
    fn flat_mesh(
        nx: usize,
        ny: usize,
        h: f64,
        jitter: f64,
        seed: u64,
    ) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut nodes = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                let interior = i > 0 && j > 0 && i < nx && j < ny;
                let (dx, dy) = if interior {
                    (
                        rng.gen_range(-jitter..=jitter) * h,
                        rng.gen_range(-jitter..=jitter) * h,
                    )
                } else {
                    (0.0, 0.0)
                };
                nodes.push(Vector3::new(i as f64 * h + dx, j as f64 * h + dy, 0.0));
            }
        }
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        let mut tris = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                if (i + j) % 2 == 0 {
                    tris.push([a, b, c]);
                    tris.push([a, c, d]);
                } else {
                    tris.push([a, b, d]);
                    tris.push([b, c, d]);
                }
            }
        }
        (nodes, tris)
    }

    fn all(tris: &[[u32; 3]]) -> Vec<u32> {
        (0..tris.len() as u32).collect()
    }

    /// Slides a sphere along `path` in `steps` steps through the mesh, returning
    /// per step the contacts, and checks the tracker keeps one history.
    fn slide(
        nodes: &[Vector3<f64>],
        tris: &[[u32; 3]],
        radius: f64,
        path: &dyn Fn(f64) -> Vector3<f64>,
        steps: usize,
    ) -> (Vec<Vec<MeshContact>>, PatchUpdate) {
        let mut tracker: PatchTracker<u64> = PatchTracker::new();
        let mut total = PatchUpdate::default();
        let mut out = Vec::new();
        for k in 0..=steps {
            let c = path(k as f64 / steps as f64);
            let found =
                sphere_mesh_contacts(&c, radius, nodes, tris, &all(tris), &PatchConfig::default())
                    .unwrap();
            let detected: Vec<(u32, MeshContact)> = found.iter().map(|m| (0, *m)).collect();
            let u = tracker.update(tris, &detected).unwrap();
            for p in tracker.patches_mut() {
                if p.history == 0 {
                    // Stamp a new history with the step it was created at.
                    p.history = k as u64 + 1;
                }
            }
            total.created += u.created;
            total.continued += u.continued;
            total.migrated += u.migrated;
            total.broken += u.broken;
            if let Some(p) = tracker.patches().first() {
                assert_eq!(p.history, 1, "history restarted at step {k}");
            }
            out.push(found);
        }
        (out, total)
    }

    #[test]
    fn sliding_across_a_flat_two_triangle_mesh_gives_one_continuous_contact() {
        let nodes = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let tris = vec![[0, 1, 2], [0, 2, 3]];
        let r = 0.1;
        let depth = 0.01;
        // Crosses the shared diagonal 0-2, and once exactly through its midpoint.
        let path = |s: f64| Vector3::new(0.2 + 0.6 * s, 0.8 - 0.6 * s, r - depth);
        let (steps, total) = slide(&nodes, &tris, r, &path, 2000);
        let mut keys = std::collections::BTreeSet::new();
        for (k, found) in steps.iter().enumerate() {
            assert_eq!(found.len(), 1, "step {k}: {found:?}");
            let c = &found[0].contact;
            assert!(
                (c.overlap - depth).abs() <= 1e-15,
                "overlap {} at step {k}",
                c.overlap
            );
            assert!((c.normal - Vector3::z()).norm() <= 1e-13);
            keys.insert(found[0].key);
        }
        assert!(keys.contains(&FeatureKey::Face(0)) && keys.contains(&FeatureKey::Face(1)));
        assert!(
            keys.contains(&FeatureKey::Edge(0, 2)),
            "the midpoint is on the edge: {keys:?}"
        );
        assert_eq!(total.created, 1);
        assert_eq!(total.broken, 0);
        assert!(total.migrated >= 2);
    }

    #[test]
    fn sliding_over_a_many_triangle_strip_crosses_edges_and_vertices_with_one_contact() {
        let h = 0.01;
        let (nodes, tris) = flat_mesh(12, 4, h, 0.2, 7);
        let r = 0.004;
        let depth = 0.0005;
        // Along the strip, passing exactly over interior node (6, 2) and near others.
        let target = nodes[2 * 13 + 6];
        let start = Vector3::new(0.5 * h, 1.3 * h, 0.0);
        let path = |s: f64| {
            let p = if s < 0.5 {
                start + (target - start) * (2.0 * s)
            } else {
                target + (Vector3::new(11.5 * h, 2.9 * h, 0.0) - target) * (2.0 * s - 1.0)
            };
            Vector3::new(p.x, p.y, r - depth)
        };
        let (steps, total) = slide(&nodes, &tris, r, &path, 6000);
        let mut faces = std::collections::BTreeSet::new();
        let mut saw_vertex = false;
        for (k, found) in steps.iter().enumerate() {
            assert_eq!(found.len(), 1, "step {k}: {found:?}");
            let c = &found[0].contact;
            assert!(
                (c.overlap - depth).abs() <= 1e-15,
                "overlap {} at step {k}",
                c.overlap
            );
            assert!((c.normal - Vector3::z()).norm() <= 1e-12);
            match found[0].key {
                FeatureKey::Face(t) => {
                    faces.insert(t);
                }
                FeatureKey::Vertex(n) => {
                    assert_eq!(n, 2 * 13 + 6);
                    saw_vertex = true;
                }
                FeatureKey::Edge(..) => {}
            }
        }
        assert!(
            faces.len() >= 10,
            "the path should cross many triangles: {}",
            faces.len()
        );
        assert!(saw_vertex, "the path passes exactly over a node");
        assert_eq!((total.created, total.broken), (1, 0));
        assert!(total.migrated >= faces.len());
    }

    /// Two triangles sharing edge (0,1) along the x axis, folded about it so the
    /// faces make angle `fold` (rad) with the horizontal, up (`valley`, concave
    /// from above) or down (ridge, convex from above).
    fn folded_pair(fold: f64, valley: bool) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
        let z = if valley { fold.sin() } else { -fold.sin() };
        let nodes = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, fold.cos(), z),
            Vector3::new(0.5, -fold.cos(), z),
        ];
        (nodes, vec![[0, 1, 2], [1, 0, 3]])
    }

    #[test]
    fn ridge_gives_one_contact_with_continuous_overlap_and_normal() {
        let (nodes, tris) = folded_pair(0.3, false);
        let r = 0.1;
        let steps = 4000;
        let path = |s: f64| Vector3::new(0.5, -0.1 + 0.2 * s, 0.06);
        let (found, total) = slide(&nodes, &tris, r, &path, steps);
        let ds = 0.2 / steps as f64;
        let mut keys = std::collections::BTreeSet::new();
        for k in 0..found.len() {
            keys.insert(found[k][0].key);
            assert_eq!(found[k].len(), 1, "step {k}");
            if k > 0 {
                let (a, b) = (&found[k - 1][0].contact, &found[k][0].contact);
                // Distance to a convex set is 1-Lipschitz; the normal turns smoothly
                // around the edge (at most the step over the distance, plus a margin).
                assert!((a.overlap - b.overlap).abs() <= ds * (1.0 + 1e-9));
                assert!((a.normal - b.normal).norm() <= 2.0 * ds / b.distance);
            }
        }
        assert_eq!(keys.len(), 3, "face, edge, face: {keys:?}");
        assert_eq!((total.created, total.broken), (1, 0));
    }

    #[test]
    fn shallow_valley_gives_one_contact_continuous_overlap_and_bounded_normal_jump() {
        let fold = 0.05; // dihedral 180° - 2 × 2.9°: a coarse membrane facet crease
        let (nodes, tris) = folded_pair(fold, true);
        let r = 0.1;
        let steps = 4000;
        let path = |s: f64| Vector3::new(0.5, -0.2 + 0.4 * s, r - 0.02);
        let (found, total) = slide(&nodes, &tris, r, &path, steps);
        let ds = 0.4 / steps as f64;
        let mut max_turn = 0.0f64;
        for k in 0..found.len() {
            assert_eq!(
                found[k].len(),
                1,
                "one contact in the double-overlap band too, step {k}"
            );
            if k > 0 {
                let (a, b) = (&found[k - 1][0].contact, &found[k][0].contact);
                assert!(
                    (a.overlap - b.overlap).abs() <= ds * (1.0 + 1e-9),
                    "overlap jump at {k}"
                );
                max_turn = max_turn.max(a.normal.angle(&b.normal));
            }
        }
        assert!(
            max_turn > 0.0 && max_turn <= 2.0 * fold + 1e-12,
            "turn {max_turn}"
        );
        assert_eq!((total.created, total.broken), (1, 0));
    }

    #[test]
    fn grain_sliding_round_the_inside_of_a_coarse_membrane_cylinder_keeps_one_contact() {
        // Inside of a cylinder is concave as seen from the grains: every facet
        // crease has a band where both facets overlap the sphere.
        let (nt, nz, radius, height) = (24usize, 6usize, 0.1, 0.06);
        let mut nodes = Vec::new();
        for j in 0..=nz {
            for i in 0..nt {
                let a = i as f64 * std::f64::consts::TAU / nt as f64;
                nodes.push(Vector3::new(
                    radius * a.cos(),
                    radius * a.sin(),
                    height * j as f64 / nz as f64,
                ));
            }
        }
        let id = |i: usize, j: usize| (j * nt + i % nt) as u32;
        let mut tris = Vec::new();
        for j in 0..nz {
            for i in 0..nt {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let r = 0.005;
        // Centre 1 mm beyond touching the facet mid-planes.
        let rho = radius * (std::f64::consts::PI / nt as f64).cos() - r + 0.001;
        let steps = 6000;
        let path = |s: f64| {
            let a = 0.3 + 1.2 * s; // crosses several creases
            Vector3::new(rho * a.cos(), rho * a.sin(), 0.031 + 0.004 * s)
        };
        let (found, total) = slide(&nodes, &tris, r, &path, steps);
        let ds = (path(1.0) - path(0.0)).norm() / steps as f64 * 1.01;
        let crease = std::f64::consts::TAU / nt as f64;
        let mut max_turn = 0.0f64;
        let mut faces = std::collections::BTreeSet::new();
        for k in 0..found.len() {
            assert_eq!(found[k].len(), 1, "step {k}: {:?}", found[k]);
            faces.insert(found[k][0].triangle);
            if k > 0 {
                let (a, b) = (&found[k - 1][0].contact, &found[k][0].contact);
                assert!(
                    (a.overlap - b.overlap).abs() <= ds,
                    "overlap jump at step {k}"
                );
                max_turn = max_turn.max(a.normal.angle(&b.normal));
            }
        }
        assert!(faces.len() >= 4, "several facets crossed: {faces:?}");
        assert!(
            max_turn <= crease + 1e-9,
            "normal turned {max_turn} > crease {crease}"
        );
        assert_eq!((total.created, total.broken), (1, 0));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// On a randomly wrinkled sheet: keys are unique, the deepest overlap of
        /// any triangle is kept, and a flat sheet never gives two contacts.
        #[test]
        fn dedup_keeps_the_deepest_contact_and_unique_keys(
            seed in 0u64..1000,
            wrinkle in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..0.004f64],
            cx in 0.005..0.055f64,
            cy in 0.005..0.055f64,
            cz in -0.006..0.006f64,
            r in 0.002..0.012f64,
        ) {
            let (mut nodes, tris) = flat_mesh(6, 6, 0.01, 0.25, seed);
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
            for v in &mut nodes {
                v.z = rng.gen_range(-1.0..=1.0) * wrinkle;
            }
            let c = Vector3::new(cx, cy, cz);
            let found = sphere_mesh_contacts(&c, r, &nodes, &tris, &all(&tris), &PatchConfig::default()).unwrap();
            let deepest = tris
                .iter()
                .filter_map(|t| {
                    let x = t.map(|k| nodes[k as usize]);
                    crate::sphere_triangle::sphere_triangle(&c, r, &x).unwrap().map(|m| m.overlap)
                })
                .fold(None, |a: Option<f64>, o| Some(a.map_or(o, |a| a.max(o))));
            let kept = found.iter().map(|m| m.contact.overlap).fold(None, |a: Option<f64>, o| Some(a.map_or(o, |a| a.max(o))));
            match (deepest, kept) {
                (None, None) => {}
                (Some(d), Some(k)) => proptest::prop_assert!((d - k).abs() <= 1e-15 * r, "deepest {} kept {}", d, k),
                other => proptest::prop_assert!(false, "{:?}", other),
            }
            for w in found.windows(2) {
                proptest::prop_assert!(w[0].key < w[1].key);
            }
            for m in &found {
                let ids = tris[m.triangle as usize];
                proptest::prop_assert_eq!(m.key, FeatureKey::from_local(m.triangle, ids, m.contact.feature));
            }
            if wrinkle == 0.0 && cz.abs() > 1e-9 {
                proptest::prop_assert!(found.len() <= 1, "{:?}", found);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(500))]

        /// Centres within round-off of an interior node or a point of an
        /// interior edge of a flat, jittered mesh: always exactly one contact,
        /// at the exact depth.
        #[test]
        fn exactly_one_contact_at_round_off_distance_from_edges_and_vertices(
            seed in 0u64..200,
            node in 0usize..25,
            t in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..1.0f64],
            neighbour in 0usize..6,
            dx in -1e-13..1e-13f64,
            dy in -1e-13..1e-13f64,
        ) {
            let (nodes, tris) = flat_mesh(6, 6, 0.01, 0.25, seed);
            // Interior nodes are (i, j) with 1 <= i, j <= 5.
            let (i, j) = (1 + node % 5, 1 + node / 5);
            let a = (j * 7 + i) as u32;
            let ring: Vec<u32> = tris
                .iter()
                .filter(|t| t.contains(&a))
                .flat_map(|t| t.iter().copied())
                .filter(|&b| b != a)
                .collect();
            let b = ring[neighbour % ring.len()];
            let p = nodes[a as usize] * (1.0 - t) + nodes[b as usize] * t;
            let (r, depth) = (0.003, 2e-4);
            let c = Vector3::new(p.x + dx, p.y + dy, r - depth);
            let found = sphere_mesh_contacts(&c, r, &nodes, &tris, &all(&tris), &PatchConfig::default()).unwrap();
            proptest::prop_assert_eq!(found.len(), 1, "{:?}", found);
            proptest::prop_assert!((found[0].contact.overlap - depth).abs() <= 1e-15);
        }
    }

    #[test]
    fn a_sharp_groove_gives_two_contacts() {
        // 90° V groove: the faces are separate supports.
        let (nodes, tris) = folded_pair(std::f64::consts::FRAC_PI_4, true);
        let c = Vector3::new(0.5, 0.0, 0.1);
        let found =
            sphere_mesh_contacts(&c, 0.1, &nodes, &tris, &[1, 0, 1], &PatchConfig::default())
                .unwrap();
        assert_eq!(found.len(), 2);
        assert_eq!(found[0].key, FeatureKey::Face(0));
        assert_eq!(found[1].key, FeatureKey::Face(1));
        let expected = 0.1 - 0.1 * std::f64::consts::FRAC_1_SQRT_2;
        for m in &found {
            assert!((m.contact.overlap - expected).abs() < 1e-15);
        }
        // With a wide patch angle they merge into one.
        let wide = PatchConfig {
            max_normal_angle: 2.0,
        };
        assert_eq!(
            sphere_mesh_contacts(&c, 0.1, &nodes, &tris, &[0, 1], &wide)
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn apex_of_a_convex_fan_is_one_vertex_contact_owned_by_the_lowest_triangle() {
        // Six triangles around node 0 at the apex of a low pyramid.
        let mut nodes = vec![Vector3::new(0.0, 0.0, 0.1)];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::TAU / 6.0;
            nodes.push(Vector3::new(a.cos(), a.sin(), 0.0));
        }
        let tris: Vec<[u32; 3]> = (0..6).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let c = Vector3::new(0.0, 0.0, 0.15);
        let found = sphere_mesh_contacts(
            &c,
            0.06,
            &nodes,
            &tris,
            &[5, 3, 1, 0, 2, 4],
            &PatchConfig::default(),
        )
        .unwrap();
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].key, FeatureKey::Vertex(0));
        assert_eq!(found[0].triangle, 0);
        assert_eq!(found[0].contact.barycentric, [1.0, 0.0, 0.0]);
        assert!((found[0].contact.overlap - 0.01).abs() < 1e-15);
    }

    #[test]
    fn result_does_not_depend_on_candidate_order() {
        let (nodes, tris) = flat_mesh(6, 6, 0.01, 0.25, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let c = Vector3::new(
                rng.gen_range(0.0..0.06),
                rng.gen_range(0.0..0.06),
                rng.gen_range(-0.004..0.004),
            );
            let mut cand = all(&tris);
            let a = sphere_mesh_contacts(&c, 0.005, &nodes, &tris, &cand, &PatchConfig::default())
                .unwrap();
            for i in (1..cand.len()).rev() {
                cand.swap(i, rng.gen_range(0..=i));
            }
            let b = sphere_mesh_contacts(&c, 0.005, &nodes, &tris, &cand, &PatchConfig::default())
                .unwrap();
            assert_eq!(a, b);
            // A flat sheet is one patch per side.
            assert!(a.len() <= 1);
        }
    }

    #[test]
    fn all_spheres_pass_is_bitwise_identical_on_1_and_4_threads() {
        let (mut nodes, tris) = flat_mesh(20, 20, 0.01, 0.25, 5);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for v in &mut nodes {
            v.z = rng.gen_range(-0.002..0.002); // a wrinkled sheet
        }
        let centres: Vec<Vector3<f64>> = (0..400)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(0.0..0.2),
                    rng.gen_range(0.0..0.2),
                    rng.gen_range(-0.006..0.006),
                )
            })
            .collect();
        let radii: Vec<f64> = (0..400).map(|_| rng.gen_range(0.002..0.008)).collect();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
                    bp.update(&centres, &radii, &nodes, &tris).unwrap();
                    mesh_contacts_all(
                        &centres,
                        &radii,
                        &nodes,
                        &tris,
                        &bp,
                        &PatchConfig::default(),
                    )
                    .unwrap()
                })
        };
        let one = run(1);
        let four = run(4);
        assert!(
            one.len() > 100,
            "scene should have many contacts: {}",
            one.len()
        );
        assert_eq!(one.len(), four.len());
        for (a, b) in one.iter().zip(&four) {
            assert_eq!(a.0, b.0);
            assert_eq!(a.1.key, b.1.key);
            assert_eq!(
                a.1.contact.point.map(f64::to_bits),
                b.1.contact.point.map(f64::to_bits)
            );
            assert_eq!(a.1.contact.overlap.to_bits(), b.1.contact.overlap.to_bits());
        }
    }

    #[test]
    fn all_spheres_pass_equals_the_single_sphere_function_bitwise() {
        // The all-spheres pass shares per-triangle data of the reach bound and
        // work buffers between spheres; the single-sphere function computes
        // everything afresh. Same contacts, same bits.
        let (mut nodes, tris) = flat_mesh(12, 12, 0.01, 0.25, 8);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for v in &mut nodes {
            v.z = rng.gen_range(-0.002..0.002);
        }
        let centres: Vec<Vector3<f64>> = (0..600)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(0.0..0.12),
                    rng.gen_range(0.0..0.12),
                    rng.gen_range(-0.005..0.005),
                )
            })
            .collect();
        let radii: Vec<f64> = (0..600).map(|_| rng.gen_range(0.002..0.005)).collect();
        let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
        bp.update(&centres, &radii, &nodes, &tris).unwrap();
        // Enough pairs for the shared per-triangle path.
        assert!(bp.pair_count() >= tris.len(), "{}", bp.pair_count());
        let cfg = PatchConfig::default();
        let all = mesh_contacts_all(&centres, &radii, &nodes, &tris, &bp, &cfg).unwrap();
        let mut one_by_one = Vec::new();
        for i in 0..centres.len() {
            let cand = bp.candidates(i);
            if !cand.is_empty() {
                let found =
                    sphere_mesh_contacts(&centres[i], radii[i], &nodes, &tris, cand, &cfg).unwrap();
                one_by_one.extend(found.into_iter().map(|c| (i as u32, c)));
            }
        }
        assert!(all.len() > 200, "{}", all.len());
        assert_eq!(all.len(), one_by_one.len());
        for (a, b) in all.iter().zip(&one_by_one) {
            assert_eq!((a.0, a.1.key, a.1.triangle), (b.0, b.1.key, b.1.triangle));
            assert_eq!(
                a.1.contact.point.map(f64::to_bits),
                b.1.contact.point.map(f64::to_bits)
            );
            assert_eq!(
                a.1.contact.normal.map(f64::to_bits),
                b.1.contact.normal.map(f64::to_bits)
            );
            assert_eq!(a.1.contact.overlap.to_bits(), b.1.contact.overlap.to_bits());
        }
    }

    #[test]
    fn tracker_in_chunks_on_any_thread_count_equals_matching_one_sphere_at_a_time() {
        // 2,000 spheres on a wrinkled sheet (several 512-contact chunks), moved twice by
        // up to 0.8 mm (patches continue, migrate, appear and break); the tracker's
        // chunked parallel update, on 1 and 4 threads, against a plain loop that
        // matches each sphere on its own with the full nearest-first sort.
        let (mut nodes, tris) = flat_mesh(20, 20, 0.01, 0.25, 8);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for v in &mut nodes {
            v.z = rng.gen_range(-0.002..0.002);
        }
        let radii: Vec<f64> = (0..2000).map(|_| rng.gen_range(0.002..0.004)).collect();
        let mut centres: Vec<Vector3<f64>> = (0..2000)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(0.0..0.2),
                    rng.gen_range(0.0..0.2),
                    rng.gen_range(-0.003..0.003),
                )
            })
            .collect();
        let cfg = PatchConfig::default();
        let mut frames = Vec::new();
        for _ in 0..3 {
            let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
            bp.update(&centres, &radii, &nodes, &tris).unwrap();
            frames.push(mesh_contacts_all(&centres, &radii, &nodes, &tris, &bp, &cfg).unwrap());
            for c in &mut centres {
                for a in 0..3 {
                    c[a] += rng.gen_range(-8e-4..8e-4);
                }
            }
        }
        assert!(frames[0].len() > 1500, "{} contacts", frames[0].len());
        let reference = || {
            let mut patches: Vec<ContactPatch<u32>> = Vec::new();
            let mut summaries = Vec::new();
            let mut next = 1u32;
            for found in &frames {
                let mut s = PatchUpdate::default();
                let mut out = Vec::new();
                let mut scratch = MatchScratch::default();
                let spheres: std::collections::BTreeSet<u32> = patches
                    .iter()
                    .map(|p| p.sphere)
                    .chain(found.iter().map(|f| f.0))
                    .collect();
                for sphere in spheres {
                    let olds: Vec<_> = patches
                        .iter()
                        .filter(|p| p.sphere == sphere)
                        .cloned()
                        .collect();
                    let news: Vec<_> = found.iter().filter(|f| f.0 == sphere).copied().collect();
                    match_nearest_first(&tris, &olds, &news, &mut scratch);
                    for (b, (_, c)) in news.iter().enumerate() {
                        let history = match scratch.new_from[b] {
                            Some(a) if olds[a].contact.key == c.key => {
                                s.continued += 1;
                                olds[a].history
                            }
                            Some(a) => {
                                s.migrated += 1;
                                olds[a].history
                            }
                            None => {
                                s.created += 1;
                                0
                            }
                        };
                        out.push(ContactPatch {
                            sphere,
                            contact: *c,
                            history,
                        });
                    }
                    s.broken += scratch.old_used.iter().filter(|u| !**u).count();
                }
                // A distinct history per patch, so that a wrong carry shows.
                for p in &mut out {
                    p.history = p.history * 7 + next;
                    next += 1;
                }
                patches = out;
                summaries.push(s);
            }
            (patches, summaries)
        };
        let tracked = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut t: PatchTracker<u32> = PatchTracker::new();
                let mut summaries = Vec::new();
                let mut next = 1u32;
                for found in &frames {
                    summaries.push(t.update(&tris, found).unwrap());
                    for p in t.patches_mut() {
                        p.history = p.history * 7 + next;
                        next += 1;
                    }
                }
                (t.patches().to_vec(), summaries)
            })
        };
        let (want, want_s) = reference();
        assert!(
            want_s[1].migrated + want_s[1].broken + want_s[1].created > 20,
            "{want_s:?}"
        );
        for threads in [1, 4] {
            let (got, got_s) = tracked(threads);
            assert_eq!(got_s, want_s, "{threads} threads");
            assert_eq!(got, want, "{threads} threads");
        }
    }

    #[test]
    fn tracker_keeps_each_spheres_history_when_others_appear_and_vanish() {
        let (nodes, tris) = flat_mesh(8, 2, 0.01, 0.0, 0);
        let cfg = PatchConfig::default();
        let detect = |spheres: &[(u32, f64)]| -> Vec<(u32, MeshContact)> {
            spheres
                .iter()
                .flat_map(|&(s, x)| {
                    let c = Vector3::new(x, 0.01, 0.0019);
                    sphere_mesh_contacts(&c, 0.002, &nodes, &tris, &all(&tris), &cfg)
                        .unwrap()
                        .into_iter()
                        .map(move |m| (s, m))
                })
                .collect()
        };
        let mut tracker: PatchTracker<u32> = PatchTracker::new();
        let u = tracker
            .update(&tris, &detect(&[(0, 0.005), (2, 0.055)]))
            .unwrap();
        assert_eq!(
            u,
            PatchUpdate {
                created: 2,
                ..Default::default()
            }
        );
        for p in tracker.patches_mut() {
            p.history = 100 + p.sphere;
        }
        // Sphere 1 appears between them, all move a little (0 and 2 across edges).
        let u = tracker
            .update(&tris, &detect(&[(0, 0.0105), (1, 0.03), (2, 0.0495)]))
            .unwrap();
        assert_eq!((u.created, u.broken, u.continued + u.migrated), (1, 0, 2));
        let h: Vec<(u32, u32)> = tracker
            .patches()
            .iter()
            .map(|p| (p.sphere, p.history))
            .collect();
        assert_eq!(h, vec![(0, 100), (1, 0), (2, 102)]);
        // Sphere 0 leaves the sheet; the others stay.
        let u = tracker
            .update(&tris, &detect(&[(1, 0.031), (2, 0.049)]))
            .unwrap();
        assert_eq!((u.created, u.broken), (0, 1));
        let h: Vec<(u32, u32)> = tracker
            .patches()
            .iter()
            .map(|p| (p.sphere, p.history))
            .collect();
        assert_eq!(h, vec![(1, 0), (2, 102)]);
        // A sphere that jumps far (not adjacent) starts a fresh history.
        let u = tracker
            .update(&tris, &detect(&[(1, 0.031), (2, 0.005)]))
            .unwrap();
        assert_eq!((u.created, u.broken), (1, 1));
        assert_eq!(tracker.patches()[1].history, 0);
    }

    #[test]
    fn contacts_do_not_depend_on_when_the_broad_phase_was_built() {
        // So a resumed run need not checkpoint the broad phase: old (valid)
        // lists and fresh lists give the same bits.
        let (mut nodes, tris) = flat_mesh(16, 16, 0.01, 0.25, 4);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for v in &mut nodes {
            v.z = rng.gen_range(-0.002..0.002);
        }
        let centres: Vec<Vector3<f64>> = (0..300)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(0.0..0.16),
                    rng.gen_range(0.0..0.16),
                    rng.gen_range(-0.006..0.006),
                )
            })
            .collect();
        let radii: Vec<f64> = (0..300).map(|_| rng.gen_range(0.002..0.006)).collect();
        let cfg = BroadPhaseConfig {
            skin: 0.002,
            cell_size: None,
        };
        let mut old = GridBroadPhase::new(cfg).unwrap();
        old.update(&centres, &radii, &nodes, &tris).unwrap();
        let moved_c: Vec<_> = centres
            .iter()
            .map(|c| c + Vector3::new(0.0006, -0.0004, 0.0003))
            .collect();
        let moved_n: Vec<_> = nodes
            .iter()
            .map(|v| v + Vector3::new(0.0, 0.0, 0.0009))
            .collect();
        assert!(!old.update(&moved_c, &radii, &moved_n, &tris).unwrap());
        let mut fresh = GridBroadPhase::new(cfg).unwrap();
        fresh.update(&moved_c, &radii, &moved_n, &tris).unwrap();
        assert!(
            old.pair_count() != fresh.pair_count(),
            "the lists themselves differ"
        );
        let a = mesh_contacts_all(
            &moved_c,
            &radii,
            &moved_n,
            &tris,
            &old,
            &PatchConfig::default(),
        )
        .unwrap();
        let b = mesh_contacts_all(
            &moved_c,
            &radii,
            &moved_n,
            &tris,
            &fresh,
            &PatchConfig::default(),
        )
        .unwrap();
        assert!(a.len() > 50);
        assert_eq!(a, b);
    }

    #[test]
    fn configs_and_tracker_round_trip_through_json_bitwise() {
        let (nodes, tris) = flat_mesh(2, 2, 0.01, 0.25, 1);
        let c = Vector3::new(0.0103, 0.0071, 0.0019);
        let found = sphere_mesh_contacts(
            &c,
            0.002,
            &nodes,
            &tris,
            &all(&tris),
            &PatchConfig::default(),
        )
        .unwrap();
        let mut tracker: PatchTracker<[f64; 3]> = PatchTracker::new();
        tracker
            .update(&tris, &found.iter().map(|m| (0, *m)).collect::<Vec<_>>())
            .unwrap();
        tracker.patches_mut()[0].history = [0.1, -1.0 / 3.0, 2e-300];
        let json = serde_json::to_string(&tracker).unwrap();
        let back: PatchTracker<[f64; 3]> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, tracker);
        let p = back.patches()[0].contact.contact.point;
        assert_eq!(
            p.map(f64::to_bits),
            tracker.patches()[0].contact.contact.point.map(f64::to_bits)
        );
        let cfg = PatchConfig {
            max_normal_angle: 0.3,
        };
        assert_eq!(
            serde_json::from_str::<PatchConfig>(&serde_json::to_string(&cfg).unwrap()).unwrap(),
            cfg
        );
        let bp = BroadPhaseConfig {
            skin: 2e-3,
            cell_size: Some(0.01),
        };
        assert_eq!(
            serde_json::from_str::<BroadPhaseConfig>(&serde_json::to_string(&bp).unwrap()).unwrap(),
            bp
        );
    }

    #[test]
    fn bad_inputs_return_named_errors() {
        let (nodes, tris) = flat_mesh(1, 1, 1.0, 0.0, 0);
        let c = Vector3::new(0.5, 0.5, 0.0);
        let cfg = PatchConfig::default();
        assert!(matches!(
            sphere_mesh_contacts(&c, 0.1, &nodes, &tris, &[7], &cfg),
            Err(CouplingError::TriangleIndexOutOfRange { triangle: 7, .. })
        ));
        let bad_tris = vec![[0, 1, 9]];
        assert!(matches!(
            sphere_mesh_contacts(&c, 0.1, &nodes, &bad_tris, &[0], &cfg),
            Err(CouplingError::NodeIndexOutOfRange { node: 9, .. })
        ));
        assert!(matches!(
            sphere_mesh_contacts(
                &c,
                0.1,
                &nodes,
                &tris,
                &[0],
                &PatchConfig {
                    max_normal_angle: 4.0
                }
            ),
            Err(CouplingError::InvalidConfig { .. })
        ));
        // Lists built, then the sphere moved by more than half the skin.
        let mut bp = GridBroadPhase::new(BroadPhaseConfig {
            skin: 0.01,
            cell_size: None,
        })
        .unwrap();
        bp.update(&[c], &[0.1], &nodes, &tris).unwrap();
        let moved = [c + Vector3::new(0.0, 0.0, 0.006)];
        assert!(matches!(
            mesh_contacts_all(&moved, &[0.1], &nodes, &tris, &bp, &cfg),
            Err(CouplingError::StaleBroadPhase { displacement, .. }) if (displacement - 0.006).abs() < 1e-12
        ));
        let fewer_nodes = &nodes[..3];
        assert!(matches!(
            mesh_contacts_all(&[c], &[0.1], fewer_nodes, &tris[..0], &bp, &cfg),
            Err(CouplingError::LengthMismatch { .. })
        ));
        let mut tracker: PatchTracker<()> = PatchTracker::new();
        let m = sphere_mesh_contacts(&c, 0.1, &nodes, &tris, &[0, 1], &cfg).unwrap()[0];
        assert!(matches!(
            tracker.update(&tris, &[(1, m), (0, m)]),
            Err(CouplingError::InvalidConfig { .. })
        ));
    }

    proptest::proptest! {
        #[test]
        fn tracker_fast_path_matches_like_the_full_nearest_first_sort(
            keys in proptest::collection::vec(0u32..6, 1..7),
            points in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 7),
            moves in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 7),
            scale in proptest::prop_oneof![proptest::strategy::Just(1e-6), proptest::strategy::Just(0.3), proptest::strategy::Just(2.0)],
        ) {
            // Six triangles of a fan round node 0 (all adjacent), features on
            // them; points far apart or close, moved a little or a lot.
            let tris: Vec<[u32; 3]> = (0..6).map(|t| [0, t + 1, (t + 1) % 6 + 1]).collect();
            let contact = |t: u32, p: (f64, f64, f64)| MeshContact {
                key: FeatureKey::Face(t),
                triangle: t,
                contact: SphereTriangleContact {
                    point: Vector3::new(p.0, p.1, p.2),
                    normal: Vector3::z(),
                    overlap: 1e-4,
                    distance: 1e-3,
                    feature: Feature::Face,
                    barycentric: [1.0 / 3.0; 3],
                },
            };
            let mut keys = keys;
            keys.sort_unstable();
            keys.dedup();
            let olds: Vec<ContactPatch<u32>> = keys
                .iter()
                .zip(&points)
                .map(|(&t, &p)| ContactPatch { sphere: 0, contact: contact(t, p), history: t })
                .collect();
            let news: Vec<(u32, MeshContact)> = keys
                .iter()
                .zip(points.iter().zip(&moves))
                .map(|(&t, (p, m))| {
                    (0, contact(t, (p.0 + scale * m.0, p.1 + scale * m.1, p.2 + scale * m.2)))
                })
                .collect();
            let (mut fast, mut full) = (MatchScratch::default(), MatchScratch::default());
            match_sphere(&tris, &olds, &news, &mut fast);
            match_nearest_first(&tris, &olds, &news, &mut full);
            proptest::prop_assert_eq!(&fast.new_from, &full.new_from);
            proptest::prop_assert_eq!(&fast.old_used, &full.old_used);
        }
    }
}
