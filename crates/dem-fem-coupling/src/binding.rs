//! The binding to dem-core and cst-membrane: sphere–membrane contact forces for
//! one step, on the particles (through dem-core's [`ForceSink`]) and on the
//! membrane nodes (a force array for [`cst_membrane::Membrane::step`]).
//!
//! [`MembraneContacts`] does one step's work for any node positions and
//! velocities (a plain slice API, so a flat test patch and the triaxial
//! cylinder use the same code); [`CoupledMembrane`] owns a
//! [`cst_membrane::Membrane`] next to it and is a dem-core [`ExternalBody`], so
//! `World::step_with` advances grains and membrane together.
//!
//! # Order within a step (central difference for both)
//! Positions of grains and nodes are at time t, velocities at t − dt/2.
//! 1. Detect (broad + narrow + patch tracker; the shear spring, a dem-core
//!    [`ContactHistory`], lives in the tracker and follows the grain from
//!    triangle to triangle). A frictionless law keeps no spring
//!    ([`ContactLaw::carries_history`] false): then the contacts start from a
//!    fresh history every step and the tracker's matching is skipped (the same
//!    forces, tested).
//! 2. Per patch, dem-core's [`surface_contact`] with the membrane law (R2 = 0,
//!    sliding friction μ of the law, **no rolling resistance**, paper 3.1), with
//!    the surface velocity interpolated from the owner triangle's node
//!    velocities at the contact's barycentric coordinates.
//! 3. The grain receives the force F and its moment about its centre; the
//!    membrane receives −F applied at the law's contact point p, i.e. −F at the
//!    triangle point c plus the couple (p − c) × (−F), spread over the three
//!    nodes by the closed-form 9-equation scheme ([`crate::nodal_forces`]).
//!    So forces on grains and nodes sum to zero and their moments about any
//!    point cancel, to round-off (tested).
//! 4. Grains integrate (dem-core), then the membrane steps with the nodal
//!    forces (cst-membrane), both with the same dt.
//!
//! # Grains passing through
//! Each triangle's right-hand normal (node order) tells the two sides apart;
//! [`GrainSide`] says on which side the grains live (for cst-membrane's cylinder,
//! whose normals point outwards, [`GrainSide::Negative`]). A face contact whose grain
//! centre lies on the other side of its owner triangle is one of three things:
//! - **a grain crossing the sheet**, when its overlap is at least half its radius: the
//!   centre moves a tiny fraction of a radius per step, so a grain that crosses a face is
//!   met within a step of the crossing, pressed into the membrane by about its whole
//!   radius. Reported as [`CouplingError::GrainPassedThrough`], never resolved silently.
//!   (Edge and vertex contacts are not checked: at a fold where the membrane turns by more
//!   than 90 degrees the centre can be in front of the owner triangle's plane while inside
//!   the membrane; a grain that really crosses the sheet does so through some face.)
//! - **shielded**, when the overlap is smaller and the same grain touches the membrane on
//!   the right side at least as deeply elsewhere: the far wall of a fold or pocket narrower
//!   than a grain radius, which the grain reaches only *through* the near wall. No force
//!   ([`MembraneContacts::shielded_contacts`]).
//! - **reversed**, otherwise: a grain lightly touching a triangle that the membrane turned
//!   over (an element folded or inverted where the latex, which has no bending stiffness,
//!   wraps round a grain; seen on a loose sample shrinking under the membrane, where the
//!   membrane's axial shortening buckles it). The contact force acts along the geometric
//!   normal from the contact point to the centre, which does not depend on the triangle's
//!   orientation, so the contact is kept as is ([`MembraneContacts::reversed_contacts`]).
//!
//! # Critical time step
//! [`CoupledMembrane::stable_time_step_with`] (with
//! [`MembraneContacts::node_time_step`]): Gershgorin row sums of the contact
//! springs ([`crate::stability`]) against the lumped node masses, combined with
//! the membrane element limit from cst-membrane (wave speed and element size)
//! and with the grains' own limit. The node masses are tiny for a latex
//! membrane (≈ 1e−8 kg per node for 5 mm elements of 0.3 mm latex) against the
//! grain–shell springs (≈ 3e6 N/m for a 2 mm grain with Table 1's E_mod), so the
//! contact limit on the nodes sets the step unless the membrane mass is scaled
//! up: [`cst_membrane::MembraneConfig::mass_scale`] is that knob (dt grows as
//! its square root; the membrane carries no load by inertia in a quasi-static
//! test, so a scale of 1e3–1e5 leaves the statics unchanged).

use cst_membrane::Membrane;
use dem_core::law::{surface_contact, SphereState};
use dem_core::{BodyEnergy, ContactHistory, ContactLaw, ExternalBody, ForceSink, Particles};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::detector::{DetectorConfig, MeshContactDetector};
use crate::error::CouplingError;
use crate::kinematics::interpolate_velocity;
use crate::mesh_contacts::{
    cuts_at_sphere_boundaries, split_at_cuts, ContactPatch, FeatureKey, PatchUpdate,
};
use crate::nodal_forces::nodal_forces_at_barycentric;
use crate::stability::contact_time_step;

/// On which side of the triangles' right-hand normals the grains live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GrainSide {
    /// Behind the normals: inside cst-membrane's cylinder (outward normals).
    #[default]
    Negative,
    /// In front of the normals.
    Positive,
    /// Either side (no pass-through check; an open sheet touched from both sides).
    Either,
}

/// Settings of a [`MembraneContacts`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CouplingConfig {
    /// Broad phase (skin, cell size) and patch grouping.
    pub detector: DetectorConfig,
    /// Side of the membrane where the grains must stay.
    pub grain_side: GrainSide,
}

/// One sphere–membrane contact of the last step, as plain data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MembraneContactRecord {
    /// Particle index.
    pub sphere: u32,
    /// Owner triangle.
    pub triangle: u32,
    /// Barycentric coordinates of the contact point on it (dimensionless).
    pub barycentric: [f64; 3],
    /// Closest point of the membrane to the grain centre, m.
    pub point: Vector3<f64>,
    /// Grain centre, m.
    pub centre: Vector3<f64>,
    /// Unit normal from the membrane towards the grain centre.
    pub normal: Vector3<f64>,
    /// Overlap, m (> 0).
    pub overlap: f64,
    /// Force of the membrane on the grain, N (the membrane receives the opposite).
    pub force_on_sphere: Vector3<f64>,
    /// Magnitude of the normal force, N, compression positive.
    pub normal_force: f64,
    /// Larger of the normal and shear spring stiffness, N/m (for the time step).
    pub stiffness: f64,
}

/// One patch's contribution to a step, computed in parallel.
struct PatchOut {
    /// Elastic energy of a history dropped because the contact opened, J.
    lost: f64,
    hit: Option<PatchHit>,
}

struct PatchHit {
    torque: Vector3<f64>,
    ids: [u32; 3],
    nodal: [Vector3<f64>; 3],
    dissipated: f64,
    stored: f64,
    record: MembraneContactRecord,
}

