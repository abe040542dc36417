//! The membrane state and its explicit integrator.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::element::{
    corner_forces, critical_step_from_score, element_internal_forces, element_resultants,
    element_state_from, linear_critical_step, stiffening, ElementReference, MembraneMaterial,
    TriangleResultants, Wrinkling,
};
use crate::error::{MembraneError, Result};
use crate::geometry::{self, ClosingCaps, TriangleGeometry};
use crate::mesh::{Mesh, DEGENERACY_TOLERANCE};

/// Below this many items a parallel loop runs on one task: splitting tiny work costs more
/// than it saves, and the chunking never changes results (no float reduction crosses tasks).
const MIN_PAR_LEN: usize = 512;

/// Configuration of a membrane (serde: a whole membrane is describable in JSON/TOML).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MembraneConfig {
    /// Material (defaults: latex, see [`MembraneMaterial`]).
    pub material: MembraneMaterial,
    /// Wrinkling model (default [`Wrinkling::Elastic`], see there why).
    pub wrinkling: Wrinkling,
    /// Mass-proportional damping coefficient alpha \[1/s\] of Eq. 3 (`C = alpha M`), >= 0.
    /// Default 0 (the triaxial cell's damping comes from the grains' local damping).
    pub damping: f64,
    /// Mass scaling factor, > 0 (default 1). Multiplies every nodal mass, so it multiplies
    /// the critical step by `sqrt(mass_scale)` and the membrane inertia by `mass_scale`:
    /// a speed knob that is valid only while the membrane's inertia forces stay small
    /// against the applied loads (quasi-static tests).
    pub mass_scale: f64,
    /// Divergence bound as a multiple of the wave speed, > 0 (default 10): a free node
    /// faster than `divergence_speed_factor * c` (c of [`MembraneMaterial::wave_speed`]
    /// with mass scaling) stops the integration with [`MembraneError::Diverged`]. Physical
    /// node speeds are of order strain times c, so this only fires on a blow-up.
    pub divergence_speed_factor: f64,
}

impl Default for MembraneConfig {
    fn default() -> Self {
        Self {
            material: MembraneMaterial::default(),
            wrinkling: Wrinkling::default(),
            damping: 0.0,
            mass_scale: 1.0,
            divergence_speed_factor: 10.0,
        }
    }
}

impl MembraneConfig {
    /// Checks every field. Errors: [`MembraneError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(MembraneError::InvalidParameter {
                name: "damping",
                value: self.damping,
                reason: "must be finite and >= 0",
            });
        }
        crate::error::positive("mass_scale", self.mass_scale)?;
        crate::error::positive("divergence_speed_factor", self.divergence_speed_factor)?;
        Ok(())
    }
}

/// The stable-step estimate of the mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStepEstimate {
    /// Critical step \[s\]: minimum over triangles (see the crate docs for the formula).
    pub dt: f64,
    /// Index of the limiting triangle.
    pub element: usize,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Time after the step \[s\].
    pub time: f64,
    /// Number of steps taken so far (after this one).
    pub step: u64,
    /// Critical step estimated at the start of this step.
    pub critical: TimeStepEstimate,
}

/// What the per-step element loop reads, packed in one 64-byte record per triangle (the
/// output-only reference frame stays in `references`).
#[derive(Debug, Clone, Copy)]
struct HotElement {
    dm_inv: nalgebra::Matrix2<f64>,
    /// A0 t \[m^3\].
    area_t: f64,
    /// `1 / base_dt^2` \[1/s^2\] (exact linear limit, no mass scaling).
    inv_base_dt2: f64,
    nodes: [u32; 3],
}

