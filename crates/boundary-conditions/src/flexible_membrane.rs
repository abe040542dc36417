//! A CST latex membrane between two rigid frictional platens (paper Section 2, design §9).
//!
//! # Geometry and phases
//! The specimen axis is the Z axis (x = y = 0); the platens are the planes `z = z_bottom`
//! (fixed) and `z = z_top` (driven by the axial control), frictional (configurable
//! [`FlexibleMembraneConfig::platen_friction`], no rolling resistance).
//!
//! Isotropic compaction of a contact-free cloud runs in a [`RigidCylinder`]: a
//! frictionless rigid cylindrical wall of radius R, servoed radially to the lateral target,
//! with the platens servoed axially. Then [`RigidCylinder::install_membrane`] replaces
//! the wall by a CST membrane cylinder generated at the consolidated radius and height,
//! whose stress-free reference is therefore the consolidated geometry (design §4: a latex
//! membrane is put around a prepared sample, not stretched from a loose cloud). Why not the
//! membrane closing in directly: a membrane has no bending stiffness, so shrinking it by
//! tens of percent from a loose cloud's radius puts it in hoop compression, where it
//! wrinkles (or with the elastic model, buckles numerically) long before it touches the
//! grains, and its reference would then be a configuration that never existed in the
//! laboratory. [`FlexibleMembrane::new`] starts directly in the membrane phase (for a
//! sample already consolidated, or a membrane alone). The two are two types, so the
//! membrane's methods exist only once it is on.
//!
//! In the **membrane phase** the rings are clamped to the platens (prescribed velocity =
//! platen velocity), the effective cell pressure is a follower load on the membrane
//! (`LateralControl::Stress { target }` sets it; undrained tests change it every step), and
//! the grain–membrane contacts go through `dem-fem-coupling` (sliding friction
//! [`FlexibleMembraneConfig::membrane_friction`], no rolling resistance, R2 = 0). For the
//! membrane the platens are rigid cylinders of the rings' radius (the pedestal below the
//! bottom face, the top cap above the top one): a membrane node that a step takes inside
//! one is put back on the surface it crossed, frictionless and without rebound
//! ([`FlexibleMembrane::membrane_nodes_on_platens`] counts them; the momentum goes into
//! [`FlexibleMembrane::ring_forces`]). Without this a fold of the membrane next to a ring
//! can be pushed through the bottom platen (it was, in a drained membrane run:
//! docs/user-guide.md, "Membrane penetration and the membrane's thickness").
//!
//! # What is reported (compression positive, SI)
//! * Volume: Eq. 8 over the membrane triangles plus the two platen faces closing the rings
//!   (rigid phase: `pi R^2 H`).
//! * Axial stress on the top and the bottom platen separately: normal force of the grains on
//!   each platen ([`FlexibleMembrane::platen_forces`]) over the platen area `pi R_ring^2`
//!   (R_ring: the rings' radius, fixed once the membrane is on; the rigid wall's radius
//!   before). The axial force of the membrane on each platen through its clamped ring is
//!   reported separately ([`FlexibleMembrane::ring_forces`]) and not counted (see there).
//! * Lateral stress: the membrane's cell pressure (the applied effective confinement), or
//!   the rigid wall's normal force over its area in the rigid phase. What the grains carry
//!   laterally, the cell pressure plus the membrane's hoop, is reported apart
//!   ([`FlexibleMembrane::lateral_stress_on_grains`]).
//! * Lateral size: the diameter of the cylinder of the same volume and height.
//!
//! # Time step
//! [`Boundary::stable_time_step`]: per grain `sqrt(m / (k_grains + k_platens + k_membrane))`
//! (membrane springs counted twice, both ends move), per membrane node
//! `sqrt(m_node / sum 2 k lambda)` with at least one full contact of the stiffest grain on
//! every node (so the step does not drop when a new contact appears), and the membrane
//! element limit (wave speed and size, cst-membrane); the minimum times the world's safety
//! factor. The membrane's [`cst_membrane::MembraneConfig::mass_scale`] is the knob that keeps
//! the node limit from dominating; [`FlexibleMembrane::quasi_static_membrane`] sets it (and
//! the membrane damping) from the grains so that the membrane neither cuts the step nor adds
//! inertia and damping that carry part of the cell pressure.
//!
//! # Membrane penetration
//! A latex membrane installed stress-free has no transverse stiffness, so under the cell
//! pressure it sinks into the voids between the surface grains until its tension holds the
//! pressure: with span s, the deflection is of order `s (p s / (E t))^(1/3)`. For the
//! default latex (E t = 420 N/m) on 6 mm grains at 100 kPa, `p s / (E t)` = 1.4: the membrane
//! wraps round the surface grains, the specimen volume (Eq. 8) drops by a few percent after
//! the membrane goes on, and it takes tens of thousands of steps to settle (measured in the
//! tests: docs/performance.md, "Figures moved from the API docs (issue 18)"). A laboratory
//! test on Toyoura sand (d50 0.2 mm) has `p d50 / (E t)` ~ 0.05; to keep that ratio with
//! scaled-up grains, scale the membrane thickness (or E) with the grain size.

use crate::boundary::{Boundary, BoundaryKind, BoundaryState, SurfaceMesh};
use crate::common::{
    apply_time_step, check_axial, check_particle_count, sample_scales, servo_speed,
    stable_step_of_ratios, PairStiffness, WallCandidates,
};
use crate::control::{AxialControl, LateralControl, ServoConfig, TimeStepPolicy};
use crate::error::{check_param, BoundaryError, Result};
use cst_membrane::{cylinder, ClosingCaps, CylinderSpec, Membrane, MembraneConfig};
use dem_core::law::{plane_contact, SphereState};
use dem_core::ContactLaw;
use dem_core::{BodyEnergy, ContactHistory, Domain, ForceSink, Particles, Vec3, World};
use dem_fem_coupling::binding::{CoupledMembrane, CouplingConfig, GrainSide};
use dem_fem_coupling::detector::DetectorConfig;
use dem_fem_coupling::mesh_contacts::PatchConfig;
use granular_stats::Contact;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Patch angle \[rad\] of the grain–membrane contacts that [`FlexibleMembraneConfig::new`]
/// sets (`coupling.detector.patch.max_normal_angle`; dem-fem-coupling's own default is
/// pi/4). A grain pressed into a concave crease of the membrane overlaps both facets; with
/// pi/4 they are merged into one contact on the deeper facet, whose normal jumps by the
/// dihedral angle when the deeper facet changes, and every jump kicks the light
/// (mass-scaled) nodes: the grains do not settle (a high unbalanced force ratio) and the two
/// platens disagree in shear. An angle below the facet angle of the mesh (22.5 deg with 16
/// facets around) lowers the unbalanced force ratio by one to two orders of magnitude and
/// the platen mismatch several times, and 0.02 to 0.2 rad behaved alike on the test sample
/// (measured: docs/performance.md, "Membrane knobs" and "Figures moved from the API docs
/// (issue 18)"). Below the facet angle each facet of a crease is
/// its own contact, whose force and normal are continuous; identical edge and vertex
/// reports of neighbouring triangles still merge (angle 0), so a grain over a shared edge
/// of a flat or convex patch still has one contact.
pub const MEMBRANE_PATCH_ANGLE: f64 = 0.1;