/// Sphere–membrane contacts with their histories and the nodal forces of the
/// last step. Generic over dem-core's contact law `L`; pass the membrane's own
/// law (R2 = 0 is applied here; friction is the law's μ; it must have no
/// rolling stiffness).
///
/// Serde: everything (law, detector with its broad phase and shear histories,
/// the last step's nodal forces, contact records, update summary and energy
/// accumulators). The records are not scratch: the next step's time-step limit
/// is computed from them before the contacts are found again.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MembraneContacts<L> {
    law: L,
    config: CouplingConfig,
    triangles: Vec<[u32; 3]>,
    detector: MeshContactDetector<ContactHistory>,
    node_forces: Vec<Vector3<f64>>,
    records: Vec<MembraneContactRecord>,
    last_update: PatchUpdate,
    energy: BodyEnergy,
    /// Shielded and reversed contacts of the last step (module docs, "Grains passing
    /// through").
    #[serde(default)]
    shielded: usize,
    #[serde(default)]
    reversed: usize,
}

impl<L: ContactLaw> MembraneContacts<L> {
    /// Contacts for a mesh with connectivity `triangles` (node indices) and
    /// `node_count` nodes, with contact law `law`.
    ///
    /// # Errors
    /// [`CouplingError::InvalidConfig`] for a bad detector setting or an invalid
    /// law (dem-core's message in the reason is lost: the name is the law's),
    /// [`CouplingError::RollingResistanceNotAllowed`] if the law has rolling
    /// stiffness against a shell, [`CouplingError::NodeIndexOutOfRange`] for a
    /// triangle naming a node ≥ `node_count` or beyond `u32`.
    pub fn new(
        law: L,
        config: CouplingConfig,
        triangles: &[[usize; 3]],
        node_count: usize,
    ) -> Result<Self, CouplingError> {
        if let Err(e) = law.validate() {
            return Err(match e {
                dem_core::Error::InvalidParameter { name, value, .. } => {
                    CouplingError::InvalidConfig {
                        name,
                        value,
                        reason: "rejected by the contact law's own validation",
                    }
                }
                other => CouplingError::Engine(other.to_string()),
            });
        }
        let rolling = law.stiffness(1.0, 0.0).rolling;
        if rolling != 0.0 {
            return Err(CouplingError::RollingResistanceNotAllowed { rolling });
        }
        let mut tris = Vec::with_capacity(triangles.len());
        for (t, ids) in triangles.iter().enumerate() {
            let mut out = [0u32; 3];
            for k in 0..3 {
                let id = ids[k];
                if id >= node_count || id > u32::MAX as usize {
                    return Err(CouplingError::NodeIndexOutOfRange {
                        triangle: t,
                        node: id.min(u32::MAX as usize) as u32,
                        node_count,
                    });
                }
                out[k] = id as u32;
            }
            tris.push(out);
        }
        Ok(Self {
            law,
            config,
            triangles: tris,
            detector: MeshContactDetector::new(config.detector)?,
            node_forces: vec![Vector3::zeros(); node_count],
            records: Vec::new(),
            last_update: PatchUpdate::default(),
            energy: BodyEnergy::default(),
            shielded: 0,
            reversed: 0,
        })
    }

    /// Face contacts of the last step on the wrong side of their triangle, shallower than
    /// half the grain radius and shielded by a deeper right-side contact of the same grain
    /// (the far wall of a fold or pocket; module docs). They carry no force.
    pub fn shielded_contacts(&self) -> usize {
        self.shielded
    }

    /// Face contacts of the last step on the wrong side of their triangle, shallower than
    /// half the grain radius and not shielded: a triangle the membrane turned over, touched
    /// from the grains' side (module docs). They carry their force as any contact.
    pub fn reversed_contacts(&self) -> usize {
        self.reversed
    }

    /// The contact law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The configuration.
    pub fn config(&self) -> &CouplingConfig {
        &self.config
    }

    /// Connectivity as used by the detector.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Forces on the membrane nodes of the last [`compute`](Self::compute), N
    /// (one per node; the reactions of the grain contacts).
    pub fn node_forces(&self) -> &[Vector3<f64>] {
        &self.node_forces
    }

    /// Contacts of the last [`compute`](Self::compute), sorted by (sphere, feature).
    pub fn contacts(&self) -> &[MembraneContactRecord] {
        &self.records
    }

    /// What the patch tracker did at the last step (created, migrated, broken).
    /// All zeros when the law keeps no history (`ContactLaw::carries_history`
    /// false, e.g. a frictionless membrane): then nothing is tracked, each step's
    /// contacts start from a default history.
    pub fn last_update(&self) -> PatchUpdate {
        self.last_update
    }

    /// The detector (broad-phase statistics, patches with their histories).
    pub fn detector(&self) -> &MeshContactDetector<ContactHistory> {
        &self.detector
    }

    /// Energy in the membrane contacts: stored elastic (normal and shear
    /// springs, J), cumulative friction dissipation (J). No work input (the
    /// membrane's own energy is cst-membrane's).
    pub fn energy(&self) -> BodyEnergy {
        self.energy
    }