/// Everything needed to resume a run bitwise (serde): configuration, connectivity,
/// reference and current state, loads, constraints, clock. Build it with
/// [`Membrane::checkpoint`], resume with [`Membrane::from_checkpoint`]. Through JSON the
/// resume is bitwise only if the reader parses floats exactly (serde_json's
/// `float_roundtrip` feature).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MembraneCheckpoint {
    /// Configuration.
    pub config: MembraneConfig,
    /// Triangles.
    pub triangles: Vec<[usize; 3]>,
    /// Stress-free reference positions \[m\].
    pub reference_positions: Vec<Vector3<f64>>,
    /// Positions x_n \[m\].
    pub positions: Vec<Vector3<f64>>,
    /// Half-step velocities v_{n-1/2} \[m/s\].
    pub velocities: Vec<Vector3<f64>>,
    /// Prescribed velocity per node \[m/s\] (`None`: free).
    pub prescribed: Vec<Option<Vector3<f64>>>,
    /// Follower pressure \[Pa\].
    pub pressure: f64,
    /// Pressure cap loops.
    pub pressure_caps: Vec<Vec<usize>>,
    /// Time \[s\].
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Net nodal forces `R_ext - R_int` \[N\] of the last step ([`Membrane::nodal_forces`]),
    /// so that a resumed membrane reports them before its first step. Not needed to continue
    /// bitwise (every step overwrites them); absent (empty) in checkpoints written before
    /// the field existed, and then zero.
    #[serde(default)]
    pub nodal_forces: Vec<Vector3<f64>>,
}

/// A CST membrane: reference shape, current state (positions at step n, velocities at
/// n - 1/2), loads and kinematic constraints.
///
/// Serde: a membrane serialises as its [`MembraneCheckpoint`] (the same fields, so either
/// reads the other's output) and deserialises through [`Membrane::from_checkpoint`], with
/// its validation (errors as serde's custom errors). Everything else (element reference
/// data, lumped masses, node incidence, per-step buffers) is recomputed from the saved
/// reference positions by the same code, so a deserialised membrane continues bitwise as
/// the saved one would (tested; through JSON with serde_json's `float_roundtrip`).
#[derive(Debug, Clone)]
pub struct Membrane {
    config: MembraneConfig,
    triangles: Vec<[usize; 3]>,
    references: Vec<ElementReference>,
    hot: Vec<HotElement>,
    reference_positions: Vec<Vector3<f64>>,
    positions: Vec<Vector3<f64>>,
    velocities: Vec<Vector3<f64>>,
    masses: Vec<f64>,
    prescribed: Vec<Option<Vector3<f64>>>,
    pressure: f64,
    caps: ClosingCaps,
    incidence_offsets: Vec<usize>,
    incidence: Vec<u32>,
    element_forces: Vec<[Vector3<f64>; 3]>,
    nodal_forces: Vec<Vector3<f64>>,
    scratch_v: Vec<Vector3<f64>>,
    scratch_x: Vec<Vector3<f64>>,
    /// Per-node lower bound on the mass the integration uses \[kg\] (empty: none); see
    /// [`Membrane::set_node_mass_floor`].
    mass_floor: Vec<f64>,
    /// The element pass of the current positions and pressure, run ahead by
    /// [`Membrane::prepare_step`]: its critical step and the pressure it used (bits).
    prepared: Option<(TimeStepEstimate, u64)>,
    time: f64,
    steps: u64,
}