/// Settings of a [`FlexibleMembrane`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlexibleMembraneConfig {
    /// Initial radius R \[m\] (of the [`RigidCylinder`], or of the membrane with
    /// [`FlexibleMembrane::new`]), > 0.
    pub radius: f64,
    /// Bottom platen elevation \[m\].
    pub z_bottom: f64,
    /// Top platen elevation \[m\], > `z_bottom`.
    pub z_top: f64,
    /// Membrane elements around the circumference, >= 3. The coarsest mesh tested against
    /// grains passing through has an element edge `2 pi R / n_circ` of about the mean grain
    /// diameter (tests).
    pub n_circ: usize,
    /// Membrane elements along the axis, >= 1. `None`: about square cells.
    pub n_axial: Option<usize>,
    /// Membrane material, damping and mass scaling.
    pub membrane: MembraneConfig,
    /// Local non-viscous damping of the membrane nodes in \[0, 1) (see
    /// `dem_fem_coupling::binding::CoupledMembrane::set_local_damping`). Default 0 (off).
    /// An alternative to mass-proportional damping that does not resist slow creep; not
    /// needed with [`FlexibleMembrane::quasi_static_membrane`] (0.8 without mass-proportional
    /// damping consolidated more slowly on the test sample; measured).
    pub membrane_local_damping: f64,
    /// Sliding friction grain–membrane \[-\], >= 0.
    pub membrane_friction: f64,
    /// Sliding friction grain–platen \[-\], >= 0.
    pub platen_friction: f64,
    /// Broad phase and patch settings of the grain–membrane contact.
    pub coupling: CouplingConfig,
    /// Servo settings (platens, rigid cylinder).
    pub servo: ServoConfig,
    /// Time-step policy.
    pub time_step: TimeStepPolicy,
    /// How the membrane nodes' masses meet the step (default [`NodeMassScaling::Fixed`];
    /// [`FlexibleMembrane::quasi_static_membrane`]'s recipe, which triaxial uses, goes with
    /// [`NodeMassScaling::ToGrainStep`]). Absent in a file: `Fixed`.
    #[serde(default)]
    pub node_mass_scaling: NodeMassScaling,
}

/// How the membrane's node masses meet the time step of a coupled run.
///
/// A membrane node pressed by grains is a mass on the contact springs: its limit
/// `safety sqrt(m / k)` (k: its Gershgorin row, `2 k lambda` per contact plus one full
/// contact of the stiffest grain) falls as grains pile onto its triangles. With fixed
/// masses that node limit, not the grains', sets the step of the whole run, well below the
/// step of the same grains in a rigid box (measured: docs/performance.md, "Membrane node
/// mass scaling"). Explicit DEM–FEM codes scale the node masses in a quasi-static test
/// instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum NodeMassScaling {
    /// Node masses fixed: the lumped masses times `membrane.mass_scale`; each node's
    /// contact limit enters the step.
    #[default]
    Fixed,
    /// Every step, each free node moves with `max(m_i, k_i (dt / safety)^2)` (m_i its
    /// lumped mass, k_i its row under this step's contacts, dt the step): its contact limit
    /// is then never below the step, and the step is the grains' (and platens') limit.
    /// The added mass sits only on pressed nodes and only while they are pressed; it is
    /// inertia a quasi-static test does not feel while the membrane's `m a` stays small
    /// against the cell pressure on its area (measured: docs/performance.md, "Membrane
    /// node mass scaling"). The element limit still applies (it is above the grains' with
    /// the quasi-static recipe).
    ToGrainStep,
}

/// The stable step of each part of a coupled run \[s\], the world's safety factor
/// included ([`FlexibleMembrane::time_step_limits`]): the step is the minimum of those
/// that apply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStepLimits {
    /// The grains among themselves: dem-core's own estimate (every Verlet pair counted,
    /// at least `assumed_contacts` per grain).
    pub grains: f64,
    /// The grains with their platen and membrane contacts added (the lowest grain).
    pub grains_with_boundary: f64,
    /// The membrane nodes on their contact springs with the node masses of the last step
    /// (under [`NodeMassScaling::ToGrainStep`] the masses adapt so that this part never
    /// binds; it is still reported). Infinite before the membrane is on.
    pub membrane_nodes: f64,
    /// The membrane elements (wave speed and size, cst-membrane). Infinite before the
    /// membrane is on.
    pub membrane_elements: f64,
}

impl FlexibleMembraneConfig {
    /// A specimen of radius `radius` between `z_bottom` and `z_top` \[m\] with `n_circ`
    /// elements around, square cells, the default latex membrane, frictionless platens,
    /// membrane friction 0 and default servo.
    pub fn new(radius: f64, z_bottom: f64, z_top: f64, n_circ: usize) -> Self {
        Self {
            radius,
            z_bottom,
            z_top,
            n_circ,
            n_axial: None,
            membrane: MembraneConfig::default(),
            membrane_local_damping: 0.0,
            membrane_friction: 0.0,
            platen_friction: 0.0,
            coupling: CouplingConfig {
                grain_side: GrainSide::Negative,
                detector: DetectorConfig {
                    patch: PatchConfig {
                        max_normal_angle: MEMBRANE_PATCH_ANGLE,
                    },
                    ..Default::default()
                },
            },
            servo: ServoConfig::default(),
            time_step: TimeStepPolicy::Auto,
            node_mass_scaling: NodeMassScaling::Fixed,
        }
    }

    fn validate(&self) -> Result<()> {
        check_param("radius", self.radius, self.radius > 0.0, "must be > 0 [m]")?;
        let h = self.z_top - self.z_bottom;
        check_param("z_top - z_bottom", h, h > 0.0, "platens must be apart [m]")?;
        check_param(
            "n_circ",
            self.n_circ as f64,
            self.n_circ >= 3,
            "at least 3 elements around",
        )?;
        if let Some(n) = self.n_axial {
            check_param("n_axial", n as f64, n >= 1, "at least 1 element along")?;
        }
        check_param(
            "membrane_local_damping",
            self.membrane_local_damping,
            (0.0..1.0).contains(&self.membrane_local_damping),
            "must be in [0, 1)",
        )?;
        check_param(
            "membrane_friction",
            self.membrane_friction,
            self.membrane_friction >= 0.0,
            "must be finite and >= 0",
        )?;
        check_param(
            "platen_friction",
            self.platen_friction,
            self.platen_friction >= 0.0,
            "must be finite and >= 0",
        )?;
        if self.coupling.grain_side != GrainSide::Negative {
            return Err(BoundaryError::Unsupported {
                boundary: "FlexibleMembrane",
                what: "grains outside the membrane (coupling.grain_side must be Negative)",
            });
        }
        self.servo.validate()
    }
}

/// The membrane and what it needs once installed.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct MembranePart<L> {
    body: CoupledMembrane<L>,
    caps: ClosingCaps,
    bottom_ring: Vec<usize>,
    top_ring: Vec<usize>,
    ring_radius: f64,
}