    /// One step of contact forces. `particles` gives grain positions (time t)
    /// and velocities; `nodes` (m) and `node_velocities` (m/s) the membrane at
    /// the same instant; `dt` (s) the step. Adds the forces and moments on the
    /// grains to `sink` and returns the nodal forces (N) for the membrane step.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] for slices of the wrong length,
    /// [`CouplingError::GrainPassedThrough`], the detector's errors (degenerate
    /// triangle, non-finite positions), [`CouplingError::Engine`] if dem-core
    /// refuses a force. On error the sink may have received part of the forces
    /// and the shear histories may have advanced: discard the step (dem-core
    /// discards the forces with it).
    pub fn compute(
        &mut self,
        particles: &Particles,
        nodes: &[Vector3<f64>],
        node_velocities: &[Vector3<f64>],
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<&[Vector3<f64>], CouplingError> {
        let n_nodes = self.node_forces.len();
        for (what, len) in [
            ("node positions", nodes.len()),
            ("node velocities", node_velocities.len()),
        ] {
            if len != n_nodes {
                return Err(CouplingError::LengthMismatch {
                    what,
                    expected: n_nodes,
                    got: len,
                });
            }
        }
        // A frictionless law's shear spring is capped at zero every step: carrying it
        // from patch to patch would only move zeros (the same forces, measured:
        // docs/performance.md, "A frictionless membrane tracks no histories").
        self.last_update = if self.law.carries_history() {
            self.detector.detect(
                &particles.position,
                &particles.radius,
                nodes,
                &self.triangles,
            )?
        } else {
            self.detector.detect_without_history(
                &particles.position,
                &particles.radius,
                nodes,
                &self.triangles,
            )?;
            PatchUpdate::default()
        };
        for f in &mut self.node_forces {
            *f = Vector3::zeros();
        }
        self.records.clear();
        let mut stored = 0.0;
        let side = self.config.grain_side;
        let law = &self.law;
        let triangles = &self.triangles;
        let sides = classify_sides(self.detector.patches(), particles, nodes, triangles, side)?;
        self.shielded = sides.iter().filter(|&&s| s == Side::Shielded).count();
        self.reversed = sides.iter().filter(|&&s| s == Side::Reversed).count();
        // Per patch in parallel (each patch owns its history), then added up
        // sequentially in patch order: the same bits for any thread count.
        let per_patch: Vec<Result<PatchOut, CouplingError>> = self
            .detector
            .patches_mut()
            .par_iter_mut()
            .zip(sides.par_iter())
            .with_min_len(64)
            .map(|(patch, &side)| {
                if side == Side::Shielded {
                    return Ok(PatchOut {
                        lost: 0.0,
                        hit: None,
                    });
                }
                let i = patch.sphere as usize;
                let mc = patch.contact;
                let ids = triangles[mc.triangle as usize];
                let x = [
                    nodes[ids[0] as usize],
                    nodes[ids[1] as usize],
                    nodes[ids[2] as usize],
                ];
                let centre = particles.position[i];
                let nv = [
                    node_velocities[ids[0] as usize],
                    node_velocities[ids[1] as usize],
                    node_velocities[ids[2] as usize],
                ];
                let v_surf = interpolate_velocity(&mc.contact.barycentric, &nv);
                let sphere = SphereState {
                    position: centre,
                    velocity: particles.velocity[i],
                    angular_velocity: particles.angular_velocity[i],
                    radius: particles.radius[i],
                    mass: particles.mass[i],
                };
                let (hit, lost) = surface_contact(
                    law,
                    &sphere,
                    mc.contact.point,
                    v_surf,
                    Vector3::zeros(),
                    &mut patch.history,
                    dt,
                );
                let Some(c) = hit else {
                    return Ok(PatchOut { lost, hit: None });
                };
                let reaction = -c.force;
                let couple = (c.point - mc.contact.point).cross(&reaction);
                let p =
                    nodal_forces_at_barycentric(&x, &mc.contact.barycentric, &reaction, &couple)?;
                let k = law.stiffness(sphere.radius, 0.0);
                Ok(PatchOut {
                    lost,
                    hit: Some(PatchHit {
                        torque: c.torque,
                        ids,
                        nodal: p.forces,
                        dissipated: c.output.friction_dissipation
                            + c.output.rolling_dissipation
                            + c.output.viscous_dissipation,
                        stored: law.stored_energy(sphere.radius, 0.0, c.overlap, &patch.history),
                        record: MembraneContactRecord {
                            sphere: patch.sphere,
                            triangle: mc.triangle,
                            barycentric: mc.contact.barycentric,
                            point: mc.contact.point,
                            centre,
                            normal: mc.contact.normal,
                            overlap: c.overlap,
                            force_on_sphere: c.force,
                            normal_force: c.output.normal_force,
                            stiffness: k.normal.max(k.tangential),
                        },
                    }),
                })
            })
            .collect();
        for out in per_patch {
            let out = out?;
            self.energy.dissipated += out.lost;
            let Some(h) = out.hit else { continue };
            let r = h.record;
            sink.add(r.sphere as usize, r.force_on_sphere, h.torque)
                .map_err(|e| CouplingError::Engine(e.to_string()))?;
            for k in 0..3 {
                self.node_forces[h.ids[k] as usize] += h.nodal[k];
            }
            self.energy.dissipated += h.dissipated;
            stored += h.stored;
            self.records.push(r);
        }
        self.energy.stored_elastic = stored;
        Ok(&self.node_forces)
    }

    /// Largest stable step, s, of the membrane nodes under the contact springs
    /// of the last step: min over nodes of √(m_i / Σ 2kλ_i) (Gershgorin, see
    /// [`crate::stability`]), `node_masses` (kg, the membrane's lumped masses,
    /// mass scaling included). `f64::INFINITY` without contacts. Combine with
    /// the membrane element limit and the grains' limit by taking the minimum
    /// ([`CoupledMembrane::stable_time_step_with`] does), and apply a safety
    /// factor.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidConfig`] for a
    /// mass that is not finite and > 0.
    pub fn node_time_step(&self, node_masses: &[f64]) -> Result<f64, CouplingError> {
        let mut row = vec![0.0; self.node_forces.len()];
        for r in &self.records {
            let ids = self.triangles[r.triangle as usize];
            for k in 0..3 {
                row[ids[k] as usize] += 2.0 * r.stiffness * r.barycentric[k].abs();
            }
        }
        contact_time_step(node_masses, &row)
    }

    /// Per particle, the row-sum stiffness (N/m) that the membrane contacts of
    /// the last step add to it (2k per contact, both ends move), for combining
    /// with the grain–grain stiffness of the same particle.
    pub fn sphere_row_stiffness(&self, particle_count: usize) -> Vec<f64> {
        let mut row = vec![0.0; particle_count];
        for r in &self.records {
            if let Some(v) = row.get_mut(r.sphere as usize) {
                *v += 2.0 * r.stiffness;
            }
        }
        row
    }
}

/// How far (m) the centre lies beyond the owner triangle of a face contact, on the side
/// the grains must not reach; `None` for a right-side face contact, for edge and vertex
/// contacts and for [`GrainSide::Either`] (module docs).
fn wrong_side_depth<H>(
    patch: &ContactPatch<H>,
    centre: &Vector3<f64>,
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    side: GrainSide,
) -> Option<f64> {
    let mc = &patch.contact;
    if side == GrainSide::Either || !matches!(mc.key, FeatureKey::Face(_)) {
        return None;
    }
    let ids = triangles[mc.triangle as usize];
    let x = ids.map(|k| nodes[k as usize]);
    let nt = (x[1] - x[0]).cross(&(x[2] - x[0]));
    let s = (centre - mc.contact.point).dot(&nt) / nt.norm();
    let beyond = if side == GrainSide::Negative { s } else { -s };
    (beyond > 0.0).then_some(beyond)
}

/// What a contact is with respect to the grains' side (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    /// On the grains' side, or not checked (edge, vertex, [`GrainSide::Either`]).
    Right,
    /// Wrong side, shallow, a deeper right-side contact of the same grain: no force.
    Shielded,
    /// Wrong side, shallow, nothing deeper: a turned-over triangle, force as usual.
    Reversed,
}

/// Per patch (sorted by sphere), its [`Side`]. The first crossing grain in patch order
/// (wrong side, overlap >= half the radius) is the error. Spheres are classified in
/// parallel, in chunks cut at sphere boundaries; the first error of the first chunk that
/// has one is the first in patch order.
fn classify_sides<H: Sync>(
    patches: &[ContactPatch<H>],
    particles: &Particles,
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    side: GrainSide,
) -> Result<Vec<Side>, CouplingError> {
    let mut sides = vec![Side::Right; patches.len()];
    if side == GrainSide::Either {
        return Ok(sides);
    }
    let cuts = cuts_at_sphere_boundaries(patches.len(), 1024, |i| patches[i].sphere);
    let stretches: Vec<(usize, &mut [Side])> = cuts
        .iter()
        .copied()
        .zip(split_at_cuts(&mut sides, &cuts))
        .collect();
    let errors: Vec<Option<CouplingError>> = stretches
        .into_par_iter()
        .map(|(start, sides)| {
            let patches = &patches[start..start + sides.len()];
            let mut depth: Vec<Option<f64>> = Vec::new();
            let mut a = 0;
            while a < patches.len() {
                let sphere = patches[a].sphere;
                let b = a + patches[a..]
                    .iter()
                    .position(|p| p.sphere != sphere)
                    .unwrap_or(patches.len() - a);
                let centre = &particles.position[sphere as usize];
                let radius = particles.radius[sphere as usize];
                depth.clear();
                depth.extend(
                    patches[a..b]
                        .iter()
                        .map(|p| wrong_side_depth(p, centre, nodes, triangles, side)),
                );
                let deepest_right = patches[a..b]
                    .iter()
                    .zip(&depth)
                    .filter(|(_, d)| d.is_none())
                    .map(|(p, _)| p.contact.contact.overlap)
                    .fold(f64::NEG_INFINITY, f64::max);
                for (k, d) in depth.iter().enumerate() {
                    let Some(d) = *d else { continue };
                    let p = &patches[a + k];
                    let overlap = p.contact.contact.overlap;
                    sides[a + k] = if overlap >= 0.5 * radius {
                        return Some(CouplingError::GrainPassedThrough {
                            sphere,
                            triangle: p.contact.triangle,
                            depth: d,
                        });
                    } else if deepest_right >= overlap {
                        Side::Shielded
                    } else {
                        Side::Reversed
                    };
                }
                a = b;
            }
            None
        })
        .collect();
    match errors.into_iter().flatten().next() {
        Some(e) => Err(e),
        None => Ok(sides),
    }
}

