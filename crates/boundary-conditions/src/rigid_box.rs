//! Six planar rigid walls: four frictionless lateral walls servo-controlled, two platens.

use crate::boundary::{Boundary, BoundaryKind, BoundaryState};
use crate::common::{
    apply_time_step, check_axial, check_particle_count, sample_scales, servo_speed,
    stable_step_of_ratios, PairStiffness, WallCandidates,
};
use crate::control::{AxialControl, LateralControl, ServoConfig, TimeStepPolicy};
use crate::error::{check_param, BoundaryError, Result};
use dem_core::law::{
    plane_geometry, release_history, ContactGeometry, SphereState, SurfaceContact,
};
use dem_core::ContactLaw;
use dem_core::{
    BodyEnergy, ContactHistory, Domain, ExternalBody, ForceSink, Particles, Vec3, World,
};
use granular_stats::Contact;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;

/// Number of walls.
pub const WALLS: usize = 6;
/// Wall index of the bottom platen (lower Z face).
pub const BOTTOM: usize = 4;
/// Wall index of the top platen (upper Z face).
pub const TOP: usize = 5;

/// Settings of a [`RigidBox`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidBoxConfig {
    /// Lower corner of the box \[m\] (wall positions x-, y-, bottom platen).
    pub lo: Vec3,
    /// Upper corner \[m\] (x+, y+, top platen).
    pub hi: Vec3,
    /// Sliding friction between particles and the platens \[-\], >= 0. Default 0
    /// (frictionless, the paper's rigid-wall case). Lateral walls are always frictionless
    /// (design §2).
    pub platen_friction: f64,
    /// Servo settings.
    pub servo: ServoConfig,
    /// Time-step policy.
    pub time_step: TimeStepPolicy,
    /// Move both platens, each at half the axial speed towards the other, so that the
    /// specimen's mid-height stays where it is (what several DEM codes do); default false:
    /// the top platen alone, the bottom one fixed (the paper's, a laboratory press's). The
    /// height, and so the axial strain and its rate, change alike in both. Absent in a
    /// file: false.
    #[serde(default, skip_serializing_if = "is_false")]
    pub two_platens: bool,
}

fn is_false(v: &bool) -> bool {
    !*v
}

impl RigidBoxConfig {
    /// A box from its corners \[m\] with default servo, frictionless platens, auto time step.
    pub fn new(lo: Vec3, hi: Vec3) -> Self {
        Self {
            lo,
            hi,
            platen_friction: 0.0,
            servo: ServoConfig::default(),
            time_step: TimeStepPolicy::Auto,
            two_platens: false,
        }
    }
}

/// One wall–particle contact of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallContact {
    /// Wall index: 0 x-, 1 x+, 2 y-, 3 y+, 4 bottom, 5 top.
    pub wall: usize,
    /// Particle index.
    pub particle: usize,
    /// Particle centre \[m\].
    pub centre: Vec3,
    /// Contact point \[m\].
    pub point: Vec3,
    /// Force of the wall on the particle \[N\].
    pub force_on_particle: Vec3,
    /// Overlap \[m\].
    pub overlap: f64,
}