/// CST membrane between two rigid platens (module docs). Implements [`Boundary`].
///
/// Serde (for a law `L` that is serde, as [`dem_core::World`] needs too): the whole state
/// — platens, rigid wall and servo state, controls, platen and wall contact histories, the
/// last step's forces and contacts, strain references, energy accumulators, and once
/// installed the membrane (nodes, reference, prescribed rings, pressure), its grain
/// contacts with their shear histories and broad phase, the closing caps and rings, and the
/// time-step cache. Saved with its world (serde_json with `float_roundtrip`), a boundary
/// read back continues bitwise as the saved one would (tested during shearing with
/// grain–membrane contacts).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FlexibleMembrane<L> {
    cfg: FlexibleMembraneConfig,
    n: usize,
    /// Platen elevations \[m\] (bottom, top) and top velocity \[m/s\].
    z: [f64; 2],
    v_top: f64,
    /// Rigid cylinder radius \[m\] and radial velocity \[m/s\] (rigid phase).
    radius: f64,
    v_radius: f64,
    membrane: Option<MembranePart<L>>,
    platen_law: L,
    wall_law: L,
    /// Histories: bottom platen, top platen, rigid wall (per particle).
    history: Vec<ContactHistory>,
    /// Normal force of the grains on bottom, top, rigid wall \[N\].
    face_force: [f64; 3],
    face_k: [f64; 3],
    /// Z force of the platens on the grains (bottom, top) \[N\].
    face_push: [f64; 2],
    /// Force of the membrane on each platen through its clamped ring, along the platen's
    /// outward normal \[N\] (compression positive), from the last membrane step.
    ring_force: [f64; 2],
    /// The last step's platen (and rigid-wall) contacts; the membrane's are built from
    /// its contact records by `boundary_contacts`.
    contacts: Vec<Contact>,
    lateral: LateralControl,
    axial: AxialControl,
    /// Reference height, equivalent diameter, volume for strains.
    ref_geom: [f64; 3],
    energy: BodyEnergy,
    d_mean: f64,
    rho: f64,
    r_max: f64,
    saturated: bool,
    /// Saved, not rebuilt on load (see [`PairStiffness`]).
    kcache: PairStiffness,
    /// The particles the per-step platen and wall loops visit (see [`WallCandidates`]).
    #[serde(skip)]
    candidates: WallCandidates,
    /// Eq. 8 volume \[m^3\] and the membrane step count it was computed at (the membrane
    /// moves only in its steps and in `advance`, after which it is refilled).
    #[serde(skip)]
    volume_cache: Option<(u64, f64)>,
    /// Set when the step limit changed without a rebuild (a new node mass scaling): the
    /// next step re-sets the step to the limit.
    #[serde(default)]
    retune_step: bool,
    /// Membrane nodes put back out of a platen in the last step (see `keep_out_of_platens`).
    #[serde(default)]
    membrane_on_platens: usize,
}

/// Keeps the membrane out of the two platens, rigid cylinders of the rings' radius below the
/// bottom face and above the top one (the pedestal and the top cap of a triaxial cell). In the
/// model the membrane ends at the clamped rings and nothing else stops a fold of it near a
/// ring from being pushed through a platen face by the cell pressure and the grains; a
/// membrane node inside a platen then drags the grains it touches along at the membrane's
/// wave speed until the integration diverges (seen on a loose sample under a long
/// consolidation and in a drained membrane run: docs/user-guide.md, "The flexible membrane
/// (paper set-up)", `volume_tolerance`, and "Membrane penetration and the membrane's
/// thickness").
///
/// A free node found inside a platen after a membrane step is put back on the surface it
/// crossed (the face if it came from the sample side, the cylinder's side if it came from
/// outside; from the position before the step) and loses its velocity into the platen
/// relative to the platen: a perfectly plastic, frictionless contact with a rigid body. The
/// momentum it loses is what the platen received, added to the ring force of that platen
/// (N, along the platen's outward normal, compression positive). Returns the number of nodes
/// put back and those forces. Nodes never inside a platen are not touched, so a run whose
/// membrane stays clear of the platens is bitwise unchanged.
fn keep_out_of_platens<L: ContactLaw>(
    m: &mut MembranePart<L>,
    z: [f64; 2],
    v_top: f64,
    dt: f64,
) -> std::result::Result<(usize, [f64; 2]), cst_membrane::MembraneError> {
    let radius = m.ring_radius;
    // The elevation first: most nodes are between the platens, and it needs no root.
    let inside = |x: &Vec3| (x.z < z[0] || x.z > z[1]) && x.xy().norm() < radius;
    let mem = m.body.membrane();
    let hits: Vec<usize> = (0..mem.n_nodes())
        .filter(|&i| !mem.is_prescribed(i) && inside(&mem.positions()[i]))
        .collect();
    if hits.is_empty() {
        return Ok((0, [0.0; 2]));
    }
    let mut x = mem.positions().to_vec();
    let mut v = mem.velocities().to_vec();
    let masses = mem.lumped_masses();
    let mut push = [0.0; 2];
    for &i in &hits {
        let before = x[i] - v[i] * dt;
        let (w, face, v_face) = if x[i].z < z[0] {
            (0, z[0], 0.0)
        } else {
            (1, z[1], v_top)
        };
        // Outward normal of platen w's face: -z for the bottom platen, +z for the top one.
        let n_out = if w == 0 { -1.0 } else { 1.0 };
        let rho = x[i].xy().norm();
        let from_sample = (before.z - face) * n_out <= 0.0;
        if from_sample || rho == 0.0 {
            x[i].z = face;
            // Velocity relative to the platen into it (along n_out) is removed.
            let into = (v[i].z - v_face) * n_out;
            if into > 0.0 {
                v[i].z -= into * n_out;
                push[w] += masses[i] * into / dt;
            }
        } else {
            let e = Vec3::new(x[i].x / rho, x[i].y / rho, 0.0);
            x[i].x = e.x * radius;
            x[i].y = e.y * radius;
            let inward = -v[i].dot(&e);
            if inward > 0.0 {
                v[i] += e * inward;
            }
        }
    }
    let mm = m.body.membrane_mut();
    mm.set_positions(&x)?;
    mm.set_velocities(&v)?;
    Ok((hits.len(), push))
}

fn sphere(p: &Particles, i: usize) -> SphereState {
    SphereState {
        position: p.position[i],
        velocity: p.velocity[i],
        angular_velocity: p.angular_velocity[i],
        radius: p.radius[i],
        mass: p.mass[i],
    }
}

/// The rigid cylinder a membrane sample is compacted in (the paper's preparation, Section
/// 3.1): the membrane boundary's two platens and a rigid, servo-driven cylindrical wall in
/// place of the membrane. [`RigidCylinder::install_membrane`] turns it into the
/// [`FlexibleMembrane`] at the compacted geometry. Implements [`Boundary`] (its kind is
/// [`BoundaryKind::FlexibleMembrane`]: the preparation stage of a membrane sample).
///
/// Serde as [`FlexibleMembrane`] (the same data, in its rigid phase).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(transparent)]
pub struct RigidCylinder<L>(FlexibleMembrane<L>);

impl<L: ContactLaw> RigidCylinder<L> {
    /// A rigid cylinder of `cfg.radius` between the platens at `cfg.z_bottom`, `cfg.z_top`
    /// around the particles of `world`. Controls start as `Fixed`; its wall accepts
    /// `LateralControl::Stress` (a servo on the radius, target >= 0) and `Fixed`.
    ///
    /// Errors: [`BoundaryError::InvalidParameter`] for a bad setting,
    /// [`BoundaryError::DomainMismatch`] for a periodic world,
    /// [`BoundaryError::ParticleOutside`] for a centre outside the cylinder.
    pub fn new(world: &World<L>, cfg: FlexibleMembraneConfig) -> Result<Self> {
        FlexibleMembrane::rigid(world, cfg).map(Self)
    }

    /// Replaces the rigid wall by the membrane at the current radius and platen
    /// elevations: a new CST cylinder whose stress-free reference is this geometry, rings
    /// clamped to the platens, cell pressure = the current lateral stress target (0 if none).
    /// Strain references are kept (call [`Boundary::reset_reference`] to start from here).
    ///
    /// Errors: cst-membrane and coupling errors ([`BoundaryError::Membrane`],
    /// [`BoundaryError::Coupling`]).
    pub fn install_membrane(self) -> Result<FlexibleMembrane<L>> {
        let mut b = self.0;
        b.install_membrane()?;
        Ok(b)
    }