impl Membrane {
    /// A membrane at rest in the stress-free shape of `mesh`.
    ///
    /// Errors: [`MembraneError::InvalidParameter`] from the config.
    pub fn new(mesh: Mesh, config: MembraneConfig) -> Result<Self> {
        config.validate()?;
        let n = mesh.n_nodes();
        let ne = mesh.n_triangles();
        // Node and corner indices are stored as u32 to keep the hot records small.
        if 3 * ne > u32::MAX as usize || n > u32::MAX as usize {
            return Err(MembraneError::InvalidParameter {
                name: "mesh size (triangles)",
                value: ne as f64,
                reason: "at most (2^32 - 1) / 3 triangles and 2^32 - 1 nodes",
            });
        }
        let positions = mesh.positions().to_vec();
        let triangles = mesh.triangles().to_vec();
        // Node -> (element, corner) incidence in CSR, sorted by element: this order fixes
        // the summation order of nodal forces for any thread count.
        let mut counts = vec![0usize; n + 1];
        for t in &triangles {
            for &i in t {
                counts[i + 1] += 1;
            }
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut incidence = vec![0u32; 3 * ne];
        for (e, t) in triangles.iter().enumerate() {
            for (k, &i) in t.iter().enumerate() {
                incidence[fill[i]] = (3 * e + k) as u32;
                fill[i] += 1;
            }
        }
        let mut m = Self {
            config,
            triangles,
            references: Vec::new(),
            hot: Vec::new(),
            reference_positions: Vec::new(),
            velocities: vec![Vector3::zeros(); n],
            masses: vec![0.0; n],
            prescribed: vec![None; n],
            pressure: 0.0,
            caps: ClosingCaps::none(),
            incidence_offsets: offsets,
            incidence,
            element_forces: vec![[Vector3::zeros(); 3]; ne],
            nodal_forces: vec![Vector3::zeros(); n],
            scratch_v: vec![Vector3::zeros(); n],
            scratch_x: vec![Vector3::zeros(); n],
            mass_floor: Vec::new(),
            prepared: None,
            positions,
            time: 0.0,
            steps: 0,
        };
        m.reset_reference()?;
        Ok(m)
    }

    /// The configuration.
    pub fn config(&self) -> &MembraneConfig {
        &self.config
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Triangle connectivity (orientation: see [`crate::mesh`]).
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Current node positions x_n \[m\].
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Node velocities at the half step v_{n-1/2} \[m/s\] (central difference).
    pub fn velocities(&self) -> &[Vector3<f64>] {
        &self.velocities
    }

    /// Stress-free reference positions \[m\].
    pub fn reference_positions(&self) -> &[Vector3<f64>] {
        &self.reference_positions
    }

    /// Reference data of each triangle (reference area, frame, shape-function data).
    pub fn element_references(&self) -> &[ElementReference] {
        &self.references
    }

    /// Lumped nodal masses \[kg\] (Eq. 2 lumped: `m_i = mass_scale * sum rho t A0 / 3` over the
    /// triangles of node i), for the coupling's contact time step `sqrt(m_i / k_contact)`.
    pub fn lumped_masses(&self) -> &[f64] {
        &self.masses
    }

    /// Time \[s\] and number of steps taken.
    pub fn time(&self) -> (f64, u64) {
        (self.time, self.steps)
    }

    /// Snapshot of the full state for checkpointing.
    pub fn checkpoint(&self) -> MembraneCheckpoint {
        MembraneCheckpoint {
            config: self.config,
            triangles: self.triangles.clone(),
            reference_positions: self.reference_positions.clone(),
            positions: self.positions.clone(),
            velocities: self.velocities.clone(),
            prescribed: self.prescribed.clone(),
            pressure: self.pressure,
            pressure_caps: self.caps.loops().to_vec(),
            time: self.time,
            steps: self.steps,
            nodal_forces: self.nodal_forces.clone(),
        }
    }

    /// Rebuilds a membrane from a checkpoint; the resumed run continues bitwise as if
    /// never stopped (reference data and masses are recomputed by the same code from the
    /// same reference positions). Errors: any mesh validation error of the reference
    /// shape, [`MembraneError::LengthMismatch`] / [`MembraneError::NonFinite`] for the
    /// state slices, [`MembraneError::InvalidCap`], [`MembraneError::InvalidParameter`].
    pub fn from_checkpoint(ck: MembraneCheckpoint) -> Result<Self> {
        let mesh = Mesh::new(ck.reference_positions, ck.triangles)?;
        let mut m = Self::new(mesh, ck.config)?;
        m.set_positions(&ck.positions)?;
        m.set_velocities(&ck.velocities)?;
        if ck.prescribed.len() != m.n_nodes() {
            return Err(MembraneError::LengthMismatch {
                what: "prescribed",
                expected: m.n_nodes(),
                got: ck.prescribed.len(),
            });
        }
        for (i, p) in ck.prescribed.iter().enumerate() {
            if let Some(v) = p {
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(MembraneError::NonFinite {
                        what: "prescribed",
                        node: i,
                    });
                }
            }
        }
        m.prescribed = ck.prescribed;
        m.set_pressure(ck.pressure)?;
        m.set_pressure_caps(ck.pressure_caps)?;
        if !(ck.time.is_finite()) {
            return Err(MembraneError::InvalidParameter {
                name: "time",
                value: ck.time,
                reason: "must be finite",
            });
        }
        m.time = ck.time;
        m.steps = ck.steps;
        if !ck.nodal_forces.is_empty() {
            if ck.nodal_forces.len() != m.n_nodes() {
                return Err(MembraneError::LengthMismatch {
                    what: "nodal_forces",
                    expected: m.n_nodes(),
                    got: ck.nodal_forces.len(),
                });
            }
            // Not checked for finiteness: after `Diverged` they may hold the failed step's
            // forces, which the saved membrane reported too.
            m.nodal_forces = ck.nodal_forces;
        }
        Ok(m)
    }

    /// Overwrites the current positions \[m\] (e.g. to impose a deformation).
    /// Errors: [`MembraneError::LengthMismatch`], [`MembraneError::NonFinite`].
    pub fn set_positions(&mut self, positions: &[Vector3<f64>]) -> Result<()> {
        check_field("positions", positions, self.n_nodes())?;
        self.positions.copy_from_slice(positions);
        self.prepared = None;
        Ok(())
    }

    /// Overwrites the (half-step) velocities \[m/s\].
    /// Errors: [`MembraneError::LengthMismatch`], [`MembraneError::NonFinite`].
    pub fn set_velocities(&mut self, velocities: &[Vector3<f64>]) -> Result<()> {
        check_field("velocities", velocities, self.n_nodes())?;
        self.velocities.copy_from_slice(velocities);
        Ok(())
    }

    /// Sets the follower pressure p \[Pa\]. Each triangle (and each cap fan triangle) gives
    /// `-p A n / 3` to each of its nodes with its current area A and unit normal n, so
    /// `p > 0` pushes against the normal: with outward normals (cylinder generator) a
    /// positive p is the confining cell pressure; an internal (inflation) pressure is a
    /// negative p. Errors: [`MembraneError::InvalidParameter`] for a non-finite p.
    pub fn set_pressure(&mut self, pressure: f64) -> Result<()> {
        if !pressure.is_finite() {
            return Err(MembraneError::InvalidParameter {
                name: "pressure",
                value: pressure,
                reason: "must be finite",
            });
        }
        self.pressure = pressure;
        Ok(())
    }

    /// The follower pressure \[Pa\] (sign as in [`Membrane::set_pressure`]).
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// Closes boundary loops with pressure-carrying caps (see [`ClosingCaps`]): the
    /// pressure then also acts on the caps, through the ring nodes. Use it for a closed
    /// vessel (capped tube, balloon with an opening); leave it empty in the triaxial cell,
    /// where the platens carry the pressure on the ends.
    /// Errors: [`MembraneError::InvalidCap`].
    pub fn set_pressure_caps(&mut self, loops: Vec<Vec<usize>>) -> Result<()> {
        self.caps = ClosingCaps::new(&self.triangles, loops)?;
        Ok(())
    }

    /// Validated caps for [`Membrane::enclosed_volume`], e.g. the two platen rings.
    /// Errors: [`MembraneError::InvalidCap`].
    pub fn closing_caps(&self, loops: Vec<Vec<usize>>) -> Result<ClosingCaps> {
        ClosingCaps::new(&self.triangles, loops)
    }

    /// Prescribes the velocity v \[m/s\] of `nodes` (e.g. a ring clamped to a platen moving
    /// at v) until changed or released; their positions then advance by `v dt` each step,
    /// whatever the forces. Errors: [`MembraneError::NodeIndexOutOfRange`] (element =
    /// position in `nodes`), [`MembraneError::NonFinite`].
    pub fn prescribe_velocity(&mut self, nodes: &[usize], velocity: Vector3<f64>) -> Result<()> {
        self.check_nodes(nodes)?;
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err(MembraneError::NonFinite {
                what: "prescribed velocity",
                node: nodes.first().copied().unwrap_or(0),
            });
        }
        for &i in nodes {
            self.prescribed[i] = Some(velocity);
            self.velocities[i] = velocity;
        }
        Ok(())
    }