/// Six planar rigid walls around the particles (design §9): walls 0–3 are the lateral
/// faces x-, x+, y-, y+ (frictionless, servo-controlled to the lateral stress or moved to
/// keep the volume), wall 4 the fixed bottom platen and wall 5 the top platen (driven by
/// the axial control). The walls are infinite planes, so corners are closed and no grain
/// can slip past an edge.
///
/// Wall–particle contacts use the world's law with `R2 = 0`, the face's friction and no
/// rolling resistance ([`dem_core::ContactLaw::surface_law`]), with a [`ContactHistory`] per (wall, particle).
/// Walls are kinematic (PFC/YADE style): their velocity comes from the servo, their mass
/// plays no role. The stress on a face is the normal force of the grains on it over the
/// current face area (compression positive).
///
/// Works with `Domain::Open` worlds only.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RigidBox<L> {
    #[serde(skip)]
    _law: PhantomData<fn() -> L>,
    cfg: RigidBoxConfig,
    n: usize,
    /// Wall coordinate along its axis \[m\].
    pos: [f64; WALLS],
    /// Wall velocity along its axis (+ = towards +axis) \[m/s\], used during the next step.
    vel: [f64; WALLS],
    history: Vec<ContactHistory>,
    /// Normal force of the grains on each wall \[N\], compression positive.
    face_force: [f64; WALLS],
    /// Sum of contact normal stiffnesses on each wall \[N/m\].
    face_k: [f64; WALLS],
    /// Axis component of the total force of each wall on the grains \[N\].
    face_push: [f64; WALLS],
    contacts: Vec<WallContact>,
    lateral: LateralControl,
    axial: AxialControl,
    /// Reference sizes Wx0, Wy0, H0 \[m\] for strains.
    ref_size: [f64; 3],
    /// Volume, widths and centre kept by constant-volume mode.
    cv: Option<(f64, [f64; 2], [f64; 2])>,
    energy: BodyEnergy,
    d_mean: f64,
    rho: f64,
    saturated: bool,
    measured: bool,
    /// Sum of the lateral servos' stress errors \[Pa\] per axis since the lateral control
    /// became a stress control ([`ServoConfig::integral_gain`]).
    #[serde(default, skip_serializing_if = "is_zero_pair")]
    lateral_integral: [f64; 2],
    /// Saved, not rebuilt on load (see [`PairStiffness`]). Missing in checkpoints written
    /// before it was saved: then rebuilt at the first step.
    #[serde(default)]
    kcache: PairStiffness,
    /// The particles the per-step wall loops visit (see [`WallCandidates`]).
    #[serde(skip)]
    candidates: WallCandidates,
    /// Per wall, the last step's law calls (work buffers of `add_wall_forces`).
    #[serde(skip)]
    wall_hits: Vec<Vec<WallHit>>,
}

fn is_zero_pair(v: &[f64; 2]) -> bool {
    *v == [0.0; 2]
}

/// One particle's law call against one wall in a step: the energy the history lost, and
/// the contact with its stored energy if there is one.
#[derive(Debug, Clone)]
struct WallHit {
    particle: usize,
    lost: f64,
    contact: Option<(dem_core::law::SurfaceContact, f64)>,
}

/// Candidates per block of `add_wall_forces`' two passes (geometry and carry, then laws).
const WALL_BLOCK: usize = 16;

/// What the first pass of `add_wall_forces` found for one candidate.
#[derive(Clone, Copy)]
enum Probe {
    /// Clear of the wall with a fresh history: no law call, no record.
    Clear,
    /// Clear of the wall but with a history to release.
    Released,
    /// Touching, its history already carried onto this frame.
    Touching(ContactGeometry),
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

impl<L: ContactLaw> RigidBox<L> {
    /// Replaces the servo settings (gain, speed caps, integral action, inertia cap), e.g.
    /// a faster servo for shearing than for compaction. Errors:
    /// [`BoundaryError::InvalidParameter`] naming a bad field (the box is unchanged).
    pub fn set_servo(&mut self, servo: ServoConfig) -> Result<()> {
        servo.validate()?;
        self.cfg.servo = servo;
        Ok(())
    }

    /// The walls' energy account \[J\]: the elastic energy stored in the wall contacts, what
    /// friction and damping at the walls dissipated so far, and the work of the moving walls
    /// on the grains. The same value as
    /// [`Boundary::energy`] and [`ExternalBody::energy`]; this inherent method is what
    /// `boxed.energy()` calls when both traits are in scope.
    pub fn energy(&self) -> BodyEnergy {
        self.energy
    }

    /// The largest stable time step \[s\] of the particles with the wall contacts, safety
    /// factor included: [`Boundary::stable_time_step`], as an inherent method so that
    /// `boxed.stable_time_step(&world)` is not ambiguous with [`ExternalBody`] in scope
    /// (whose own `stable_time_step` reports no limit: on that path the caller keeps the
    /// step below this one).
    pub fn stable_time_step(&self, world: &World<L>) -> f64 {
        <Self as Boundary<L>>::stable_time_step(self, world)
    }