    /// Platen elevations \[m\]: bottom, top.
    pub fn platens(&self) -> [f64; 2] {
        self.0.platens()
    }

    /// Radius of the rigid wall now \[m\].
    pub fn radius(&self) -> f64 {
        self.0.radius()
    }

    /// The configuration.
    pub fn config(&self) -> &FlexibleMembraneConfig {
        self.0.config()
    }
}

impl<L: ContactLaw> Boundary<L> for RigidCylinder<L> {
    fn kind(&self) -> BoundaryKind {
        self.0.kind()
    }
    fn name(&self) -> &'static str {
        "RigidCylinder"
    }
    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()> {
        self.0.set_lateral_control(control)
    }
    fn set_axial_control(&mut self, control: AxialControl) -> Result<()> {
        self.0.set_axial_control(control)
    }
    fn lateral_control(&self) -> LateralControl {
        self.0.lateral_control()
    }
    fn axial_control(&self) -> AxialControl {
        self.0.axial_control()
    }
    fn set_isotropic_target(&mut self, target: f64) -> Result<()> {
        self.0.set_isotropic_target(target)
    }
    fn step(&mut self, world: &mut World<L>) -> Result<()> {
        self.0.step(world)
    }
    fn state(&self) -> BoundaryState {
        self.0.state()
    }
    fn lateral_stress_on_grains(&self) -> f64 {
        Boundary::lateral_stress_on_grains(&self.0)
    }
    fn reset_reference(&mut self) {
        self.0.reset_reference()
    }
    fn stable_time_step(&self, world: &World<L>) -> f64 {
        self.0.stable_time_step(world)
    }
    fn boundary_contacts(&self) -> Vec<Contact> {
        self.0.boundary_contacts()
    }
    fn energy(&self) -> BodyEnergy {
        self.0.energy()
    }
    fn specimen_extent(&self, world: &World<L>) -> Option<(Vec3, f64)> {
        self.0.specimen_extent(world)
    }
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        self.0.servo_compliance(world)
    }
    fn surface_mesh(&self) -> Option<SurfaceMesh> {
        None
    }
}

impl<L: ContactLaw> FlexibleMembrane<L> {
    /// The membrane boundary from the start: the membrane generated at `cfg.radius`
    /// between the platens (stress-free there), pressure 0 until a lateral control is set;
    /// the strain references are this geometry (the membrane's Eq. 8 volume). A sample
    /// compacted first in a rigid cylinder, as the paper's, starts from
    /// [`RigidCylinder::new`] instead.
    ///
    /// Errors: those of [`RigidCylinder::new`] and [`RigidCylinder::install_membrane`].
    pub fn new(world: &World<L>, cfg: FlexibleMembraneConfig) -> Result<Self> {
        let mut b = RigidCylinder::new(world, cfg)?.install_membrane()?;
        // Strains from the membrane's own volume (Eq. 8 on the inscribed polygon), not
        // from the rigid cylinder's pi R^2 H.
        b.reset_reference();
        Ok(b)
    }

    /// The rigid phase (the state inside a [`RigidCylinder`]).
    fn rigid(world: &World<L>, cfg: FlexibleMembraneConfig) -> Result<Self> {
        cfg.validate()?;
        if !matches!(world.domain(), Domain::Open) {
            return Err(BoundaryError::DomainMismatch(
                "FlexibleMembrane needs an open domain (membrane and platens bound the particles)",
            ));
        }
        let p = world.particles();
        let (d_mean, rho) = sample_scales(p);
        let base = world.law();
        let mut b = Self {
            cfg,
            n: p.len(),
            z: [cfg.z_bottom, cfg.z_top],
            v_top: 0.0,
            radius: cfg.radius,
            v_radius: 0.0,
            membrane: None,
            platen_law: base.surface_law(cfg.platen_friction),
            wall_law: base.surface_law(0.0),
            history: vec![ContactHistory::default(); 3 * p.len()],
            face_force: [0.0; 3],
            face_k: [0.0; 3],
            face_push: [0.0; 2],
            ring_force: [0.0; 2],
            contacts: Vec::new(),
            lateral: LateralControl::Fixed,
            axial: AxialControl::Fixed,
            ref_geom: [0.0; 3],
            energy: BodyEnergy::default(),
            d_mean,
            rho,
            r_max: p.max_radius(),
            saturated: false,
            kcache: PairStiffness::default(),
            retune_step: false,
            candidates: WallCandidates::default(),
            volume_cache: None,
            membrane_on_platens: 0,
        };
        b.check_inside(p, world.step_count())?;
        b.reset_reference();
        Ok(b)
    }

    /// Membrane mass scaling and damping for a quasi-static test on the grains of `world`
    /// with the mesh of `cfg` (its `membrane.material` and wrinkling are kept): the explicit
    /// speed-versus-accuracy knob of design §3, made from two rules.
    ///
    /// * `mass_scale` such that the node–contact limit `safety sqrt(s m_node / k)` of the
    ///   lightest free node under one contact of the stiffest grain (`k = 2 max(K_n, K_s)`,
    ///   the floor [`Boundary::stable_time_step`] uses) equals the grains' own limit
    ///   `world.stable_time_step()`: lighter nodes would cut the step, heavier ones only add
    ///   inertia (a membrane far heavier than the grains creeps so slowly that its
    ///   mass-proportional damping carries part of the cell pressure; measured:
    ///   docs/performance.md, "Membrane knobs" and "Figures moved from the API docs
    ///   (issue 18)").
    ///   At least 1.
    /// * `damping` (mass-proportional, 1/s) `= 2 zeta omega` with `omega` the node–contact
    ///   frequency at that mass and `zeta = damping_ratio`. Small on purpose: it only has to
    ///   calm the node ringing on the contacts; it also resists the membrane's creep into
    ///   the surface voids (membrane penetration), which takes tens of thousands of steps.
    ///   0.025 is what the tests use (the values it gives on the test sample:
    ///   docs/performance.md, "Membrane knobs"); a larger ratio creeps more slowly to the
    ///   same final state (0.1 did).
    ///
    /// Errors: [`BoundaryError::InvalidParameter`] for a bad setting or `damping_ratio`
    /// outside \[0, 1\]; cst-membrane errors as [`BoundaryError::Engine`].
    pub fn quasi_static_membrane(
        world: &World<L>,
        cfg: &FlexibleMembraneConfig,
        damping_ratio: f64,
    ) -> Result<MembraneConfig> {
        cfg.validate()?;
        check_param(
            "damping_ratio",
            damping_ratio,
            (0.0..=1.0).contains(&damping_ratio),
            "must be in [0, 1]",
        )?;
        let mut spec = CylinderSpec::square_cells(
            cfg.radius,
            cfg.z_top - cfg.z_bottom,
            cfg.z_bottom,
            cfg.n_circ,
        );
        if let Some(na) = cfg.n_axial {
            spec.n_axial = na;
        }
        let tube = cylinder(&spec)?;
        let unit = MembraneConfig {
            mass_scale: 1.0,
            ..cfg.membrane
        };
        let m = Membrane::new(tube.mesh, unit)?;
        let ring: std::collections::BTreeSet<usize> = tube
            .bottom_ring
            .iter()
            .chain(&tube.top_ring)
            .copied()
            .collect();
        let m_min = m
            .lumped_masses()
            .iter()
            .enumerate()
            .filter(|(i, _)| !ring.contains(i))
            .map(|(_, &m)| m)
            .fold(f64::INFINITY, f64::min);
        let s = world
            .law()
            .surface_law(0.0)
            .stiffness(world.particles().max_radius(), 0.0);
        let k = 2.0 * s.normal.max(s.tangential);
        let dt = world.stable_time_step() / world.config().safety_factor;
        if !(m_min.is_finite() && dt.is_finite()) {
            return Err(BoundaryError::InvalidParameter {
                name: "membrane mesh / grains",
                value: m_min,
                reason: "no free membrane node or no finite grain time step to scale against",
            });
        }
        let mass_scale = (k * dt * dt / m_min).max(1.0);
        let omega = (k / (mass_scale * m_min)).sqrt();
        Ok(MembraneConfig {
            mass_scale,
            damping: 2.0 * damping_ratio * omega,
            ..cfg.membrane
        })
    }