/// A [`Membrane`] with its grain contacts, as one dem-core [`ExternalBody`]:
/// `add_forces` computes the contacts (membrane at time t), `after_integration`
/// steps the membrane with their reactions at the same dt. The membrane's cell
/// pressure, prescribed rings and everything else are set on
/// [`membrane_mut`](Self::membrane_mut) between steps.
///
/// Serde: the membrane (as its [`cst_membrane::MembraneCheckpoint`]), the
/// contacts ([`MembraneContacts`]) and the local damping; a deserialised coupled
/// membrane continues bitwise as the saved one would (with serde_json, enable
/// `float_roundtrip`). Reading checks that the contacts belong to the membrane
/// (same triangles and node count) and returns a serde error otherwise.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "CoupledMembraneData<L>")]
#[serde(bound(deserialize = "L: Deserialize<'de>"))]
pub struct CoupledMembrane<L> {
    membrane: Membrane,
    contacts: MembraneContacts<L>,
    local_damping: f64,
    /// Damped contact forces handed to the membrane step: cleared and refilled
    /// before every use, so not saved.
    #[serde(skip)]
    scratch: Vec<Vector3<f64>>,
}

/// The serde form of [`CoupledMembrane`], checked on the way in.
#[derive(Deserialize)]
struct CoupledMembraneData<L> {
    membrane: Membrane,
    contacts: MembraneContacts<L>,
    local_damping: f64,
}

impl<L> TryFrom<CoupledMembraneData<L>> for CoupledMembrane<L> {
    type Error = CouplingError;

    fn try_from(d: CoupledMembraneData<L>) -> Result<Self, CouplingError> {
        let tris = d.membrane.triangles();
        if d.contacts.triangles.len() != tris.len() {
            return Err(CouplingError::LengthMismatch {
                what: "contact triangles (saved coupled membrane)",
                expected: tris.len(),
                got: d.contacts.triangles.len(),
            });
        }
        if d.contacts.node_forces.len() != d.membrane.n_nodes() {
            return Err(CouplingError::LengthMismatch {
                what: "contact node forces (saved coupled membrane)",
                expected: d.membrane.n_nodes(),
                got: d.contacts.node_forces.len(),
            });
        }
        for (t, (a, b)) in d.contacts.triangles.iter().zip(tris).enumerate() {
            if (0..3).any(|k| a[k] as usize != b[k]) {
                return Err(CouplingError::InvalidConfig {
                    name: "saved contact triangle (not the membrane's triangle of that index)",
                    value: t as f64,
                    reason: "the contacts belong to another mesh",
                });
            }
        }
        if !(d.local_damping.is_finite() && (0.0..1.0).contains(&d.local_damping)) {
            return Err(CouplingError::InvalidConfig {
                name: "membrane local damping (saved coupled membrane)",
                value: d.local_damping,
                reason: "must be in [0, 1)",
            });
        }
        Ok(Self {
            membrane: d.membrane,
            contacts: d.contacts,
            local_damping: d.local_damping,
            scratch: Vec::new(),
        })
    }
}

impl<L: ContactLaw> CoupledMembrane<L> {
    /// Joins `membrane` to the grains through `law` (see [`MembraneContacts::new`]).
    ///
    /// # Errors
    /// Those of [`MembraneContacts::new`].
    pub fn new(membrane: Membrane, law: L, config: CouplingConfig) -> Result<Self, CouplingError> {
        let contacts =
            MembraneContacts::new(law, config, membrane.triangles(), membrane.n_nodes())?;
        Ok(Self {
            membrane,
            contacts,
            local_damping: 0.0,
            scratch: Vec::new(),
        })
    }