    /// Builds the box around the particles of `world`. Controls start as `Fixed`.
    ///
    /// The box measures the wall forces of the particles as they stand (normal forces, the
    /// contact histories being fresh), so [`Boundary::state`] reports the stresses of a
    /// packing that is already under load before the first step.
    ///
    /// Errors: [`BoundaryError::ZeroSize`] for `hi <= lo` on an axis or non-finite corners,
    /// [`BoundaryError::InvalidParameter`] for a bad friction or servo setting,
    /// [`BoundaryError::DomainMismatch`] for a periodic world,
    /// [`BoundaryError::ParticleOutside`] for a particle centre outside the box.
    pub fn new(world: &World<L>, cfg: RigidBoxConfig) -> Result<Self> {
        if !matches!(world.domain(), Domain::Open) {
            return Err(BoundaryError::DomainMismatch(
                "RigidBox needs an open domain (its walls bound the particles)",
            ));
        }
        for a in 0..3 {
            let w = cfg.hi[a] - cfg.lo[a];
            if !(w.is_finite() && w > 0.0) {
                return Err(BoundaryError::ZeroSize { axis: a, value: w });
            }
        }
        check_param(
            "platen_friction",
            cfg.platen_friction,
            cfg.platen_friction >= 0.0,
            "must be finite and >= 0",
        )?;
        cfg.servo.validate()?;
        let p = world.particles();
        for i in 0..p.len() {
            let x = p.position[i];
            if (0..3).any(|a| !(x[a] >= cfg.lo[a] && x[a] <= cfg.hi[a])) {
                return Err(BoundaryError::ParticleOutside {
                    index: i,
                    position: x.into(),
                    step: world.step_count(),
                });
            }
        }
        let (d_mean, rho) = sample_scales(p);
        let pos = [cfg.lo.x, cfg.hi.x, cfg.lo.y, cfg.hi.y, cfg.lo.z, cfg.hi.z];
        let mut b = Self {
            _law: PhantomData,
            cfg,
            n: p.len(),
            pos,
            vel: [0.0; WALLS],
            history: vec![ContactHistory::default(); WALLS * p.len()],
            face_force: [0.0; WALLS],
            face_k: [0.0; WALLS],
            face_push: [0.0; WALLS],
            contacts: Vec::new(),
            lateral: LateralControl::Fixed,
            axial: AxialControl::Fixed,
            ref_size: [0.0; 3],
            cv: None,
            energy: BodyEnergy::default(),
            d_mean,
            rho,
            saturated: false,
            measured: false,
            lateral_integral: [0.0; 2],
            kcache: PairStiffness::default(),
            candidates: WallCandidates::default(),
            wall_hits: Vec::new(),
        };
        b.reset_reference_sizes();
        b.measure_walls(world)?;
        Ok(b)
    }

    /// The wall forces of the particles as they stand, so that a box built around a packing
    /// that is already under load (consolidated by another code, read from a file) reports
    /// its stresses before its first step and a test can start from it. The histories are
    /// fresh, so these are the normal forces only; nothing else is kept (histories, energy,
    /// candidates and the servo's reference stay as a new box has them), and the first step
    /// computes the forces again from the same state.
    fn measure_walls(&mut self, world: &World<L>) -> Result<()> {
        let n = self.n;
        let (history, energy) = (self.history.clone(), self.energy);
        let mut force = vec![Vec3::zeros(); n];
        let mut torque = vec![Vec3::zeros(); n];
        let mut sink = ForceSink::new(&mut force, &mut torque)?;
        self.candidates.list_all(WALLS, n);
        let r = self.add_wall_forces(world.particles(), world.law(), world.time_step(), &mut sink);
        self.candidates = WallCandidates::default();
        self.history = history;
        self.energy = energy;
        self.measured = false;
        r?;
        Ok(())
    }