    /// The membrane in place of the rigid wall ([`RigidCylinder::install_membrane`]).
    fn install_membrane(&mut self) -> Result<()> {
        if self.membrane.is_some() {
            return Err(BoundaryError::Unsupported {
                boundary: "FlexibleMembrane",
                what: "installing a second membrane",
            });
        }
        let h = self.z[1] - self.z[0];
        let mut spec = CylinderSpec::square_cells(self.radius, h, self.z[0], self.cfg.n_circ);
        if let Some(na) = self.cfg.n_axial {
            spec.n_axial = na;
        }
        let tube = cylinder(&spec)?;
        let mut m = Membrane::new(tube.mesh, self.cfg.membrane)?;
        let caps = m.closing_caps(vec![tube.bottom_ring.clone(), tube.top_ring.clone()])?;
        m.prescribe_velocity(&tube.bottom_ring, Vec3::zeros())?;
        m.prescribe_velocity(&tube.top_ring, Vec3::new(0.0, 0.0, self.v_top))?;
        if let LateralControl::Stress { target } = self.lateral {
            m.set_pressure(target)?;
        }
        let law = self.wall_law.surface_law(self.cfg.membrane_friction);
        let mut body = CoupledMembrane::new(m, law, self.cfg.coupling)?;
        body.set_local_damping(self.cfg.membrane_local_damping)?;
        self.membrane = Some(MembranePart {
            body,
            caps,
            bottom_ring: tube.bottom_ring,
            top_ring: tube.top_ring,
            ring_radius: self.radius,
        });
        // The rigid wall's histories are gone with it.
        for h in &mut self.history[2 * self.n..] {
            *h = ContactHistory::default();
        }
        self.face_force[2] = 0.0;
        self.face_k[2] = 0.0;
        self.v_radius = 0.0;
        Ok(())
    }

    /// Switches the node mass scaling from the next step on (e.g. to shear a sample
    /// prepared with one setting under the other).
    pub fn set_node_mass_scaling(&mut self, mode: NodeMassScaling) -> Result<()> {
        // The limit changes without a neighbour-list rebuild: re-set the step to it.
        self.retune_step |= mode != self.cfg.node_mass_scaling;
        self.cfg.node_mass_scaling = mode;
        if mode == NodeMassScaling::Fixed {
            if let Some(m) = &mut self.membrane {
                m.body.membrane_mut().set_node_mass_floor(&[])?;
            }
        }
        Ok(())
    }

    /// The membrane, once installed.
    pub fn membrane(&self) -> Option<&Membrane> {
        self.membrane.as_ref().map(|m| m.body.membrane())
    }

    /// The coupled membrane (contacts of the last step, nodal forces), once installed.
    pub fn coupled_membrane(&self) -> Option<&CoupledMembrane<L>> {
        self.membrane.as_ref().map(|m| &m.body)
    }

    /// Platen elevations \[m\]: bottom, top.
    pub fn platens(&self) -> [f64; 2] {
        self.z
    }

    /// Rigid cylinder radius \[m\] (rigid phase), or the rings' radius once the membrane is on.
    pub fn radius(&self) -> f64 {
        self.membrane
            .as_ref()
            .map(|m| m.ring_radius)
            .unwrap_or(self.radius)
    }

    /// Normal force of the grains on the bottom and top platens \[N\], compression positive.
    pub fn platen_forces(&self) -> [f64; 2] {
        [self.face_force[0], self.face_force[1]]
    }

    /// Force of the membrane on the bottom and top platens through the clamped rings, along
    /// each platen's outward normal \[N\] (compression positive), from the last membrane
    /// step, plus the momentum per step of any membrane node the platen face stopped
    /// ([`membrane_nodes_on_platens`](Self::membrane_nodes_on_platens)); 0 in the rigid
    /// phase.
    pub fn ring_forces(&self) -> [f64; 2] {
        self.ring_force
    }

    /// Membrane nodes that the last step found inside a platen and put back on its surface
    /// (the platens are rigid cylinders of the rings' radius; a fold of the membrane near a
    /// ring would otherwise pass through them). 0 in the rigid phase and whenever the
    /// membrane stays clear of the platens.
    pub fn membrane_nodes_on_platens(&self) -> usize {
        self.membrane_on_platens
    }