    /// Frees `nodes` from a prescribed motion (they keep their last velocity).
    /// Errors: [`MembraneError::NodeIndexOutOfRange`].
    pub fn release(&mut self, nodes: &[usize]) -> Result<()> {
        self.check_nodes(nodes)?;
        for &i in nodes {
            self.prescribed[i] = None;
        }
        Ok(())
    }

    /// True if node i has a prescribed velocity (false for an index out of range).
    pub fn is_prescribed(&self, node: usize) -> bool {
        self.prescribed.get(node).is_some_and(|p| p.is_some())
    }

    fn check_nodes(&self, nodes: &[usize]) -> Result<()> {
        let n = self.n_nodes();
        for (k, &i) in nodes.iter().enumerate() {
            if i >= n {
                return Err(MembraneError::NodeIndexOutOfRange {
                    element: k,
                    node: i,
                    n_nodes: n,
                });
            }
        }
        Ok(())
    }

    /// Makes the current shape the stress-free reference (after consolidation: a latex
    /// membrane is placed around a prepared sample). Recomputes the element reference data
    /// and the lumped masses from the current areas (the new reference is a membrane of
    /// thickness t in this shape). Velocities, loads and constraints are kept.
    /// Errors: [`MembraneError::DegenerateElement`] if a triangle is degenerate now (the
    /// state is then unchanged).
    pub fn reset_reference(&mut self) -> Result<()> {
        let mut refs = Vec::with_capacity(self.triangles.len());
        for (e, t) in self.triangles.iter().enumerate() {
            let x = t.map(|i| self.positions[i]);
            let twice = (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
            let longest = (x[1] - x[0])
                .norm()
                .max((x[2] - x[1]).norm())
                .max((x[0] - x[2]).norm());
            let r = ElementReference::new(&x);
            match r {
                Some(r) if twice > DEGENERACY_TOLERANCE * longest * longest => refs.push(r),
                _ => {
                    return Err(MembraneError::DegenerateElement {
                        element: e,
                        area: 0.5 * twice,
                        longest_edge: longest,
                    })
                }
            }
        }
        let mat = &self.config.material;
        let mut masses = vec![0.0; self.n_nodes()];
        for (t, r) in self.triangles.iter().zip(&refs) {
            let m = self.config.mass_scale * mat.density * mat.thickness * r.area / 3.0;
            for &i in t {
                masses[i] += m;
            }
        }
        self.hot = refs
            .iter()
            .zip(&self.triangles)
            .map(|(r, t)| HotElement {
                dm_inv: r.dm_inv,
                area_t: r.area * mat.thickness,
                inv_base_dt2: {
                    let dt = linear_critical_step(r, mat);
                    1.0 / (dt * dt)
                },
                nodes: t.map(|i| i as u32),
            })
            .collect();
        self.references = refs;
        self.masses = masses;
        self.prepared = None;
        self.reference_positions = self.positions.clone();
        Ok(())
    }

    /// Per-element pass at the current positions: element force triples
    /// `f_pressure - r_int` into `element_forces`, and the critical-step minimum.
    fn element_pass(&mut self, pressure: f64) -> TimeStepEstimate {
        let cfg = self.config;
        let positions = &self.positions;
        let (best_score, best_e) = self
            .element_forces
            .par_iter_mut()
            .zip(self.hot.par_iter())
            .enumerate()
            .with_min_len(MIN_PAR_LEN)
            .map(|(e, (out, h))| {
                let x = h.nodes.map(|i| positions[i as usize]);
                let st = element_state_from(&h.dm_inv, &x, &cfg.material, cfg.wrinkling);
                let (f, _) = corner_forces(&st, &h.dm_inv, h.area_t);
                let fp = (x[1] - x[0]).cross(&(x[2] - x[0])) * (-pressure / 6.0);
                for k in 0..3 {
                    out[k] = fp - f[k];
                }
                (stiffening(&st.green) * h.inv_base_dt2, e)
            })
            .reduce(|| (f64::NEG_INFINITY, usize::MAX), max_score);
        score_estimate(best_score, best_e, &cfg)
    }

    /// Gathers element triples (plus `external`, plus cap pressure) into `nodal_forces`.
    fn gather(&mut self, external: &[Vector3<f64>], pressure: f64) {
        let offsets = &self.incidence_offsets;
        let incidence = &self.incidence;
        // Corner c of element e is entry 3 e + c of the flattened buffer.
        let ef = self.element_forces.as_flattened();
        self.nodal_forces
            .par_iter_mut()
            .enumerate()
            .with_min_len(MIN_PAR_LEN)
            .for_each(|(i, f)| {
                let mut s = if external.is_empty() {
                    Vector3::zeros()
                } else {
                    external[i]
                };
                for &code in &incidence[offsets[i]..offsets[i + 1]] {
                    s += ef[code as usize];
                }
                *f = s;
            });
        if !self.caps.is_empty() && pressure != 0.0 {
            geometry::add_cap_pressure_forces(
                &self.positions,
                &self.caps,
                pressure,
                &mut self.nodal_forces,
            );
        }
    }

    /// Internal nodal forces `R_int` \[N\] at the current positions (Eq. 6 assembled; Eq. 7
    /// reads `M a + C v = R_ext - R_int`).
    pub fn internal_forces(&self) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); self.n_nodes()];
        let cfg = &self.config;
        for (t, r) in self.triangles.iter().zip(&self.references) {
            let x = t.map(|i| self.positions[i]);
            let (f, _) = element_internal_forces(r, &x, &cfg.material, cfg.wrinkling);
            for k in 0..3 {
                out[t[k]] += f[k];
            }
        }
        out
    }

    /// Follower pressure forces \[N\] at the current positions (membrane triangles and caps).
    pub fn pressure_forces(&self) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); self.n_nodes()];
        for t in &self.triangles {
            let x = t.map(|i| self.positions[i]);
            let f = (x[1] - x[0]).cross(&(x[2] - x[0])) * (-self.pressure / 6.0);
            for &i in t {
                out[i] += f;
            }
        }
        geometry::add_cap_pressure_forces(&self.positions, &self.caps, self.pressure, &mut out);
        out
    }

    /// Net nodal forces `R_ext - R_int` \[N\] assembled by the last step (at the positions
    /// before it; damping and inertia excluded). On a node with prescribed motion, minus
    /// this is the force its support (platen) supplies in a quasi-static state.
    pub fn nodal_forces(&self) -> &[Vector3<f64>] {
        &self.nodal_forces
    }

    /// Critical time step of the current state (see the crate docs).
    pub fn critical_time_step(&self) -> TimeStepEstimate {
        let cfg = self.config;
        let positions = &self.positions;
        let (score, element) = self
            .hot
            .par_iter()
            .enumerate()
            .with_min_len(MIN_PAR_LEN)
            .map(|(e, h)| {
                let x = h.nodes.map(|i| positions[i as usize]);
                let st = element_state_from(&h.dm_inv, &x, &cfg.material, cfg.wrinkling);
                (stiffening(&st.green) * h.inv_base_dt2, e)
            })
            .reduce(|| (f64::NEG_INFINITY, usize::MAX), max_score);
        score_estimate(score, element, &cfg)
    }

    /// [`Membrane::critical_time_step`] by running this state's element pass now (element
    /// forces and critical step at the current positions and pressure), which the next
    /// [`Membrane::step`] then reuses instead of repeating it. For a caller that needs the
    /// membrane's limit before it picks the step (a coupled run): one element pass per
    /// step instead of two. The same bits as without it; any change of the positions,
    /// the reference or the pressure before the step makes the step run its own pass.
    pub fn prepare_step(&mut self) -> TimeStepEstimate {
        let pressure = self.pressure;
        let critical = self.element_pass(pressure);
        self.prepared = Some((critical, pressure.to_bits()));
        critical
    }

    /// Per-node lower bound \[kg\] on the mass the next steps integrate with: node `i`
    /// moves with `max(m_i, floor[i])`, `m_i` its lumped mass ([`Membrane::lumped_masses`],
    /// mass scaling included). This is node mass scaling, the quasi-static device of explicit
    /// DEM–FEM codes: a node pressed by stiff contacts gets the mass that keeps its contact
    /// limit `sqrt(m / k)` at the step the grains set (the caller computes the floor from
    /// its contact springs, see boundary-conditions' `NodeMassScaling`). Valid while the
    /// node's inertia force `m a` stays small against the loads. The added mass is inertia
    /// only: a scaled node keeps the damping force `alpha m_i v` of its lumped mass (Eq. 3
    /// with `C = alpha M` of the lumped masses), so that a heavier node creeping into the
    /// surface voids is not held back by a larger damping force (which would carry part of
    /// the cell pressure). The kinetic energy reports the scaled masses.
    /// Not part of the checkpoint: a caller that uses it sets it again before each step.
    /// An empty slice removes the floor.
    ///
    /// Errors: [`MembraneError::LengthMismatch`] for a non-empty slice of the wrong
    /// length; [`MembraneError::InvalidParameter`] for an entry that is not finite and
    /// >= 0 (named `node mass floor`).
    pub fn set_node_mass_floor(&mut self, floor: &[f64]) -> Result<()> {
        if floor.is_empty() {
            self.mass_floor.clear();
            return Ok(());
        }
        if floor.len() != self.n_nodes() {
            return Err(MembraneError::LengthMismatch {
                what: "node mass floor",
                expected: self.n_nodes(),
                got: floor.len(),
            });
        }
        if let Some(&bad) = floor.iter().find(|m| !(m.is_finite() && **m >= 0.0)) {
            return Err(MembraneError::InvalidParameter {
                name: "node mass floor",
                value: bad,
                reason: "must be finite and >= 0 [kg]",
            });
        }
        self.mass_floor.clear();
        self.mass_floor.extend_from_slice(floor);
        Ok(())
    }

    /// The masses the integration uses \[kg\]: the lumped masses raised to the floor of
    /// [`Membrane::set_node_mass_floor`] (the lumped masses when there is none).
    pub fn node_masses(&self) -> Vec<f64> {
        if self.mass_floor.is_empty() {
            return self.masses.clone();
        }
        self.masses
            .iter()
            .zip(&self.mass_floor)
            .map(|(m, f)| m.max(*f))
            .collect()
    }

    /// One explicit central-difference step (Eq. 7 with `C = alpha M`):
    /// `v_{n+1/2} = ((1 - alpha dt/2) v_{n-1/2} + dt M^-1 (R_ext - R_int)(x_n)) / (1 + alpha dt/2)`,
    /// `x_{n+1} = x_n + dt v_{n+1/2}`; nodes with prescribed motion take their velocity.
    /// `external_forces` \[N\]: one per node (grain contact forces, point loads), or empty.
    ///
    /// Errors (positions, velocities, time and step count unchanged in every case; after
    /// `Diverged` only [`Membrane::nodal_forces`] holds the failed step's forces): [`MembraneError::InvalidParameter`] for a
    /// non-positive or non-finite dt, [`MembraneError::LengthMismatch`] /
    /// [`MembraneError::NonFinite`] for bad forces, [`MembraneError::TimeStepTooLarge`] if
    /// dt exceeds the critical step (use [`Membrane::step_forced`] to override),
    /// [`MembraneError::Diverged`] if the new state is non-finite or too fast.
    pub fn step(&mut self, dt: f64, external_forces: &[Vector3<f64>]) -> Result<StepReport> {
        self.step_impl(dt, external_forces, false)
    }

    /// As [`Membrane::step`] but without refusing a step above the critical estimate (the
    /// divergence check still runs).
    pub fn step_forced(&mut self, dt: f64, external_forces: &[Vector3<f64>]) -> Result<StepReport> {
        self.step_impl(dt, external_forces, true)
    }

    fn step_impl(
        &mut self,
        dt: f64,
        external: &[Vector3<f64>],
        forced: bool,
    ) -> Result<StepReport> {
        crate::error::positive("dt", dt)?;
        if !external.is_empty() {
            check_field("external_forces", external, self.n_nodes())?;
        }
        let pressure = self.pressure;
        let critical = match self.prepared.take() {
            Some((c, bits)) if bits == pressure.to_bits() => c,
            _ => self.element_pass(pressure),
        };
        if !forced && (dt > critical.dt || critical.dt.is_nan()) {
            return Err(MembraneError::TimeStepTooLarge {
                dt,
                critical: critical.dt,
                element: critical.element,
            });
        }
        self.gather(external, pressure);

        let alpha = self.config.damping;
        let (c1, c2) = (1.0 - 0.5 * alpha * dt, 1.0 / (1.0 + 0.5 * alpha * dt));
        let bound = self.config.divergence_speed_factor * self.config.material.wave_speed()
            / self.config.mass_scale.sqrt();
        let bound2 = bound * bound;
        let forces = &self.nodal_forces;
        let masses = &self.masses;
        let floor = &self.mass_floor;
        let prescribed = &self.prescribed;
        let v_old = &self.velocities;
        let x_old = &self.positions;
        let bad = self
            .scratch_v
            .par_iter_mut()
            .zip(self.scratch_x.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_PAR_LEN)
            .map(|(i, (v, x))| {
                let vn = match prescribed[i] {
                    Some(vp) => vp,
                    None => match floor.get(i) {
                        // A scaled node keeps the damping force of its lumped mass
                        // (`alpha m_i v`): the added mass is inertia only.
                        Some(&f) if f > masses[i] => {
                            let a = 0.5 * alpha * dt * (masses[i] / f);
                            (v_old[i] * (1.0 - a) + forces[i] * (dt / f)) / (1.0 + a)
                        }
                        _ => (v_old[i] * c1 + forces[i] * (dt / masses[i])) * c2,
                    },
                };
                *v = vn;
                *x = x_old[i] + vn * dt;
                let speed2 = vn.norm_squared();
                let ok = speed2.is_finite()
                    && x.iter().all(|c| c.is_finite())
                    && (prescribed[i].is_some() || speed2 <= bound2);
                if ok {
                    usize::MAX
                } else {
                    i
                }
            })
            .min()
            .unwrap_or(usize::MAX);
        if bad != usize::MAX {
            return Err(MembraneError::Diverged {
                step: self.steps + 1,
                node: bad,
                speed: self.scratch_v[bad].norm(),
                bound,
            });
        }
        std::mem::swap(&mut self.velocities, &mut self.scratch_v);
        std::mem::swap(&mut self.positions, &mut self.scratch_x);
        self.time += dt;
        self.steps += 1;
        Ok(StepReport {
            time: self.time,
            step: self.steps,
            critical,
        })
    }

    /// Strain energy \[J\] of the current positions (sum over triangles in index order).
    pub fn strain_energy(&self) -> f64 {
        let cfg = self.config;
        let positions = &self.positions;
        let per: Vec<f64> = self
            .references
            .par_iter()
            .zip(self.triangles.par_iter())
            .with_min_len(MIN_PAR_LEN)
            .map(|(r, t)| {
                let x = t.map(|i| positions[i]);
                element_internal_forces(r, &x, &cfg.material, cfg.wrinkling).1
            })
            .collect();
        per.iter().sum()
    }

    /// Kinetic energy \[J\] of the stored half-step velocities, `1/2 sum m_i |v_i|^2`.
    pub fn kinetic_energy(&self) -> f64 {
        if self.mass_floor.is_empty() {
            kinetic_energy(&self.masses, &self.velocities)
        } else {
            kinetic_energy(&self.node_masses(), &self.velocities)
        }
    }

    /// Enclosed volume \[m^3\] of the current shape with the given caps (Eq. 8; see
    /// [`geometry::enclosed_volume`]).
    pub fn enclosed_volume(&self, caps: &ClosingCaps) -> f64 {
        geometry::enclosed_volume(&self.positions, &self.triangles, caps)
    }

    /// Unit node normals of the current shape (area-weighted).
    pub fn node_normals(&self) -> Vec<Vector3<f64>> {
        geometry::node_normals(&self.positions, &self.triangles)
    }

    /// Current area, normal and centroid of every triangle.
    pub fn triangle_geometry(&self) -> Vec<TriangleGeometry> {
        geometry::triangle_geometry(&self.positions, &self.triangles)
    }

    /// Strain and stress resultants of every triangle (compression positive), for output.
    pub fn triangle_resultants(&self) -> Vec<TriangleResultants> {
        let cfg = self.config;
        self.references
            .iter()
            .zip(&self.triangles)
            .map(|(r, t)| {
                let x = t.map(|i| self.positions[i]);
                element_resultants(r, &x, &cfg.material, cfg.wrinkling)
            })
            .collect()
    }
}