    /// Cundall local non-viscous damping of the membrane nodes, `alpha` in \[0, 1) (0 =
    /// off, the default): each free node's net force `F` (contacts + pressure − internal)
    /// is reduced to `F − alpha |F| sign(v)` per component, as dem-core does for the
    /// grains (design §3). Unlike cst-membrane's mass-proportional damping it does not
    /// resist a slow steady motion (no force at equilibrium, whatever the speed), which a
    /// mass-scaled membrane needs to reach a quasi-static state.
    ///
    /// # Errors
    /// [`CouplingError::InvalidConfig`] for `alpha` outside \[0, 1).
    pub fn set_local_damping(&mut self, alpha: f64) -> Result<(), CouplingError> {
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            return Err(CouplingError::InvalidConfig {
                name: "membrane local damping",
                value: alpha,
                reason: "must be in [0, 1)",
            });
        }
        self.local_damping = alpha;
        Ok(())
    }

    /// The membrane.
    pub fn membrane(&self) -> &Membrane {
        &self.membrane
    }

    /// The membrane, to set its pressure or prescribed rings between steps.
    pub fn membrane_mut(&mut self) -> &mut Membrane {
        &mut self.membrane
    }

    /// The contacts of the last step.
    pub fn contacts(&self) -> &MembraneContacts<L> {
        &self.contacts
    }

    /// Contact forces of this step on the grains (into `sink`) and on the nodes.
    ///
    /// # Errors
    /// Those of [`MembraneContacts::compute`].
    pub fn compute_contacts(
        &mut self,
        particles: &Particles,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<(), CouplingError> {
        self.contacts.compute(
            particles,
            self.membrane.positions(),
            self.membrane.velocities(),
            dt,
            sink,
        )?;
        Ok(())
    }

    /// Advances the membrane by `dt` (s) with the contact reactions of the last
    /// [`compute_contacts`](Self::compute_contacts) (and its pressure).
    ///
    /// # Errors
    /// cst-membrane's errors (a step above its element limit, divergence), as
    /// text in [`CouplingError::Engine`].
    pub fn step_membrane(&mut self, dt: f64) -> Result<(), CouplingError> {
        let ext: &[Vector3<f64>] = if self.local_damping > 0.0 {
            let alpha = self.local_damping;
            let internal = self.membrane.internal_forces();
            let pressure = self.membrane.pressure_forces();
            let contact = self.contacts.node_forces();
            let v = self.membrane.velocities();
            self.scratch.clear();
            for i in 0..contact.len() {
                let f = contact[i] + pressure[i] - internal[i];
                let mut e = contact[i];
                for a in 0..3 {
                    e[a] -= alpha * f[a].abs() * sign(v[i][a]);
                }
                self.scratch.push(e);
            }
            &self.scratch
        } else {
            self.contacts.node_forces()
        };
        self.membrane
            .step(dt, ext)
            .map_err(|e| CouplingError::Engine(format!("cst-membrane: {e}")))?;
        Ok(())
    }

    /// Largest stable step of the coupled system, s, **without** safety factor:
    /// the minimum of the membrane element limit (cst-membrane), the node limit
    /// under the current contact springs, and for each grain √(m / (k_grains +
    /// k_membrane)) with `grain_row_stiffness[i]` (N/m) its grain–grain (and
    /// other walls') row stiffness. Pass an empty slice to skip the grain part.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] for a `grain_row_stiffness` of the
    /// wrong non-zero length.
    pub fn stable_time_step_with(
        &self,
        particles: &Particles,
        grain_row_stiffness: &[f64],
    ) -> Result<f64, CouplingError> {
        let mut dt = self.membrane.critical_time_step().dt.min(
            self.contacts
                .node_time_step(self.membrane.lumped_masses())?,
        );
        if !grain_row_stiffness.is_empty() {
            if grain_row_stiffness.len() != particles.len() {
                return Err(CouplingError::LengthMismatch {
                    what: "grain row stiffnesses",
                    expected: particles.len(),
                    got: grain_row_stiffness.len(),
                });
            }
            let k_mem = self.contacts.sphere_row_stiffness(particles.len());
            for i in 0..particles.len() {
                let k = grain_row_stiffness[i] + k_mem[i];
                if k > 0.0 {
                    dt = dt.min((particles.mass[i] / k).sqrt());
                }
            }
        }
        Ok(dt)
    }
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl<L: ContactLaw> ExternalBody<L> for CoupledMembrane<L> {
    fn add_forces(
        &mut self,
        particles: &Particles,
        _law: &L,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<(), dem_core::Error> {
        self.compute_contacts(particles, dt, sink)
            .map_err(|e| dem_core::Error::Body(dem_core::SharedError::new(e)))
    }

    fn stable_time_step(&self, particles: &Particles, _law: &L) -> Option<f64> {
        self.stable_time_step_with(particles, &[]).ok()
    }

    fn after_integration(
        &mut self,
        _particles: &Particles,
        dt: f64,
    ) -> Result<(), dem_core::Error> {
        self.step_membrane(dt)
            .map_err(|e| dem_core::Error::Body(dem_core::SharedError::new(e)))
    }

    fn energy(&self) -> BodyEnergy {
        let c = self.contacts.energy();
        BodyEnergy {
            stored_elastic: c.stored_elastic + self.membrane.strain_energy(),
            dissipated: c.dissipated,
            work_input: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::{Domain, RollingResistanceLinear, World, WorldConfig};

    fn surface_law(mu: f64) -> RollingResistanceLinear {
        RollingResistanceLinear {
            mu,
            mu_r: 0.0,
            ..Default::default()
        }
    }

    /// Flat (or wavy) sheet of `n x n` squares of side `h` in z ~ 0, two triangles each.
    fn sheet(n: usize, h: f64, wave: f64) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
        let mut nodes = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64 * h, j as f64 * h);
                nodes.push(Vector3::new(
                    x,
                    y,
                    wave * (31.0 * x).sin() * (17.0 * y).cos(),
                ));
            }
        }
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                tris.push([a, a + 1, a + n + 2]);
                tris.push([a, a + n + 2, a + n + 1]);
            }
        }
        (nodes, tris)
    }

    fn world(centres: Vec<Vector3<f64>>, r: f64) -> World<RollingResistanceLinear> {
        let radii = vec![r; centres.len()];
        let p = Particles::new(centres, radii, 2650.0).unwrap();
        World::new(p, Domain::Open, surface_law(0.5), WorldConfig::default()).unwrap()
    }

    #[test]
    fn forces_on_grains_and_nodes_balance_in_force_and_moment() {
        let (nodes, tris) = sheet(20, 0.01, 0.003);
        // Grains pressed into the sheet from above, sliding and spinning.
        let centres: Vec<Vector3<f64>> = (0..150)
            .map(|k| {
                let k = k as f64;
                Vector3::new(
                    0.01 + (k * 0.618).fract() * 0.18,
                    0.01 + (k * 0.414).fract() * 0.18,
                    0.0035,
                )
            })
            .collect();
        let mut w = world(centres, 0.004);
        {
            let p = w.particles_mut();
            for i in 0..p.len() {
                p.velocity[i] = Vector3::new(0.1, -0.05 * (i % 3) as f64, -0.02);
                p.angular_velocity[i] = Vector3::new(3.0, 1.0, -2.0 * (i % 2) as f64);
            }
        }
        let vel: Vec<Vector3<f64>> = nodes
            .iter()
            .map(|x| Vector3::new(0.0, 0.02 * x.x, 0.01))
            .collect();
        let cfg = CouplingConfig {
            grain_side: GrainSide::Positive,
            ..Default::default()
        };
        let mut mc = MembraneContacts::new(surface_law(0.5), cfg, &tris, nodes.len()).unwrap();
        w.compute_forces().unwrap();
        // A few steps, so that the shear springs are loaded and some slide.
        let mut grain_f = vec![Vector3::zeros(); w.particles().len()];
        let mut grain_t = vec![Vector3::zeros(); w.particles().len()];
        for _ in 0..5 {
            let (p, _, _, mut sink) = w.force_sink();
            mc.compute(p, &nodes, &vel, 1e-6, &mut sink).unwrap();
        }
        assert!(mc.contacts().len() > 50, "{}", mc.contacts().len());
        assert!(mc
            .contacts()
            .iter()
            .any(
                |c| (c.force_on_sphere - c.normal * c.normal_force).norm() > 1e-3 * c.normal_force
            ));
        // Rebuild the grain loads of the last step from the records.
        for c in mc.contacts() {
            let i = c.sphere as usize;
            grain_f[i] += c.force_on_sphere;
            let arm = c.normal * -(w.particles().radius[i] - 0.5 * c.overlap);
            grain_t[i] += arm.cross(&c.force_on_sphere);
        }
        let nf = mc.node_forces();
        let total: Vector3<f64> =
            nf.iter().sum::<Vector3<f64>>() + grain_f.iter().sum::<Vector3<f64>>();
        let scale: f64 = grain_f.iter().map(|f| f.norm()).sum();
        assert!(total.norm() <= 1e-12 * scale, "{total}");
        // Moments about an arbitrary point.
        let o = Vector3::new(0.3, -0.2, 0.7);
        let p = w.particles();
        let m_nodes: Vector3<f64> = nf.iter().zip(&nodes).map(|(f, x)| (x - o).cross(f)).sum();
        let m_grains: Vector3<f64> = (0..p.len())
            .map(|i| (p.position[i] - o).cross(&grain_f[i]) + grain_t[i])
            .sum();
        assert!(
            (m_nodes + m_grains).norm() <= 1e-12 * scale * 1.0,
            "{}",
            m_nodes + m_grains
        );
    }

    #[test]
    fn a_grain_rolling_over_many_edges_keeps_one_contact_and_a_continuous_force() {
        // 30 x 4 squares of 5 mm; a 3 mm grain 0.1 mm deep moves diagonally across
        // faces, edges and vertices (the path starts on a mesh node).
        let (nodes, tris) = sheet(30, 0.005, 0.0);
        let vel = vec![Vector3::zeros(); nodes.len()];
        let cfg = CouplingConfig {
            grain_side: GrainSide::Positive,
            ..Default::default()
        };
        let mut mc = MembraneContacts::new(surface_law(0.3), cfg, &tris, nodes.len()).unwrap();
        let mut w = world(vec![Vector3::new(0.01, 0.01, 0.0029)], 0.003);
        let steps = 4000;
        let (mut fmin, mut fmax, mut jump) = (f64::INFINITY, 0.0f64, 0.0f64);
        let mut prev: Option<f64> = None;
        let mut triangles_visited = std::collections::BTreeSet::new();
        for k in 0..=steps {
            let s = k as f64 / steps as f64;
            let x = Vector3::new(0.01 + 0.12 * s, 0.01 + 0.05 * s, 0.0029);
            w.particles_mut().position[0] = x;
            w.particles_mut().velocity[0] = Vector3::new(0.12, 0.05, 0.0) / (steps as f64 * 1e-6);
            w.compute_forces().unwrap();
            let (p, _, _, mut sink) = w.force_sink();
            mc.compute(p, &nodes, &vel, 1e-6, &mut sink).unwrap();
            assert_eq!(
                mc.contacts().len(),
                1,
                "step {k}: counted {} times",
                mc.contacts().len()
            );
            let c = mc.contacts()[0];
            triangles_visited.insert(c.triangle);
            // Nodal reactions sum to minus the force on the grain: nothing doubled.
            let total: Vector3<f64> = mc.node_forces().iter().sum();
            assert!((total + c.force_on_sphere).norm() <= 1e-12 * c.normal_force);
            let fz = c.normal_force;
            fmin = fmin.min(fz);
            fmax = fmax.max(fz);
            if let Some(q) = prev {
                jump = jump.max((fz - q).abs());
            }
            prev = Some(fz);
            assert_eq!(mc.last_update().created, usize::from(k == 0), "step {k}");
        }
        assert!(triangles_visited.len() >= 40, "{}", triangles_visited.len());
        // Flat sheet: the normal force is K_n * 1e-4 everywhere, edges included.
        let kn = surface_law(0.3).stiffness(0.003, 0.0).normal;
        assert!((fmax - kn * 1e-4).abs() <= 1e-9 * kn * 1e-4, "{fmax}");
        assert!((fmax - fmin) <= 1e-9 * fmax, "{fmin} {fmax} jump {jump}");
    }

    #[test]
    fn sides_of_thousands_of_grains_are_classified_alike_on_any_thread_count() {
        // 3,025 grains under a 0.4 m sheet (several chunks of the side classification),
        // every 97th lightly on the wrong side (a turned-over triangle: force as usual);
        // then two grains crossed, in different chunks: the error names the first in
        // patch order, on 1 and 4 threads.
        let (nodes, tris) = sheet(80, 0.005, 0.0);
        let centres = |crossed: &[usize]| -> Vec<Vector3<f64>> {
            (0..3025)
                .map(|k| {
                    let (i, j) = (k % 55, k / 55);
                    let z = if crossed.contains(&k) {
                        5e-4
                    } else if k % 97 == 0 {
                        1.8e-3
                    } else {
                        -1.8e-3
                    };
                    Vector3::new(0.011 + 0.007 * i as f64, 0.011 + 0.007 * j as f64, z)
                })
                .collect()
        };
        let run = |threads: usize, crossed: &[usize]| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (r, mc) = contacts_of_all(&nodes, &tris, centres(crossed));
                let forces: Vec<[u64; 3]> = mc
                    .contacts()
                    .iter()
                    .map(|c| c.force_on_sphere.map(f64::to_bits).into())
                    .collect();
                (r, mc.reversed_contacts(), forces)
            })
        };
        let (r1, reversed1, f1) = run(1, &[]);
        r1.unwrap();
        assert_eq!(f1.len(), 3025);
        // Of the 32 grains on the wrong side, those over a face (not an edge or vertex,
        // which are not checked) are reversed contacts.
        assert!((5..=32).contains(&reversed1), "{reversed1}");
        let (r4, reversed4, f4) = run(4, &[]);
        r4.unwrap();
        assert_eq!((reversed4, &f4), (reversed1, &f1));
        // Crossings are judged on face contacts: the first grains from 1,500 and from
        // 2,800 on whose centre is well inside a face (its lower-right triangle).
        let over_face = |k: &usize| {
            let c = centres(&[])[*k];
            let (fx, fy) = ((c.x / 0.005).fract(), (c.y / 0.005).fract());
            fy > 0.1 && fx < 0.9 && fx - fy > 0.1
        };
        let first = (1500..3025).find(over_face).unwrap();
        let second = (2800..3025).find(over_face).unwrap();
        for threads in [1, 4] {
            let (r, _, _) = run(threads, &[second, first]);
            assert!(
                matches!(r, Err(CouplingError::GrainPassedThrough { sphere, .. }) if sphere as usize == first),
                "{threads} threads: {r:?} (first {first}, second {second})"
            );
        }
    }

    #[test]
    fn a_grain_on_the_wrong_side_is_an_error_not_a_force() {
        let (nodes, tris) = sheet(4, 0.01, 0.0);
        let vel = vec![Vector3::zeros(); nodes.len()];
        // Grains must stay behind the normals (below z = 0); this one crossed: its centre is
        // 0.5 mm above, pressed 1.5 mm (of its 2 mm radius) into the sheet.
        let mut mc = MembraneContacts::new(
            surface_law(0.3),
            CouplingConfig::default(),
            &tris,
            nodes.len(),
        )
        .unwrap();
        let mut w = world(vec![Vector3::new(0.015, 0.022, 5e-4)], 0.002);
        w.compute_forces().unwrap();
        let (p, _, _, mut sink) = w.force_sink();
        let e = mc.compute(p, &nodes, &vel, 1e-6, &mut sink).unwrap_err();
        assert!(
            matches!(e, CouplingError::GrainPassedThrough { sphere: 0, depth, .. } if (depth - 5e-4).abs() < 1e-12),
            "{e:?}"
        );
        // Touching the back of the sheet lightly (0.2 mm overlap) is no crossing: the sheet
        // is taken as turned over there and pushes the grain away along the geometric normal.
        let (r, mc) = contacts_with(&nodes, &tris, Vector3::new(0.015, 0.022, 1.8e-3));
        r.unwrap();
        assert_eq!((mc.reversed_contacts(), mc.shielded_contacts()), (1, 0));
        let c = mc.contacts()[0];
        let kn = surface_law(0.3).stiffness(0.002, 0.0).normal;
        assert!((c.force_on_sphere - Vector3::new(0.0, 0.0, kn * 2e-4)).norm() < 1e-9 * kn * 2e-4);
    }

    /// `sheet(4, 0.01, 0)` (normals +z, grains below) plus a second copy at height `z2`
    /// with the node order reversed (normals -z, grains above it).
    fn two_facing_sheets(z2: f64) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
        let (mut nodes, mut tris) = sheet(4, 0.01, 0.0);
        let (n2, t2) = sheet(4, 0.01, 0.0);
        let off = nodes.len();
        nodes.extend(n2.iter().map(|x| Vector3::new(x.x, x.y, z2)));
        tris.extend(t2.iter().map(|t| [t[0] + off, t[2] + off, t[1] + off]));
        (nodes, tris)
    }

    fn contacts_with(
        nodes: &[Vector3<f64>],
        tris: &[[usize; 3]],
        centre: Vector3<f64>,
    ) -> (
        Result<(), CouplingError>,
        MembraneContacts<RollingResistanceLinear>,
    ) {
        contacts_of_all(nodes, tris, vec![centre])
    }

    /// One contact computation of grains of radius 2 mm at `centres` with a sheet at rest.
    fn contacts_of_all(
        nodes: &[Vector3<f64>],
        tris: &[[usize; 3]],
        centres: Vec<Vector3<f64>>,
    ) -> (
        Result<(), CouplingError>,
        MembraneContacts<RollingResistanceLinear>,
    ) {
        let vel = vec![Vector3::zeros(); nodes.len()];
        let mut mc = MembraneContacts::new(
            surface_law(0.3),
            CouplingConfig::default(),
            tris,
            nodes.len(),
        )
        .unwrap();
        let mut w = world(centres, 0.002);
        w.compute_forces().unwrap();
        let (p, _, _, mut sink) = w.force_sink();
        let r = mc.compute(p, nodes, &vel, 1e-6, &mut sink).map(|_| ());
        (r, mc)
    }

    #[test]
    fn the_far_wall_of_a_narrow_fold_is_shielded_and_a_grain_inside_the_fold_is_an_error() {
        // A pocket 0.3 mm wide: the grain (radius 2 mm) presses 0.5 mm into the near wall
        // from below and reaches the far wall 1.8 mm away only through it.
        let (nodes, tris) = two_facing_sheets(3e-4);
        let (r, mc) = contacts_with(&nodes, &tris, Vector3::new(0.015, 0.022, -1.5e-3));
        r.unwrap();
        assert_eq!((mc.shielded_contacts(), mc.reversed_contacts()), (1, 0));
        assert_eq!(mc.contacts().len(), 1);
        let c = mc.contacts()[0];
        assert!((c.overlap - 5e-4).abs() < 1e-12, "{c:?}");
        let kn = surface_law(0.3).stiffness(0.002, 0.0).normal;
        assert!((c.force_on_sphere - Vector3::new(0.0, 0.0, -kn * 5e-4)).norm() < 1e-9 * kn * 5e-4);
        // Inside the fold the grain is on the wrong side of both walls.
        let (r, _) = contacts_with(&nodes, &tris, Vector3::new(0.015, 0.022, 1e-4));
        assert!(
            matches!(r, Err(CouplingError::GrainPassedThrough { .. })),
            "{r:?}"
        );
        // A grain that crossed the near wall (0.1 mm) while it touches a right-side sheet
        // only lightly (0.1 mm overlap, 3.8 mm below): the crossed wall is the nearest, so
        // nothing shields it.
        let (nodes, tris) = two_facing_sheets(-3.8e-3);
        let (r, _) = contacts_with(&nodes, &tris, Vector3::new(0.015, 0.022, 1e-4));
        assert!(
            matches!(r, Err(CouplingError::GrainPassedThrough { depth, .. }) if (depth - 1e-4).abs() < 1e-12),
            "{r:?}"
        );
        // The same floor alone, touched from its right side: a plain contact.
        let (r, mc) = contacts_with(&nodes, &tris, Vector3::new(0.015, 0.022, -2.0e-3));
        r.unwrap();
        assert_eq!((mc.contacts().len(), mc.shielded_contacts()), (1, 0));
    }

    /// A small coupled scene: 2 layers of 10 x 10 grains of radius 1 mm (2.05 mm apart)
    /// resting on a 24 mm square CST sheet (12 x 12 squares, edges clamped, mass scale
    /// 1e3, damping 1e3 1/s, node local damping 0.3) under 2000 m/s^2 gravity, each layer
    /// pressed by its weight's overlap (16 nm) into the one below, with seeded horizontal
    /// velocities of up to 0.5 m/s
    /// (the grains slide on it), friction 0.5, broad-phase skin 10 um; and the step \[s\].
    fn small_coupled_sheet() -> (
        World<RollingResistanceLinear>,
        CoupledMembrane<RollingResistanceLinear>,
        f64,
    ) {
        small_coupled_sheet_with(surface_law(0.5), surface_law(0.5))
    }

    /// [`small_coupled_sheet`] with the grains' law `grains` and the membrane's `membrane`.
    fn small_coupled_sheet_with<L: ContactLaw>(
        grains: L,
        membrane: L,
    ) -> (World<L>, CoupledMembrane<L>, f64) {
        use cst_membrane::{MembraneConfig, Mesh};
        let (n, h, rg, s) = (12usize, 0.002, 1e-3, 2.05e-3);
        let (nodes, tris) = sheet(n, h, 0.0);
        let mut x = Vec::new();
        for k in 0..2 {
            for j in 0..10 {
                for i in 0..10 {
                    x.push(Vector3::new(
                        0.002 + i as f64 * s,
                        0.002 + j as f64 * s,
                        rg - 1.6e-8 + k as f64 * (2.0 * rg - 1.6e-8),
                    ));
                }
            }
        }
        let radii = vec![rg; x.len()];
        let p = Particles::new(x, radii, 2650.0).unwrap();
        let cfg = WorldConfig {
            gravity: Vector3::new(0.0, 0.0, -2000.0),
            ..WorldConfig::default()
        };
        let mut w = World::new(p, Domain::Open, grains, cfg).unwrap();
        {
            let p = w.particles_mut();
            for i in 0..p.len() {
                let a = i as f64;
                p.velocity[i] = Vector3::new((1.3 * a).sin(), (2.1 * a).cos(), 0.0) * 0.5;
            }
        }
        let cfg = MembraneConfig {
            mass_scale: 1e3,
            damping: 1e3,
            ..Default::default()
        };
        let mut m = Membrane::new(Mesh::new(nodes.clone(), tris).unwrap(), cfg).unwrap();
        let edge: Vec<usize> = (0..nodes.len())
            .filter(|&i| {
                let (a, b) = (i % (n + 1), i / (n + 1));
                a == 0 || b == 0 || a == n || b == n
            })
            .collect();
        m.prescribe_velocity(&edge, Vector3::zeros()).unwrap();
        // A 10 um skin: the broad phase rebuilds every few tens of steps.
        let config = CouplingConfig {
            grain_side: GrainSide::Positive,
            detector: DetectorConfig {
                broad_phase: crate::broad_phase::BroadPhaseConfig {
                    skin: 1e-5,
                    cell_size: None,
                },
                ..Default::default()
            },
        };
        let mut body = CoupledMembrane::new(m, membrane, config).unwrap();
        body.set_local_damping(0.3).unwrap();
        let dt = 0.25
            * body
                .stable_time_step(w.particles(), w.law())
                .unwrap()
                .min(w.time_step());
        w.force_time_step(dt).unwrap();
        (w, body, dt)
    }

    fn bits(v: &[Vector3<f64>]) -> Vec<[u64; 3]> {
        v.iter().map(|x| x.map(f64::to_bits).into()).collect()
    }

    /// The grains' positions, velocities and spins and the membrane's node positions of
    /// two runs, as bits.
    fn assert_same_bits<L: ContactLaw, M: ContactLaw>(
        wa: &World<L>,
        a: &CoupledMembrane<L>,
        wb: &World<M>,
        b: &CoupledMembrane<M>,
    ) {
        let (pa, pb) = (wa.particles(), wb.particles());
        assert_eq!(bits(&pa.position), bits(&pb.position));
        assert_eq!(bits(&pa.velocity), bits(&pb.velocity));
        assert_eq!(bits(&pa.angular_velocity), bits(&pb.angular_velocity));
        assert_eq!(
            bits(a.membrane().positions()),
            bits(b.membrane().positions())
        );
    }

    #[test]
    fn a_coupled_membrane_and_its_world_resume_bitwise_through_json() {
        let (mut wa, mut a, _) = small_coupled_sheet();
        for _ in 0..150 {
            wa.step_with(&mut [&mut a]).unwrap();
        }
        let builds_at_save = a.contacts().detector().broad_phase().builds();
        let wj = serde_json::to_string(&wa).unwrap();
        let bj = serde_json::to_string(&a).unwrap();
        let mut wb: World<RollingResistanceLinear> = serde_json::from_str(&wj).unwrap();
        let mut b: CoupledMembrane<RollingResistanceLinear> = serde_json::from_str(&bj).unwrap();
        // What the next step's time-step check reads is there before any step.
        assert_eq!(a.contacts().contacts(), b.contacts().contacts());
        assert_eq!(
            a.stable_time_step(wa.particles(), wa.law()),
            b.stable_time_step(wb.particles(), wb.law())
        );
        for _ in 0..250 {
            wa.step_with(&mut [&mut a]).unwrap();
            wb.step_with(&mut [&mut b]).unwrap();
        }
        let (ca, cb) = (a.contacts(), b.contacts());
        // Grain-membrane contacts were active, with loaded shear springs.
        assert!(ca.contacts().len() > 20, "{}", ca.contacts().len());
        assert!(ca
            .detector()
            .patches()
            .iter()
            .any(|p| p.history.shear_force.norm() > 0.0));
        // The broad phase rebuilt after the save, on the same schedule.
        assert!(ca.detector().broad_phase().builds() > builds_at_save);
        assert_eq!(
            ca.detector().broad_phase().builds(),
            cb.detector().broad_phase().builds()
        );
        assert_same_bits(&wa, &a, &wb, &b);
        assert_eq!(
            bits(a.membrane().velocities()),
            bits(b.membrane().velocities())
        );
        assert_eq!(bits(ca.node_forces()), bits(cb.node_forces()));
        assert_eq!(ca.contacts(), cb.contacts());
        assert_eq!(ca.detector().patches(), cb.detector().patches());
        assert_eq!(ca.energy(), cb.energy());
        assert_eq!(ca.last_update(), cb.last_update());
    }

    /// A law that claims to keep a history whatever its parameters: the tracked
    /// reference for a frictionless one.
    #[derive(Debug, Clone)]
    struct AlwaysTracked(RollingResistanceLinear);

    impl ContactLaw for AlwaysTracked {
        fn contact(
            &self,
            g: &dem_core::ContactGeometry,
            h: &mut ContactHistory,
        ) -> dem_core::ContactOutput {
            self.0.contact(g, h)
        }
        fn carry_history(&self, g: &dem_core::ContactGeometry, h: &mut ContactHistory) {
            self.0.carry_history(g, h)
        }
        fn contact_carried(
            &self,
            g: &dem_core::ContactGeometry,
            h: &mut ContactHistory,
        ) -> dem_core::ContactOutput {
            self.0.contact_carried(g, h)
        }
        fn surface_law(&self, mu: f64) -> Self {
            Self(self.0.surface_law(mu))
        }
        fn stiffness(&self, r1: f64, r2: f64) -> dem_core::Stiffness {
            self.0.stiffness(r1, r2)
        }
        fn stored_energy(&self, r1: f64, r2: f64, overlap: f64, h: &ContactHistory) -> f64 {
            self.0.stored_energy(r1, r2, overlap, h)
        }
        fn validate(&self) -> Result<(), dem_core::Error> {
            self.0.validate()
        }
    }

    #[test]
    fn a_frictionless_membrane_tracks_no_history_and_gives_the_bits_of_the_tracked_one() {
        assert!(!surface_law(0.0).carries_history());
        assert!(surface_law(0.5).carries_history());
        let (mut wa, mut a, _) = small_coupled_sheet_with(surface_law(0.5), surface_law(0.0));
        let (mut wb, mut b, _) = small_coupled_sheet_with(
            AlwaysTracked(surface_law(0.5)),
            AlwaysTracked(surface_law(0.0)),
        );
        let mut tracked = PatchUpdate::default();
        for _ in 0..400 {
            wa.step_with(&mut [&mut a]).unwrap();
            wb.step_with(&mut [&mut b]).unwrap();
            assert_eq!(a.contacts().last_update(), PatchUpdate::default());
            let u = b.contacts().last_update();
            tracked.continued += u.continued;
            tracked.migrated += u.migrated;
        }
        let (ca, cb) = (a.contacts(), b.contacts());
        // The grains slid over the sheet, across its triangles, under the tracker.
        assert!(ca.contacts().len() > 20, "{}", ca.contacts().len());
        assert!(
            tracked.continued > 1000 && tracked.migrated > 0,
            "{tracked:?}"
        );
        assert_same_bits(&wa, &a, &wb, &b);
        assert_eq!(bits(ca.node_forces()), bits(cb.node_forces()));
        assert_eq!(ca.contacts(), cb.contacts());
        assert_eq!(ca.energy(), cb.energy());
        // Only zeros were carried: no history of the tracked run holds anything else.
        assert!(cb.detector().patches().iter().all(|p| p.history.is_fresh()));
        assert!(ca.detector().patches().iter().all(|p| p.history.is_fresh()));
    }

    #[test]
    fn a_saved_coupled_membrane_with_contacts_of_another_mesh_is_refused() {
        let (_, a, _) = small_coupled_sheet();
        let mut v: serde_json::Value = serde_json::to_value(&a).unwrap();
        v["contacts"]["triangles"][5][0] = serde_json::json!(0);
        let e = serde_json::from_value::<CoupledMembrane<RollingResistanceLinear>>(v.clone())
            .unwrap_err();
        assert!(e.to_string().contains("another mesh"), "{e}");
        v["contacts"]["node_forces"].as_array_mut().unwrap().pop();
        let e = serde_json::from_value::<CoupledMembrane<RollingResistanceLinear>>(v).unwrap_err();
        assert!(e.to_string().contains("node forces"), "{e}");
    }

    #[test]
    fn a_law_with_rolling_resistance_is_refused() {
        let (nodes, tris) = sheet(1, 0.01, 0.0);
        let law = RollingResistanceLinear::default(); // mu_r = 0.38
        assert!(matches!(
            MembraneContacts::new(law, CouplingConfig::default(), &tris, nodes.len()),
            Err(CouplingError::RollingResistanceNotAllowed { rolling }) if rolling > 0.0
        ));
    }
}