    /// Mean radial stress the lateral boundary exerts on the grains \[Pa\], compression
    /// positive: the grains' share of the confinement, which the reported lateral stress
    /// (the cell pressure) leaves out.
    ///
    /// Membrane phase: the inward radial component of the membrane's contact forces on the
    /// grains (last step), over the inward radial projection of the lateral area that the
    /// free nodes carry (each triangle's vector area, a third to each of its nodes that is
    /// not clamped to a ring). The cell pressure on that area is exactly the pressure force
    /// of the free nodes, so a membrane without stiffness and inertia hands the grains the
    /// cell pressure itself; what differs is the membrane's own work:
    /// * its hoop tension adds about `N_theta / R` (`N_theta` the hoop force per unit
    ///   length \[N/m\], a Laplace law; 1.12 x the triangles' mean `N_theta / R` on a
    ///   stiffened membrane, tested). The tension comes from the bulge and, more, from the
    ///   stretch of a membrane draped over the surface grains: a few percent of the cell
    ///   pressure with the laboratory latex, more with a thick membrane and growing as the
    ///   sample is sheared (measured: docs/user-guide.md, "The confinement the grains
    ///   carry", and docs/performance.md, "Figures moved from the API docs (issue 18)");
    /// * the rows next to the rings hang part of their load on the rings, so the grains
    ///   carry less than the cell pressure there.
    ///
    /// Rigid phase: the wall's normal force over its area, as the lateral stress.
    pub fn lateral_stress_on_grains(&self) -> f64 {
        let Some(m) = &self.membrane else {
            return self.lateral_stress();
        };
        let inward = |x: &Vec3, v: &Vec3| {
            let rho = x.xy().norm();
            if rho > 0.0 {
                -(v.x * x.x + v.y * x.y) / rho
            } else {
                0.0
            }
        };
        let on_grains: f64 = m
            .body
            .contacts()
            .contacts()
            .iter()
            .map(|c| inward(&c.point, &c.force_on_sphere))
            .sum();
        let mem = m.body.membrane();
        let x = mem.positions();
        let mut area = 0.0;
        for t in mem.triangles() {
            // Outward vector area of the triangle over 3: the share of each node.
            let share = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]])) / 6.0;
            for &k in t {
                if !mem.is_prescribed(k) {
                    area -= inward(&x[k], &share);
                }
            }
        }
        on_grains / area
    }

    /// Axial force on platen `w` (0 bottom, 1 top) \[N\] that the reported stress and the
    /// servo use: the grains' only, the stress the sample carries (paper Fig. 9). The
    /// membrane wraps round the surface grains and carries part of the axial load to the
    /// platens through its clamped rings ([`ring_forces`](Self::ring_forces)), differently at
    /// the top and the bottom: on the consolidated test sample the grains load the bottom
    /// platen 7.8 % less than the top one, the membrane lifting them by the difference,
    /// while grains plus rings (a load cell) agree within 1 % (tested).
    fn platen_force(&self, w: usize) -> f64 {
        self.face_force[w]
    }

    /// Settings.
    pub fn config(&self) -> &FlexibleMembraneConfig {
        &self.cfg
    }

    fn platen_area(&self) -> f64 {
        {
            let r = self.radius();
            PI * (r * r)
        }
    }

    fn volume(&self) -> f64 {
        match &self.membrane {
            Some(m) => {
                let steps = m.body.membrane().time().1;
                match self.volume_cache {
                    Some((k, v)) if k == steps => v,
                    _ => m.body.membrane().enclosed_volume(&m.caps),
                }
            }
            None => PI * self.radius * self.radius * (self.z[1] - self.z[0]),
        }
    }

    fn geometry(&self) -> [f64; 3] {
        let h = self.z[1] - self.z[0];
        let v = self.volume();
        [h, 2.0 * (v / (PI * h)).sqrt(), v]
    }

    fn lateral_stress(&self) -> f64 {
        match &self.membrane {
            Some(m) => m.body.membrane().pressure(),
            None => {
                let area = 2.0 * PI * self.radius * (self.z[1] - self.z[0]);
                self.face_force[2] / area
            }
        }
    }

    fn p_ref(&self) -> f64 {
        match self.lateral {
            LateralControl::Stress { target } => target,
            _ => self.lateral_stress(),
        }
    }

    /// The Eq. 8 volume must stay positive: nodes that are all finite can still enclose a
    /// negative volume once the membrane has folded through itself, and the equivalent
    /// diameter `2 sqrt(V / (pi H))` would then be NaN at the next record.
    fn check_volume(&self, step: u64) -> Result<()> {
        let volume = self.volume();
        if volume.is_finite() && volume > 0.0 {
            return Ok(());
        }
        Err(BoundaryError::MembraneCollapsed {
            volume,
            reference: self.ref_geom[2],
            step,
        })
    }

    fn check_inside(&self, p: &Particles, step: u64) -> Result<()> {
        let r_out = match &self.membrane {
            Some(m) => m
                .body
                .membrane()
                .positions()
                .iter()
                .map(|x| x.xy().norm())
                .fold(0.0, f64::max),
            None => self.radius,
        };
        for i in 0..p.len() {
            let x = p.position[i];
            let inside = x.z >= self.z[0] && x.z <= self.z[1] && x.xy().norm() <= r_out;
            if !inside {
                return Err(BoundaryError::ParticleOutside {
                    index: i,
                    position: x.into(),
                    step,
                });
            }
        }
        Ok(())
    }

    /// Platen and rigid-wall forces into the sink; membrane contacts too.
    fn add_forces(&mut self, p: &Particles, dt: f64, sink: &mut ForceSink<'_>) -> Result<()> {
        self.contacts.clear();
        self.face_force = [0.0; 3];
        self.face_k = [0.0; 3];
        self.face_push = [0.0; 2];
        let mut stored = 0.0;
        let n = self.n;
        for w in 0..3 {
            if w == 2 && self.membrane.is_some() {
                break;
            }
            let law = if w < 2 {
                &self.platen_law
            } else {
                &self.wall_law
            };
            for &i in &self.candidates.lists[w] {
                let i = i as usize;
                let x = p.position[i];
                let (point, n_in, vel) = match w {
                    0 => (Vec3::new(x.x, x.y, self.z[0]), Vec3::z(), Vec3::zeros()),
                    1 => (
                        Vec3::new(x.x, x.y, self.z[1]),
                        -Vec3::z(),
                        Vec3::new(0.0, 0.0, self.v_top),
                    ),
                    _ => {
                        let rho = x.xy().norm();
                        // A centre on the axis has no radial direction; it is R away from
                        // the wall, far out of reach (the wall radius exceeds any grain).
                        let er = if rho > 0.0 {
                            Vec3::new(x.x / rho, x.y / rho, 0.0)
                        } else {
                            Vec3::x()
                        };
                        (
                            Vec3::new(er.x * self.radius, er.y * self.radius, x.z),
                            -er,
                            er * self.v_radius,
                        )
                    }
                };
                let gap = (x - point).dot(&n_in);
                let h = &mut self.history[w * n + i];
                if gap >= p.radius[i] && h.is_fresh() {
                    continue;
                }
                let (c, lost) = plane_contact(law, &sphere(p, i), point, n_in, vel, h, dt);
                self.energy.dissipated += lost;
                if let Some(c) = c {
                    sink.add(i, c.force, c.torque)?;
                    self.face_force[w] += c.force.dot(&n_in);
                    if w < 2 {
                        self.face_push[w] += c.force.z;
                    }
                    self.face_k[w] += law.stiffness(p.radius[i], 0.0).normal;
                    self.energy.dissipated += c.output.friction_dissipation
                        + c.output.rolling_dissipation
                        + c.output.viscous_dissipation;
                    stored +=
                        law.stored_energy(p.radius[i], 0.0, c.overlap, &self.history[w * n + i]);
                    if let Ok(k) = Contact::between(i, n + w, x, c.point, -c.force) {
                        self.contacts.push(k);
                    }
                }
            }
        }
        if let Some(m) = &mut self.membrane {
            // Its contacts' records stay in the coupled membrane until the next step;
            // `boundary_contacts` reads them from there when asked.
            m.body.compute_contacts(p, dt, sink)?;
            stored += m.body.contacts().energy().stored_elastic;
        }
        self.energy.stored_elastic = stored;
        Ok(())
    }

    /// Servo velocities from this step's forces, then platens, wall and membrane move.
    fn advance(&mut self, dt: f64, safety: f64) -> Result<()> {
        // Node mass scaling: the masses that put every node's contact limit at this step,
        // from the contacts that act in it.
        let floor = match (&self.membrane, self.cfg.node_mass_scaling) {
            (Some(m), NodeMassScaling::ToGrainStep) => {
                let target = dt / safety;
                let mut row = self.node_rows(m);
                for k in &mut row {
                    *k *= target * target;
                }
                Some(row)
            }
            _ => None,
        };
        let servo = self.cfg.servo;
        let mut saturated = false;
        self.v_top = match self.axial {
            AxialControl::Fixed => 0.0,
            AxialControl::StrainRate { rate, .. } => -rate * self.ref_geom[0],
            AxialControl::TrueStrainRate { rate, .. } => -rate * (self.z[1] - self.z[0]),
            AxialControl::Stress { target } => {
                let area = self.platen_area();
                let (u, sat) = servo_speed(
                    self.platen_force(1) / area,
                    target,
                    area,
                    self.face_k[1],
                    dt,
                    servo.alpha,
                    servo.max_platen_speed,
                );
                saturated |= sat;
                u
            }
        };
        if self.membrane.is_none() {
            self.v_radius = match self.lateral {
                LateralControl::Stress { target } => {
                    let area = 2.0 * PI * self.radius * (self.z[1] - self.z[0]);
                    let (u, sat) = servo_speed(
                        self.lateral_stress(),
                        target,
                        area,
                        self.face_k[2],
                        dt,
                        servo.alpha,
                        servo.max_lateral_speed,
                    );
                    saturated |= sat;
                    u
                }
                _ => 0.0,
            };
            self.radius += self.v_radius * dt;
        }
        let before = self.z;
        self.z[1] += self.v_top * dt;
        for w in 0..2 {
            self.energy.work_input += self.face_push[w] * (self.z[w] - before[w]);
        }
        if let Some(m) = &mut self.membrane {
            if let Some(floor) = &floor {
                m.body.membrane_mut().set_node_mass_floor(floor)?;
            }
            let v = Vec3::new(0.0, 0.0, self.v_top);
            let mm = m.body.membrane_mut();
            mm.prescribe_velocity(&m.top_ring, v)?;
            mm.prescribe_velocity(&m.bottom_ring, Vec3::zeros())?;
            m.body.step_membrane(dt)?;
            // cst-membrane: minus the net nodal force of a prescribed node is what its
            // support supplies, so the net force is what the membrane puts on the platen.
            let f = m.body.membrane().nodal_forces();
            self.ring_force = [
                -m.bottom_ring.iter().map(|&i| f[i].z).sum::<f64>(),
                m.top_ring.iter().map(|&i| f[i].z).sum::<f64>(),
            ];
            let (count, push) = keep_out_of_platens(m, self.z, self.v_top, dt)?;
            self.membrane_on_platens = count;
            self.ring_force[0] += push[0];
            self.ring_force[1] += push[1];
        }
        self.saturated = saturated;
        Ok(())
    }

    /// The stable step of each part (safety factor included) with a given pair-stiffness
    /// cache; `elements`: the membrane's element limit without the safety factor, when the
    /// caller has it already (the element pass run ahead by `prepare_step`).
    ///
    /// `nodes`: whether to compute the membrane nodes' limit (infinite otherwise): the
    /// step itself skips it under [`NodeMassScaling::ToGrainStep`], where it does not bind
    /// and the node rows are built once, for the masses, in `advance`.
    fn limits_with(
        &self,
        world: &World<L>,
        cache: &PairStiffness,
        elements: Option<f64>,
        nodes: bool,
    ) -> TimeStepLimits {
        let p = world.particles();
        let skin = world.skin();
        let safety = world.config().safety_factor;
        let mut k_extra = vec![0.0; p.len()];
        // Every particle within `r + skin` of a platen or the rigid wall is a candidate
        // (WallCandidates); the others add nothing here.
        let walls = self.wall_positions();
        let near_walls = self.candidates.near_any(world, &walls[..self.wall_count()]);
        for &i in near_walls.iter() {
            let i = i as usize;
            let k = &mut k_extra[i];
            let (x, r) = (p.position[i], p.radius[i]);
            let s = self.platen_law.stiffness(r, 0.0);
            let mut near = 0.0;
            if x.z - self.z[0] < r + skin {
                near += 1.0;
            }
            if self.z[1] - x.z < r + skin {
                near += 1.0;
            }
            if self.membrane.is_none() && self.radius - x.xy().norm() < r + skin {
                near += 1.0;
            }
            *k += near * (s.normal + s.tangential);
        }
        let (mut nodes_dt, mut elements_dt) = (f64::INFINITY, f64::INFINITY);
        if let Some(m) = &self.membrane {
            for c in m.body.contacts().contacts() {
                if let Some(k) = k_extra.get_mut(c.sphere as usize) {
                    *k += 2.0 * c.stiffness;
                }
            }
            let mem = m.body.membrane();
            elements_dt = elements.unwrap_or_else(|| mem.critical_time_step().dt);
            if nodes {
                let row = self.node_rows(m);
                let masses = mem.node_masses();
                // The root of the minimum ratio (the same bits as the minimum root).
                let m_over_k = masses
                    .iter()
                    .zip(&row)
                    .fold(f64::INFINITY, |a, (m_i, k_i)| a.min(m_i / k_i));
                nodes_dt = m_over_k.sqrt();
            }
        }
        let ratios = k_extra
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(i, &k)| {
                if k > 0.0 {
                    let r = p.radius[i];
                    (
                        p.mass[i] / (cache.kt[i] + k),
                        p.inertia[i] / (cache.kr[i] + k * r * r),
                    )
                } else {
                    (f64::INFINITY, f64::INFINITY)
                }
            });
        let grains_dt = stable_step_of_ratios(ratios);
        TimeStepLimits {
            grains: cache.world_dt,
            grains_with_boundary: (safety * grains_dt).min(cache.world_dt),
            membrane_nodes: safety * nodes_dt,
            membrane_elements: safety * elements_dt,
        }
    }

    /// Per membrane node, its Gershgorin row under this step's contacts \[N/m\]: one full
    /// contact of the stiffest grain (so that a new contact does not drop the limit) plus
    /// `2 k |lambda|` per contact on its triangles.
    fn node_rows(&self, m: &MembranePart<L>) -> Vec<f64> {
        let mem = m.body.membrane();
        let s = self.wall_law.stiffness(self.r_max, 0.0);
        let k_min = 2.0 * s.normal.max(s.tangential);
        let mut row = vec![k_min; mem.n_nodes()];
        for c in m.body.contacts().contacts() {
            let ids = mem.triangles()[c.triangle as usize];
            for a in 0..3 {
                row[ids[a]] += 2.0 * c.stiffness * c.barycentric[a].abs();
            }
        }
        row
    }

    /// Positions of the plane walls for [`WallCandidates`]: bottom and top platen
    /// elevations, the rigid wall's radius \[m\].
    fn wall_positions(&self) -> [f64; 3] {
        [self.z[0], self.z[1], self.radius]
    }

    /// The plane walls in use: the platens, and the rigid wall until the membrane is on.
    fn wall_count(&self) -> usize {
        if self.membrane.is_some() {
            2
        } else {
            3
        }
    }

    fn refresh_candidates(&mut self, world: &World<L>) {
        let p = world.particles();
        let (walls, history, n) = (self.wall_positions(), &self.history, self.n);
        let count = self.wall_count();
        self.candidates.refresh(
            world,
            &walls[..count],
            |w, i| {
                let x = p.position[i];
                match w {
                    0 => x.z - walls[0],
                    1 => walls[1] - x.z,
                    _ => walls[2] - x.xy().norm(),
                }
            },
            |w, i| history[w * n + i].is_fresh(),
        );
    }

    /// Combined limit (safety factor included): the minimum of the parts that bind (the
    /// membrane nodes not under [`NodeMassScaling::ToGrainStep`]).
    fn limit_of(&self, l: &TimeStepLimits) -> f64 {
        let mut dt = l.grains_with_boundary.min(l.membrane_elements);
        if self.cfg.node_mass_scaling == NodeMassScaling::Fixed {
            dt = dt.min(l.membrane_nodes);
        }
        dt
    }

    /// The stable step of each part of the run as it stands (grains, grains with their
    /// boundary contacts, membrane nodes, membrane elements), safety factor included: what
    /// sets the step, and by how much. Recomputes the grains' stiffness sums if the world
    /// rebuilt its list since the last step.
    pub fn time_step_limits(&self, world: &World<L>) -> TimeStepLimits {
        if self.kcache.is_current(world) && self.kcache.kt.len() == world.particles().len() {
            self.limits_with(world, &self.kcache, None, true)
        } else {
            let mut cache = PairStiffness::default();
            cache.refresh(world);
            self.limits_with(world, &cache, None, true)
        }
    }
}