impl Serialize for Membrane {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.checkpoint().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Membrane {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let ck = MembraneCheckpoint::deserialize(d)?;
        Membrane::from_checkpoint(ck).map_err(serde::de::Error::custom)
    }
}

/// Largest element score with the smaller index on ties (a NaN score wins, so a corrupt
/// state is never hidden): an exact selection, identical for any split of the work.
fn max_score(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) || (b.0.is_nan() && !a.0.is_nan()) {
        b
    } else {
        a
    }
}

fn score_estimate(score: f64, element: usize, cfg: &MembraneConfig) -> TimeStepEstimate {
    TimeStepEstimate {
        dt: critical_step_from_score(score, cfg.mass_scale, cfg.damping),
        element,
    }
}

/// `1/2 sum m_i |v_i|^2` \[J\] in index order.
pub fn kinetic_energy(masses: &[f64], velocities: &[Vector3<f64>]) -> f64 {
    masses
        .iter()
        .zip(velocities)
        .map(|(m, v)| 0.5 * m * v.norm_squared())
        .sum()
}

fn check_field(what: &'static str, data: &[Vector3<f64>], n: usize) -> Result<()> {
    if data.len() != n {
        return Err(MembraneError::LengthMismatch {
            what,
            expected: n,
            got: data.len(),
        });
    }
    if let Some(node) = data.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(MembraneError::NonFinite { what, node });
    }
    Ok(())
}