    fn reset_reference_sizes(&mut self) {
        self.ref_size = self.sizes();
    }

    /// Current sizes `[Wx, Wy, H]` \[m\].
    pub fn sizes(&self) -> [f64; 3] {
        [
            self.pos[1] - self.pos[0],
            self.pos[3] - self.pos[2],
            self.pos[5] - self.pos[4],
        ]
    }

    /// Wall coordinates along their axes \[m\]: x-, x+, y-, y+, bottom, top.
    pub fn wall_positions(&self) -> [f64; WALLS] {
        self.pos
    }

    /// Wall velocities along their axes \[m/s\] (+ = towards +axis) for the next step.
    pub fn wall_velocities(&self) -> [f64; WALLS] {
        self.vel
    }

    /// Normal force of the grains on each wall \[N\] at the last step, compression positive.
    pub fn wall_forces(&self) -> [f64; WALLS] {
        self.face_force
    }

    /// Sum of the normal stiffnesses of the contacts on each wall \[N/m\] (the servo's `k`).
    pub fn wall_stiffness(&self) -> [f64; WALLS] {
        self.face_k
    }

    /// Wall–particle contacts of the last step.
    pub fn wall_contacts(&self) -> &[WallContact] {
        &self.contacts
    }

    /// Settings.
    pub fn config(&self) -> &RigidBoxConfig {
        &self.cfg
    }

    /// Area of wall `w` \[m^2\] from the current sizes.
    fn area(&self, w: usize) -> f64 {
        let s = self.sizes();
        match w / 2 {
            0 => s[1] * s[2],
            1 => s[0] * s[2],
            _ => s[0] * s[1],
        }
    }

    fn face_stress(&self, w: usize) -> f64 {
        self.face_force[w] / self.area(w)
    }

    /// Inward unit normal of wall `w`.
    fn inward(w: usize) -> Vec3 {
        let mut n = Vec3::zeros();
        n[w / 2] = if w % 2 == 0 { 1.0 } else { -1.0 };
        n
    }

    fn p_ref(&self) -> f64 {
        match self.lateral {
            LateralControl::Stress { target } => target,
            _ => {
                if self.measured {
                    self.snapshot().mean_stress()
                } else {
                    0.0
                }
            }
        }
    }

    fn refresh_candidates(&mut self, world: &World<L>) {
        let p = world.particles();
        let (pos, history, n) = (self.pos, &self.history, self.n);
        self.candidates.refresh(
            world,
            &pos,
            |w, i| (p.position[i][w / 2] - pos[w]) * Self::inward(w)[w / 2],
            |w, i| history[w * n + i].is_fresh(),
        );
    }

    fn wall_limit(&mut self, world: &World<L>) -> (f64, bool) {
        let event = self.kcache.refresh(world);
        // Only a rebuild counts as an event (the step may then rise again); a grain coming
        // near a wall can only lower the limit, which the policy handles every step.
        (self.limit_with(world, &self.kcache), event)
    }

    /// Combined limit of the particles and the walls with a given pair-stiffness cache.
    fn limit_with(&self, world: &World<L>, cache: &PairStiffness) -> f64 {
        let p = world.particles();
        let law = world.law().surface_law(0.0);
        let skin = world.skin();
        // Every particle within `r + skin` of a wall is a candidate (WallCandidates).
        let candidates = self.candidates.near_any(world, &self.pos);
        let ratios = candidates.par_iter().with_min_len(512).map(|&i| {
            let i = i as usize;
            let (x, r) = (p.position[i], p.radius[i]);
            let mut kw = 0.0;
            let mut krw = 0.0;
            for w in 0..WALLS {
                let a = w / 2;
                let gap = if w % 2 == 0 {
                    x[a] - self.pos[w]
                } else {
                    self.pos[w] - x[a]
                };
                if gap < r + skin {
                    let s = dem_core::ContactLaw::stiffness(&law, r, 0.0);
                    kw += s.normal + s.tangential;
                    krw += s.tangential * r * r + s.rolling;
                }
            }
            if kw > 0.0 {
                (
                    p.mass[i] / (cache.kt[i] + kw),
                    p.inertia[i] / (cache.kr[i] + krw),
                )
            } else {
                (f64::INFINITY, f64::INFINITY)
            }
        });
        let dt = stable_step_of_ratios(ratios);
        (world.config().safety_factor * dt).min(cache.world_dt)
    }