impl<L: ContactLaw> Boundary<L> for FlexibleMembrane<L> {
    fn kind(&self) -> BoundaryKind {
        BoundaryKind::FlexibleMembrane
    }

    fn name(&self) -> &'static str {
        "FlexibleMembrane"
    }

    /// `Stress` (rigid phase: wall servo; membrane phase: the cell pressure, a follower
    /// load) and, in the rigid phase only, `Fixed`. `ConstantVolume` is unsupported (use
    /// the undrained law on the membrane pressure instead).
    ///
    /// In the membrane phase a negative target is accepted: a net internal pressure that
    /// inflates the membrane (the membrane alone under inflation, or an effective cell
    /// pressure `sigma_c - u` that an undrained law drove below zero). In the rigid phase
    /// the target must be >= 0 (a wall cannot pull).
    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()> {
        match (control, &self.membrane) {
            (LateralControl::Stress { target }, Some(_)) if target.is_finite() => {}
            _ => control.validate()?,
        }
        match (control, &mut self.membrane) {
            (LateralControl::Stress { target }, Some(m)) => {
                m.body.membrane_mut().set_pressure(target)?;
            }
            (LateralControl::Stress { .. }, None) | (LateralControl::Fixed, None) => {}
            (LateralControl::Fixed, Some(_)) => {
                return Err(BoundaryError::Unsupported {
                    boundary: "FlexibleMembrane",
                    what: "a fixed lateral boundary once the membrane is on",
                })
            }
            (LateralControl::ConstantVolume, _) => {
                return Err(BoundaryError::Unsupported {
                    boundary: "FlexibleMembrane",
                    what: "constant-volume lateral control (drive the cell pressure instead)",
                })
            }
        }
        self.lateral = control;
        Ok(())
    }

    fn set_axial_control(&mut self, control: AxialControl) -> Result<()> {
        check_axial(
            &control,
            &self.cfg.servo,
            self.ref_geom[0],
            self.d_mean,
            self.rho,
            self.p_ref(),
        )?;
        self.axial = control;
        Ok(())
    }

    fn lateral_control(&self) -> LateralControl {
        self.lateral
    }

    fn axial_control(&self) -> AxialControl {
        self.axial
    }

    fn step(&mut self, world: &mut World<L>) -> Result<()> {
        check_particle_count(self.n, world)?;
        // A cache read from a file written for another sample is refilled, not indexed.
        if self.kcache.kt.len() != self.n {
            self.kcache.valid = false;
        }
        let event = self.kcache.refresh(world) | std::mem::take(&mut self.retune_step);
        self.refresh_candidates(world);
        // The membrane's element pass of this step, run now for its limit and reused by
        // its step (the same bits as running it there).
        let elements = self
            .membrane
            .as_mut()
            .map(|m| m.body.membrane_mut().prepare_step().dt);
        let nodes = self.cfg.node_mass_scaling == NodeMassScaling::Fixed;
        let limits = self.limits_with(world, &self.kcache, elements, nodes);
        apply_time_step(world, self.cfg.time_step, self.limit_of(&limits), event)?;
        world.compute_forces()?;
        // After a neighbour-list rebuild, at the positions it was built from.
        self.refresh_candidates(world);
        {
            let (p, _, dt, mut sink) = world.force_sink();
            self.add_forces(p, dt, &mut sink)?;
        }
        world.integrate()?;
        self.advance(world.time_step(), world.config().safety_factor)?;
        // The Eq. 8 volume of this step, read by the checks, the state and the records
        // until the membrane moves again.
        self.volume_cache = None;
        self.volume_cache = self
            .membrane
            .as_ref()
            .map(|m| (m.body.membrane().time().1, self.volume()));
        self.check_volume(world.step_count())?;
        self.check_inside(world.particles(), world.step_count())
    }

    fn state(&self) -> BoundaryState {
        let g = self.geometry();
        let r = self.ref_geom;
        let lat = self.lateral_stress();
        let area = self.platen_area();
        let eps_l = -(g[1] - r[1]) / r[1];
        BoundaryState {
            kind: BoundaryKind::FlexibleMembrane,
            volume: g[2],
            height: g[0],
            lateral_size: [g[1], g[1]],
            axial_strain: -(g[0] - r[0]) / r[0],
            lateral_strain: [eps_l, eps_l],
            volumetric_strain: -(g[2] - r[2]) / r[2],
            axial_stress_top: self.platen_force(1) / area,
            axial_stress_bottom: self.platen_force(0) / area,
            lateral_stress: [lat, lat],
            saturated: self.saturated,
        }
    }

    fn lateral_stress_on_grains(&self) -> f64 {
        FlexibleMembrane::lateral_stress_on_grains(self)
    }

    fn reset_reference(&mut self) {
        self.ref_geom = self.geometry();
    }

    fn stable_time_step(&self, world: &World<L>) -> f64 {
        self.limit_of(&self.time_step_limits(world))
    }

    /// `j = n_particles + 0` bottom platen, `+ 1` top platen, `+ 2` the rigid wall (rigid
    /// phase) or `+ 2 + t` membrane triangle `t`.
    fn boundary_contacts(&self) -> Vec<Contact> {
        let mut all = self.contacts.clone();
        if let Some(m) = &self.membrane {
            let n = self.n;
            // A boundary saved before the membrane's contacts were read from its records
            // holds them here too.
            all.retain(|c| c.j < n + 2);
            all.extend(m.body.contacts().contacts().iter().filter_map(|r| {
                Contact::between(
                    r.sphere as usize,
                    n + 2 + r.triangle as usize,
                    r.centre,
                    r.point,
                    -r.force_on_sphere,
                )
                .ok()
            }));
        }
        all
    }

    fn energy(&self) -> BodyEnergy {
        let mut e = self.energy;
        if let Some(m) = &self.membrane {
            e.stored_elastic += m.body.membrane().strain_energy();
            e.dissipated += m.body.contacts().energy().dissipated;
        }
        e
    }

    fn specimen_extent(&self, _world: &World<L>) -> Option<(Vec3, f64)> {
        let [zb, zt] = self.platens();
        Some((
            Vec3::new(0.0, 0.0, 0.5 * (zb + zt)),
            self.state().lateral_size[0],
        ))
    }

    /// The cell pressure is a load on the membrane, not a servo: the lateral target is
    /// applied as given, so the lateral compliance is 0. The top platen is a stress servo
    /// in cyclic tests: `dz = dsigma A / k`, `d eps_v = dz / H`.
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        let p = world.particles();
        let law = world.law();
        let s = self.state();
        let n = p.len();
        let k: f64 = self
            .boundary_contacts()
            .iter()
            .filter(|c| c.j == n + 1)
            .map(|c| law.stiffness(p.radius[c.i], 0.0).normal)
            .sum();
        let area = s.volume / s.height;
        let ax = if k > 0.0 { area / (k * s.height) } else { 0.0 };
        [0.0, ax]
    }

    fn surface_mesh(&self) -> Option<SurfaceMesh> {
        let m = self.membrane()?;
        Some(SurfaceMesh {
            positions: m.positions().to_vec(),
            displacement: m
                .positions()
                .iter()
                .zip(m.reference_positions())
                .map(|(x, x0)| x - x0)
                .collect(),
            triangles: m.triangles().to_vec(),
        })
    }
}