    fn add_wall_forces(
        &mut self,
        p: &Particles,
        base: &L,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> std::result::Result<(), dem_core::Error> {
        let laws = [
            base.surface_law(0.0),
            base.surface_law(self.cfg.platen_friction),
        ];
        self.contacts.clear();
        self.face_force = [0.0; WALLS];
        self.face_k = [0.0; WALLS];
        self.face_push = [0.0; WALLS];
        // The law calls of the six walls in parallel (each wall owns its histories), then
        // their forces and sums taken in wall and candidate order: the same bits for any
        // number of threads.
        let n = self.n;
        self.wall_hits.resize(WALLS, Vec::new());
        let (pos, vel, lists) = (&self.pos, &self.vel, &self.candidates.lists);
        self.wall_hits
            .par_iter_mut()
            .zip(self.history.par_chunks_mut(n))
            .enumerate()
            .for_each(|(w, (hits, history))| {
                hits.clear();
                let law = if w >= BOTTOM { &laws[1] } else { &laws[0] };
                let n_in = Self::inward(w);
                let axis = w / 2;
                let mut point = Vec3::zeros();
                point[axis] = pos[w];
                let mut v_wall = Vec3::zeros();
                v_wall[axis] = vel[w];
                // In blocks of candidates: first every touching candidate's geometry and the
                // carry of its history onto the current frame, then the laws in candidate
                // order, so the roots and divisions of the carries overlap across contacts
                // (the same bits as `plane_contact` on each in turn).
                let mut probe = [Probe::Clear; WALL_BLOCK];
                for blk in lists[w].chunks(WALL_BLOCK) {
                    for (q, &i) in blk.iter().enumerate() {
                        let i = i as usize;
                        let h = &mut history[i];
                        // Cheap rejection before the geometry: most candidates are clear.
                        let gap = (p.position[i][axis] - pos[w]) * n_in[axis];
                        probe[q] = if gap >= p.radius[i] && h.is_fresh() {
                            Probe::Clear
                        } else if let Some(g) =
                            plane_geometry(&sphere(p, i), point, n_in, v_wall, dt)
                        {
                            law.carry_history(&g, h);
                            Probe::Touching(g)
                        } else {
                            Probe::Released
                        };
                    }
                    for (q, &i) in blk.iter().enumerate() {
                        let i = i as usize;
                        let h = &mut history[i];
                        let (lost, contact) = match &probe[q] {
                            Probe::Clear => continue,
                            Probe::Released => (release_history(law, p.radius[i], h), None),
                            Probe::Touching(g) => {
                                let out = law.contact_carried(g, h);
                                let c = SurfaceContact::from_output(p.position[i], g, out);
                                let stored = law.stored_energy(p.radius[i], 0.0, c.overlap, h);
                                (0.0, Some((c, stored)))
                            }
                        };
                        hits.push(WallHit {
                            particle: i,
                            lost,
                            contact,
                        });
                    }
                }
            });
        let mut stored = 0.0;
        for (w, hits) in self.wall_hits.iter().enumerate() {
            let law = if w >= BOTTOM { &laws[1] } else { &laws[0] };
            let n_in = Self::inward(w);
            let axis = w / 2;
            for hit in hits {
                let i = hit.particle;
                self.energy.dissipated += hit.lost;
                let Some((c, e)) = &hit.contact else { continue };
                sink.add(i, c.force, c.torque)?;
                self.face_force[w] += c.force.dot(&n_in);
                self.face_push[w] += c.force[axis];
                self.face_k[w] += dem_core::ContactLaw::stiffness(law, p.radius[i], 0.0).normal;
                self.energy.dissipated += c.output.friction_dissipation
                    + c.output.rolling_dissipation
                    + c.output.viscous_dissipation;
                stored += e;
                self.contacts.push(WallContact {
                    wall: w,
                    particle: i,
                    centre: p.position[i],
                    point: c.point,
                    force_on_particle: c.force,
                    overlap: c.overlap,
                });
            }
        }
        self.energy.stored_elastic = stored;
        self.measured = true;
        Ok(())
    }

    /// New wall velocities from this step's forces, then the walls move by `vel * dt`.
    fn update_walls(&mut self, dt: f64) {
        let before = self.pos;
        self.move_walls(dt);
        // Work of the walls on the grains: the force at t times the wall displacement over
        // the step (the same leapfrog pairing as the grains' own work).
        for w in 0..WALLS {
            self.energy.work_input += self.face_push[w] * (self.pos[w] - before[w]);
        }
    }

    fn move_walls(&mut self, dt: f64) {
        let servo = self.cfg.servo;
        let mut saturated = false;
        let sizes = self.sizes();
        // Axial: the rate of change of the height, given to the top platen (the bottom one
        // fixed) or split between the two.
        let v_axial = match self.axial {
            AxialControl::Fixed => 0.0,
            AxialControl::StrainRate { rate, .. } => -rate * self.ref_size[2],
            AxialControl::TrueStrainRate { rate, .. } => -rate * sizes[2],
            AxialControl::Stress { target } => {
                let (u, sat) = servo_speed(
                    self.face_stress(TOP),
                    target,
                    self.area(TOP),
                    self.face_k[TOP],
                    dt,
                    servo.alpha,
                    servo.max_platen_speed,
                );
                saturated |= sat;
                u
            }
        };
        let (v_bottom, v_top) = if self.cfg.two_platens {
            (-0.5 * v_axial, 0.5 * v_axial)
        } else {
            (0.0, v_axial)
        };
        self.vel[BOTTOM] = v_bottom;
        self.vel[TOP] = v_top;
        let h_new = sizes[2] + v_axial * dt;
        match self.lateral {
            LateralControl::Fixed => {
                self.vel[..4].copy_from_slice(&[0.0; 4]);
            }
            LateralControl::Stress { target } => {
                for a in 0..2 {
                    let (lo, hi) = (2 * a, 2 * a + 1);
                    let area = self.area(lo);
                    let s = 0.5 * (self.face_force[lo] + self.face_force[hi]) / area;
                    let k = 0.5 * (self.face_k[lo] + self.face_k[hi]);
                    let (u, sat) = if servo.integral_gain > 0.0 {
                        // The error plus beta times the sum of the errors, as one error; the
                        // sum is held while the face runs at its cap (no wind-up).
                        let err = s - target;
                        let sum = self.lateral_integral[a] + err;
                        let e = err + servo.integral_gain * sum;
                        let (u, sat) = servo_speed(
                            target + e,
                            target,
                            area,
                            k,
                            dt,
                            servo.alpha,
                            servo.max_lateral_speed,
                        );
                        if !sat {
                            self.lateral_integral[a] = sum;
                        }
                        (u, sat)
                    } else {
                        servo_speed(s, target, area, k, dt, servo.alpha, servo.max_lateral_speed)
                    };
                    saturated |= sat;
                    self.vel[lo] = -u;
                    self.vel[hi] = u;
                }
            }
            LateralControl::ConstantVolume => {
                let (v0, w0, c) = self.cv.unwrap_or((
                    sizes[0] * sizes[1] * sizes[2],
                    [sizes[0], sizes[1]],
                    [
                        0.5 * (self.pos[0] + self.pos[1]),
                        0.5 * (self.pos[2] + self.pos[3]),
                    ],
                ));
                let s = (v0 / (w0[0] * w0[1] * h_new)).sqrt();
                for a in 0..2 {
                    let half = 0.5 * w0[a] * s;
                    self.vel[2 * a] = (c[a] - half - self.pos[2 * a]) / dt;
                    self.vel[2 * a + 1] = (c[a] + half - self.pos[2 * a + 1]) / dt;
                    if self.vel[2 * a].abs().max(self.vel[2 * a + 1].abs())
                        > servo.max_lateral_speed
                    {
                        saturated = true;
                    }
                }
                // Set positions exactly (no round-off drift of the volume).
                for a in 0..2 {
                    let half = 0.5 * w0[a] * s;
                    self.pos[2 * a] = c[a] - half;
                    self.pos[2 * a + 1] = c[a] + half;
                }
                self.pos[TOP] += v_top * dt;
                self.pos[BOTTOM] += v_bottom * dt;
                self.saturated = saturated;
                return;
            }
        }
        for w in 0..WALLS {
            self.pos[w] += self.vel[w] * dt;
        }
        self.saturated = saturated;
    }

    fn snapshot(&self) -> BoundaryState {
        let s = self.sizes();
        let r = self.ref_size;
        let v = s[0] * s[1] * s[2];
        let v0 = r[0] * r[1] * r[2];
        let lat = |a: usize| {
            0.5 * (self.face_force[2 * a] + self.face_force[2 * a + 1]) / self.area(2 * a)
        };
        BoundaryState {
            kind: BoundaryKind::RigidBox,
            volume: v,
            height: s[2],
            lateral_size: [s[0], s[1]],
            axial_strain: -(s[2] - r[2]) / r[2],
            lateral_strain: [-(s[0] - r[0]) / r[0], -(s[1] - r[1]) / r[1]],
            volumetric_strain: -(v - v0) / v0,
            axial_stress_top: self.face_stress(TOP),
            axial_stress_bottom: self.face_stress(BOTTOM),
            lateral_stress: [lat(0), lat(1)],
            saturated: self.saturated,
        }
    }

    fn check_inside(&self, p: &Particles, step: u64) -> Result<()> {
        // A particle outside the box is within reach of a wall, hence a candidate.
        for &i in &self.candidates.any {
            let i = i as usize;
            let x = p.position[i];
            for a in 0..3 {
                if !(x[a] >= self.pos[2 * a] && x[a] <= self.pos[2 * a + 1]) {
                    return Err(BoundaryError::ParticleOutside {
                        index: i,
                        position: x.into(),
                        step,
                    });
                }
            }
        }
        Ok(())
    }
}

impl<L: ContactLaw> Boundary<L> for RigidBox<L> {
    fn kind(&self) -> BoundaryKind {
        BoundaryKind::RigidBox
    }

    fn name(&self) -> &'static str {
        "RigidBox"
    }

    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()> {
        control.validate()?;
        if !matches!(
            (self.lateral, control),
            (LateralControl::Stress { .. }, LateralControl::Stress { .. })
        ) {
            self.lateral_integral = [0.0; 2];
        }
        if control == LateralControl::ConstantVolume {
            if self.lateral != LateralControl::ConstantVolume || self.cv.is_none() {
                let s = self.sizes();
                self.cv = Some((
                    s[0] * s[1] * s[2],
                    [s[0], s[1]],
                    [
                        0.5 * (self.pos[0] + self.pos[1]),
                        0.5 * (self.pos[2] + self.pos[3]),
                    ],
                ));
            }
        } else {
            self.cv = None;
        }
        self.lateral = control;
        Ok(())
    }

    fn set_axial_control(&mut self, control: AxialControl) -> Result<()> {
        check_axial(
            &control,
            &self.cfg.servo,
            self.ref_size[2],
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
        self.refresh_candidates(world);
        let (limit, event) = self.wall_limit(world);
        apply_time_step(world, self.cfg.time_step, limit, event)?;
        world.compute_forces()?;
        // After a neighbour-list rebuild, at the positions it was built from.
        self.refresh_candidates(world);
        {
            let (p, law, dt, mut sink) = world.force_sink();
            self.add_wall_forces(p, law, dt, &mut sink)?;
        }
        world.integrate()?;
        let dt = world.time_step();
        self.update_walls(dt);
        self.check_inside(world.particles(), world.step_count())
    }

    fn state(&self) -> BoundaryState {
        self.snapshot()
    }

    fn reset_reference(&mut self) {
        self.reset_reference_sizes();
    }

    fn stable_time_step(&self, world: &World<L>) -> f64 {
        if self.kcache.is_current(world) {
            self.limit_with(world, &self.kcache)
        } else {
            let mut cache = PairStiffness::default();
            cache.refresh(world);
            self.limit_with(world, &cache)
        }
    }

    fn boundary_contacts(&self) -> Vec<Contact> {
        self.contacts
            .iter()
            .filter_map(|c| {
                // Branch from the particle centre to the contact point; force of the
                // particle on the wall. A contact point never coincides with the centre
                // (overlap < 2r), so `between` only fails on non-finite data.
                Contact::between(
                    c.particle,
                    self.n + c.wall,
                    c.centre,
                    c.point,
                    -c.force_on_particle,
                )
                .ok()
            })
            .collect()
    }

    fn energy(&self) -> BodyEnergy {
        self.energy
    }

    fn specimen_extent(&self, _world: &World<L>) -> Option<(Vec3, f64)> {
        let w = self.pos;
        let lo = Vec3::new(w[0], w[2], w[4]);
        let hi = Vec3::new(w[1], w[3], w[5]);
        Some((0.5 * (lo + hi), (hi - lo).min()))
    }

    /// Each lateral pair of walls moves by `dsigma A / k` per unit stress correction (`k` the
    /// normal stiffness of its contacts, averaged over the pair), the top platen alone by
    /// `dsigma A_top / k_top`; divided by the specimen's size these are strains.
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        let p = world.particles();
        let law = world.law();
        let s = self.snapshot();
        let mut k = [0.0; WALLS];
        for c in &self.contacts {
            k[c.wall] += law.stiffness(p.radius[c.particle], 0.0).normal;
        }
        let (wx, wy, h) = (s.lateral_size[0], s.lateral_size[1], s.height);
        let area = [wy * h, wx * h];
        let width = [wx, wy];
        let lat = (0..2)
            .map(|a| {
                let ka = 0.5 * (k[2 * a] + k[2 * a + 1]);
                if ka > 0.0 {
                    2.0 * area[a] / (ka * width[a])
                } else {
                    0.0
                }
            })
            .sum();
        // Only the top platen moves.
        let ax = if k[TOP] > 0.0 {
            wx * wy / (k[TOP] * h)
        } else {
            0.0
        };
        [lat, ax]
    }
}

/// The walls as a plain dem-core external body, for a caller that steps the world itself
/// with [`World::step_with`] next to other bodies: forces in `add_forces`, servo update and
/// wall motion in `after_integration`. The time-step policy is not applied on this path
/// (call [`Boundary::stable_time_step`] yourself); a grain outside the box is reported as
/// [`dem_core::Error::Body`].
impl<L: ContactLaw> ExternalBody<L> for RigidBox<L> {
    fn add_forces(
        &mut self,
        particles: &Particles,
        law: &L,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> std::result::Result<(), dem_core::Error> {
        // Stepped by the world, the box cannot see its neighbour-list rebuilds: every
        // particle is a candidate.
        self.candidates.list_all(WALLS, particles.len());
        self.add_wall_forces(particles, law, dt, sink)
    }

    fn after_integration(
        &mut self,
        particles: &Particles,
        dt: f64,
    ) -> std::result::Result<(), dem_core::Error> {
        self.update_walls(dt);
        self.check_inside(particles, 0)
            .map_err(|e| dem_core::Error::Body(dem_core::SharedError::new(e)))
    }

    fn energy(&self) -> BodyEnergy {
        self.energy
    }
}
