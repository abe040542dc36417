//! The engine: neighbour list, persistent contacts, force kernel, integrator, energy.

use crate::domain::Domain;
use crate::law::{ContactGeometry, ContactHistory, ContactLaw};
use crate::neighbor::{build_pairs, Pair};
use crate::particles::Particles;
use crate::{Error, Mat3, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Engine settings. All fields have documented defaults ([`WorldConfig::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Verlet skin \[m\]: pairs closer than `r_i + r_j + skin` are listed; the list is rebuilt
    /// when twice the largest displacement since the last build (plus the cell deformation)
    /// exceeds it. `None` = 0.5 x the smallest radius (the ratio of the dense7500 benchmark:
    /// 1 mm skin for 2 mm grains). Larger = fewer rebuilds but more listed pairs.
    pub skin: Option<f64>,
    /// Cundall local damping coefficient alpha \[-\] in `[0, 1)`: each force and moment
    /// component is reduced by `alpha |F_k| sign(v_k)`. 0.7 (PFC default) for quasi-static runs.
    pub local_damping: f64,
    /// Gravity acceleration \[m/s^2\] (default zero; Z is the axial direction, so a settling
    /// test uses `(0, 0, -9.81)`).
    pub gravity: Vec3,
    /// Safety factor in (0, [`MAX_SAFETY_FACTOR`]] applied to the critical time step
    /// estimate `sqrt(m / sum k)` (default 0.8, the PFC criterion's). The estimate is about
    /// half the single-spring leapfrog limit, so factors above 1 can still be stable; above
    /// [`MAX_SAFETY_FACTOR`] the energy of a dense packing was measured to grow.
    pub safety_factor: f64,
    /// Number of contacts assumed for a particle that has no listed neighbour (each with a
    /// partner of its own size), so that a loose cloud still gets a finite stable step.
    pub assumed_contacts: usize,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            skin: None,
            local_damping: 0.7,
            gravity: Vec3::zeros(),
            safety_factor: 0.8,
            assumed_contacts: 1,
        }
    }
}

/// The largest [`WorldConfig::safety_factor`] a world accepts \[-\]: 3.5 times the default
/// 0.8, the largest multiple of the estimate at which the kinetic plus elastic energy of the
/// dense 7,500-sphere packing stayed bounded with viscous contact damping (4 without it;
/// measured by `examples/step_stability.rs`, docs/performance.md, "The grains' step
/// estimate against the stability edge"). A boundary or a test can have a lower edge of
/// its own (triaxial checks its tests' factor against the one measured there).
pub const MAX_SAFETY_FACTOR: f64 = 2.8;

/// Cumulative energy terms \[J\] (since the world was created).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Dissipated by Coulomb sliding of particle–particle contacts (including the elastic
    /// shear energy dropped when a contact opens).
    pub friction: f64,
    /// Dissipated by plastic rolling of particle–particle contacts.
    pub rolling: f64,
    /// Dissipated by viscous contact damping of particle–particle contacts.
    pub viscous: f64,
    /// Dissipated by Cundall local damping.
    pub local_damping: f64,
    /// Work done by gravity on the particles.
    pub gravity_work: f64,
    /// Work done on the particles by forces added through [`ForceSink`] (external bodies).
    pub external_work: f64,
    /// Energy supplied through fixed or velocity-prescribed particles (minus the work of the
    /// forces they receive, plus their kinetic energy change), plus the kinetic energy added
    /// by [`World::add_velocity`] / [`World::add_velocities`].
    pub prescribed_work: f64,
}

/// Snapshot of the energy balance \[J\].
///
/// `kinetic + elastic + dissipated() - supplied()` is constant in time (up to the O(dt)
/// mismatch between the normal spring energy evaluated at the new positions and the
/// leapfrog work, see [`World::energy`]); external bodies add their own stored and
/// dissipated energy (their [`BodyEnergy`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyReport {
    /// Translational kinetic energy (mid-step velocities).
    pub kinetic_translational: f64,
    /// Rotational kinetic energy (mid-step angular velocities).
    pub kinetic_rotational: f64,
    /// Elastic energy stored in particle–particle contacts (normal, shear, rolling springs).
    pub elastic: f64,
    /// Cumulative terms.
    pub ledger: EnergyLedger,
}

impl EnergyReport {
    /// Sum of all dissipated terms.
    pub fn dissipated(&self) -> f64 {
        let l = &self.ledger;
        l.friction + l.rolling + l.viscous + l.local_damping
    }
    /// Sum of all work supplied from outside (gravity, external bodies, prescribed particles).
    pub fn supplied(&self) -> f64 {
        let l = &self.ledger;
        l.gravity_work + l.external_work + l.prescribed_work
    }
    /// `kinetic + elastic + dissipated - supplied`: constant when the balance closes.
    pub fn balance(&self) -> f64 {
        self.kinetic_translational + self.kinetic_rotational + self.elastic + self.dissipated()
            - self.supplied()
    }
}

/// Energy of an external body \[J\] (cumulative where it says so).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyEnergy {
    /// Elastic energy currently stored in the body's contacts (and the body itself).
    pub stored_elastic: f64,
    /// Cumulative energy dissipated in the body's contacts (friction, rolling, viscous).
    pub dissipated: f64,
    /// Cumulative work done by whatever drives the body (a moving platen): 0 for a fixed wall.
    pub work_input: f64,
}

/// One particle–particle contact as plain data (for stress, fabric, coordination).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactInfo {
    /// First particle index.
    pub i: usize,
    /// Second particle index.
    pub j: usize,
    /// Unit normal from `i` towards (the image of) `j`.
    pub normal: Vec3,
    /// Branch vector `x_j (+ image shift) - x_i` \[m\].
    pub branch: Vec3,
    /// Overlap \[m\] (> 0).
    pub overlap: f64,
    /// Normal force magnitude \[N\], compression positive.
    pub normal_force: f64,
    /// Tangential part of the force on `i` \[N\] (spring + viscous).
    pub shear_force: Vec3,
    /// Total contact force on `i` \[N\]; `j` receives `-force`.
    pub force: Vec3,
}

/// Wall-clock time spent in each phase \[s\] (not serialised; for benchmarks).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// Neighbour-list rebuilds (including contact-history merge).
    pub neighbour: f64,
    /// Pair force kernel and per-particle accumulation.
    pub forces: f64,
    /// Integration.
    pub integrate: f64,
}

/// Collects forces and moments from external bodies (added on top of contact forces).
pub struct ForceSink<'a> {
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
}

impl<'a> ForceSink<'a> {
    /// A sink into caller-owned arrays (one force \[N\] and one moment \[N m\] per
    /// particle), e.g. to measure what a body would apply without stepping a world.
    /// [`World::force_sink`] gives the world's own.
    ///
    /// Errors: [`Error::LengthMismatch`] when the two arrays differ in length.
    pub fn new(force: &'a mut [Vec3], torque: &'a mut [Vec3]) -> Result<Self, Error> {
        if force.len() != torque.len() {
            return Err(Error::LengthMismatch {
                what: "ForceSink torque",
                expected: force.len(),
                got: torque.len(),
            });
        }
        Ok(Self { force, torque })
    }

    /// Adds force `f` \[N\] and moment `t` \[N m\] (about the centre) to particle `i`.
    ///
    /// Errors: [`Error::IndexOutOfRange`], [`Error::NonFiniteVector`].
    #[inline]
    pub fn add(&mut self, i: usize, f: Vec3, t: Vec3) -> Result<(), Error> {
        if i >= self.force.len() {
            return Err(Error::IndexOutOfRange {
                index: i,
                len: self.force.len(),
            });
        }
        if !(f.iter().chain(t.iter()).all(|v| v.is_finite())) {
            return Err(Error::NonFiniteVector {
                index: i,
                what: "external force/moment",
                value: f.into(),
            });
        }
        self.force[i] += f;
        self.torque[i] += t;
        Ok(())
    }
}

/// Something outside dem-core (wall, membrane triangle, platen) that interacts with the
/// particles. It reads particle state, adds forces through the sink, may keep its own
/// [`ContactHistory`] per (element, particle), and uses the world's law with `R2 = 0`
/// (see [`crate::law::surface_contact`]).
///
/// A floor of your own, stepped with [`World::step_with`]: a grain set on it settles,
/// carrying its weight.
/// ```
/// use dem_core::law::{plane_contact, ContactHistory, SphereState};
/// use dem_core::{
///     Domain, Error, ExternalBody, ForceSink, Particles, RollingResistanceLinear, Vec3,
///     World, WorldConfig,
/// };
///
/// struct Floor {
///     history: Vec<ContactHistory>,
///     push: f64, // vertical force of the floor on the grains [N]
/// }
///
/// impl ExternalBody<RollingResistanceLinear> for Floor {
///     fn add_forces(
///         &mut self,
///         p: &Particles,
///         law: &RollingResistanceLinear,
///         dt: f64,
///         sink: &mut ForceSink<'_>,
///     ) -> Result<(), Error> {
///         use dem_core::ContactLaw;
///         let law = law.surface_law(0.5);
///         self.push = 0.0;
///         for i in 0..p.len() {
///             let s = SphereState {
///                 position: p.position[i],
///                 velocity: p.velocity[i],
///                 angular_velocity: p.angular_velocity[i],
///                 radius: p.radius[i],
///                 mass: p.mass[i],
///             };
///             let (c, _lost) =
///                 plane_contact(&law, &s, Vec3::zeros(), Vec3::z(), Vec3::zeros(), &mut self.history[i], dt);
///             if let Some(c) = c {
///                 sink.add(i, c.force, c.torque)?;
///                 self.push += c.force.z;
///             }
///         }
///         Ok(())
///     }
/// }
///
/// let r = 1e-3;
/// let p = Particles::new(vec![Vec3::new(0.0, 0.0, r)], vec![r], 2650.0)?;
/// let cfg = WorldConfig { gravity: Vec3::new(0.0, 0.0, -9.81), ..WorldConfig::default() };
/// let mut w = World::new(p, Domain::Open, RollingResistanceLinear::default(), cfg)?;
/// let mut floor = Floor { history: vec![ContactHistory::default()], push: 0.0 };
/// for _ in 0..20_000 {
///     w.step_with(&mut [&mut floor])?;
/// }
/// let weight = w.particles().mass[0] * 9.81;
/// assert!((floor.push / weight - 1.0).abs() < 1e-3, "{} N vs {weight} N", floor.push);
/// # Ok::<(), Error>(())
/// ```
pub trait ExternalBody<L: ContactLaw> {
    /// Adds this step's forces on the particles. `particles` holds positions at time `t`
    /// and mid-step velocities.
    fn add_forces(
        &mut self,
        particles: &Particles,
        law: &L,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<(), Error>;

    /// The largest time step \[s\] this body tolerates (e.g. from its own stiffness), if any.
    fn stable_time_step(&self, _particles: &Particles, _law: &L) -> Option<f64> {
        None
    }

    /// Called after the particles have moved (positions at `t + dt`).
    fn after_integration(&mut self, _particles: &Particles, _dt: f64) -> Result<(), Error> {
        Ok(())
    }

    /// The body's energy terms, for the global balance.
    fn energy(&self) -> BodyEnergy {
        BodyEnergy::default()
    }
}

/// What a pair leaves for the `j`-side gather (the `i` side is summed in the kernel).
#[derive(Debug, Clone, Copy, Default)]
struct PairOut {
    /// Force on `i` \[N\] (`j` receives `-f`).
    f: Vec3,
    /// Moment on `j` about its centre \[N m\].
    tj: Vec3,
}

/// Serialises the per-pair outputs as their forces `[N]` (one `Vec3` per listed pair), so the
/// checkpoint format does not depend on the kernel's buffer layout.
mod pair_forces_serde {
    use super::PairOut;
    use crate::Vec3;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(out: &[PairOut], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(out.iter().map(|o| o.f))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<PairOut>, D::Error> {
        let f: Vec<Vec3> = Vec::deserialize(d)?;
        Ok(f.into_iter()
            .map(|f| PairOut {
                f,
                ..PairOut::default()
            })
            .collect())
    }
}

/// Fixed chunk sizes make every parallel reduction independent of the thread count.
/// Every parallel loop hands out single chunks (`with_max_len(1)`): a thread that runs out
/// of work waits at most one chunk (tens of microseconds) for the other, instead of a
/// block of several chunks as rayon's adaptive splitting would leave it.
const PAIR_CHUNK: usize = 512;
const PART_CHUNK: usize = 512;
/// The `j`-side gather sums nothing across particles, so its chunk size is free.
const GATHER_CHUNK: usize = 256;
/// Pairs of one particle whose geometry the kernel computes ahead of their laws.
const PAIR_BLOCK: usize = 16;

/// Shift `H k` \[m\] of image `k` and its affine velocity `L H k` \[m/s\]: from the table of
/// the 27 images in `{-1, 0, 1}^3` (the neighbour grid lists no other), else computed.
#[inline(always)]
fn image_shift(table: &[(Vec3, Vec3); 27], k: [i8; 3], h: &Mat3, lgrad: &Mat3) -> (Vec3, Vec3) {
    if k.iter().all(|&c| (-1..=1).contains(&c)) {
        table[(k[0] + 1) as usize + 3 * (k[1] + 1) as usize + 9 * (k[2] + 1) as usize]
    } else {
        let sh = h * Vec3::new(k[0] as f64, k[1] as f64, k[2] as f64);
        (sh, lgrad * sh)
    }
}

/// Particle boundaries of the pair-kernel tasks: task `c` owns particles
/// `b[c]..b[c+1]` and their pairs `i_start[b[c]]..i_start[b[c+1]]`, closed as soon as
/// it holds at least [`PAIR_CHUNK`] pairs. A function of the pair list only, so the
/// per-task energy sums are grouped identically for any thread count.
/// Particles whose `j`-side contributions are not all computed by their own kernel task
/// before it reaches them (some partner `i` lies in an earlier task): the gather finishes
/// those. Every other particle gets its complete force in the kernel. Ascending.
fn open_particles(chunks: &[u32], i_start: &[u32], j_start: &[u32], j_list: &[u32]) -> Vec<u32> {
    let mut open = Vec::new();
    for w in chunks.windows(2) {
        let k0 = i_start[w[0] as usize];
        for p in w[0] as usize..w[1] as usize {
            let (js, je) = (j_start[p] as usize, j_start[p + 1] as usize);
            // `j_list` is ascending per particle: its first pair has the smallest `i`.
            if js < je && j_list[js] < k0 {
                open.push(p as u32);
            }
        }
    }
    open
}

fn pair_chunks(i_start: &[u32]) -> Vec<u32> {
    let n = i_start.len().saturating_sub(1);
    let mut b = vec![0u32];
    let mut k0 = 0u32;
    for p in 0..n {
        if (i_start[p + 1] - k0) as usize >= PAIR_CHUNK && p + 1 < n {
            b.push(p as u32 + 1);
            k0 = i_start[p + 1];
        }
    }
    b.push(n as u32);
    b
}

/// A DEM simulation of spheres with contact law `L`.
///
/// Step with [`World::step`], or in two phases: [`World::compute_forces`], then external
/// bodies add forces through [`World::force_sink`], then [`World::integrate`];
/// [`World::step_with`] does the three for a list of [`ExternalBody`].
///
/// The whole state is serde-serialisable: a deserialised world continues bitwise
/// identically and reports the same [`World::contacts`] (with the last step's forces) as
/// the world that was saved (both tested).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound(
    serialize = "L: Serialize",
    deserialize = "L: serde::de::DeserializeOwned"
))]
pub struct World<L> {
    law: L,
    particles: Particles,
    domain: Domain,
    config: WorldConfig,
    skin: f64,
    dt: f64,
    dt_forced: bool,
    time: f64,
    step: u64,
    pairs: Vec<Pair>,
    history: Vec<ContactHistory>,
    /// `i_start[p]..i_start[p+1]`: pairs whose `i` is `p` (pairs are sorted by `i`).
    i_start: Vec<u32>,
    /// `j_start[p]..j_start[p+1]` indexes `j_list`: pairs whose `j` is `p`, ascending.
    j_start: Vec<u32>,
    j_list: Vec<u32>,
    /// Task boundaries of the pair kernel ([`pair_chunks`]); derived, rebuilt on demand.
    #[serde(skip)]
    chunks: Vec<u32>,
    /// Particles whose force the gather completes ([`open_particles`]); derived.
    #[serde(skip)]
    open: Vec<u32>,
    /// Effective mass `m_i m_j / (m_i + m_j)` \[kg\] per listed pair; derived with `open`.
    #[serde(skip)]
    pair_m_eff: Vec<f64>,
    /// Whether any particle is fixed or velocity-prescribed; `None` = to be recomputed
    /// (after a resume, [`World::particles_mut`] or [`World::set_prescribed_velocity`]).
    #[serde(skip)]
    constrained: Option<bool>,
    /// `[dt / m, dt / I]` per particle for the step `step_over_mass_dt` (two divisions per
    /// particle and step saved; same bits); emptied by [`World::particles_mut`].
    #[serde(skip)]
    step_over_mass: Vec<[f64; 2]>,
    #[serde(skip)]
    step_over_mass_dt: f64,
    ref_position: Vec<Vec3>,
    ref_h: Mat3,
    max_disp2: f64,
    needs_rebuild: bool,
    /// The pending rebuild was asked for by [`World::set_skin`]: its step-size check is
    /// skipped once (the skin is list bookkeeping, not physics; the step it guards ran
    /// with the previous list's estimate).
    #[serde(skip)]
    skin_changed: bool,
    rebuilds: u64,
    forces_ready: bool,
    ext_force: Vec<Vec3>,
    ext_torque: Vec<Vec3>,
    /// `ext_force`/`ext_torque` may be non-zero (a sink was handed out since the last clear).
    ext_dirty: bool,
    ledger: EnergyLedger,
    /// Checkpointed as the per-pair contact forces only (what [`World::contacts`] reports);
    /// the moments are rebuilt by the next force computation, which overwrites every entry.
    /// Missing in checkpoints written before the field was saved: then empty.
    #[serde(default, with = "pair_forces_serde")]
    out: Vec<PairOut>,
    #[serde(skip)]
    timing: Timing,
}

fn check_config(c: &WorldConfig) -> Result<(), Error> {
    if let Some(s) = c.skin {
        if !(s.is_finite() && s >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "skin",
                value: s,
                reason: "must be finite and >= 0",
            });
        }
    }
    if !(c.local_damping.is_finite() && (0.0..1.0).contains(&c.local_damping)) {
        return Err(Error::InvalidParameter {
            name: "local_damping",
            value: c.local_damping,
            reason: "must be in [0, 1)",
        });
    }
    if !(c.safety_factor.is_finite()
        && c.safety_factor > 0.0
        && c.safety_factor <= MAX_SAFETY_FACTOR)
    {
        return Err(Error::InvalidParameter {
            name: "safety_factor",
            value: c.safety_factor,
            reason: "must be in (0, 2.8]: above 2.8 (3.5 times the default 0.8) the energy of a dense packing is not bounded (docs/performance.md)",
        });
    }
    if let Some(g) = c.gravity.iter().find(|g| !g.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "gravity",
            value: *g,
            reason: "must be finite",
        });
    }
    Ok(())
}

impl<L: ContactLaw> World<L> {
    /// Creates a world. Positions are wrapped into a periodic cell. The time step starts at
    /// the stable estimate ([`World::stable_time_step`]).
    ///
    /// Errors: invalid law parameters or config ([`Error::InvalidParameter`]), a periodic
    /// cell too small for the cut-off ([`Error::InvalidCell`]), non-finite particle data,
    /// no particles ([`Error::EmptySample`]).
    pub fn new(
        particles: Particles,
        domain: Domain,
        law: L,
        config: WorldConfig,
    ) -> Result<Self, Error> {
        law.validate()?;
        check_config(&config)?;
        let n = particles.len();
        if n == 0 {
            return Err(Error::EmptySample);
        }
        validate_particles(&particles)?;
        let skin = config.skin.unwrap_or_else(|| {
            if n > 0 {
                0.5 * particles.min_radius()
            } else {
                0.0
            }
        });
        let ref_h = match &domain {
            Domain::Periodic(c) => *c.h(),
            Domain::Open => Mat3::zeros(),
        };
        let mut w = Self {
            law,
            particles,
            domain,
            config,
            skin,
            dt: 0.0,
            dt_forced: false,
            time: 0.0,
            step: 0,
            pairs: Vec::new(),
            history: Vec::new(),
            i_start: vec![0; n + 1],
            j_start: vec![0; n + 1],
            j_list: Vec::new(),
            chunks: Vec::new(),
            open: Vec::new(),
            pair_m_eff: Vec::new(),
            constrained: None,
            step_over_mass: Vec::new(),
            step_over_mass_dt: f64::NAN,
            ref_position: Vec::new(),
            ref_h,
            max_disp2: 0.0,
            needs_rebuild: true,
            skin_changed: false,
            rebuilds: 0,
            forces_ready: false,
            ext_force: vec![Vec3::zeros(); n],
            ext_torque: vec![Vec3::zeros(); n],
            ext_dirty: false,
            ledger: EnergyLedger::default(),
            out: Vec::new(),
            timing: Timing::default(),
        };
        w.rebuild()?;
        w.dt = w.stable_time_step();
        Ok(w)
    }

    /// The contact law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Replaces the contact law mid-run (e.g. the preparation friction of a sample, then
    /// the shearing friction). Contact histories are kept; a stored shear force above the
    /// new Coulomb limit is capped at the next step (and the excess booked as friction).
    ///
    /// Errors: [`Error::InvalidParameter`] from the law's validation;
    /// [`Error::UnstableTimeStep`] if the current step exceeds the stable estimate with the
    /// new stiffnesses (unless the step was forced). The law is unchanged on error.
    pub fn set_law(&mut self, law: L) -> Result<(), Error> {
        law.validate()?;
        let old = std::mem::replace(&mut self.law, law);
        if !self.dt_forced {
            let limit = self.stable_time_step();
            if self.dt > limit {
                self.law = old;
                return Err(Error::UnstableTimeStep {
                    requested: self.dt,
                    limit,
                });
            }
        }
        Ok(())
    }

    /// Sets the Cundall local damping coefficient alpha in `[0, 1)`.
    /// Errors: [`Error::InvalidParameter`] outside that range or non-finite.
    pub fn set_local_damping(&mut self, alpha: f64) -> Result<(), Error> {
        let c = WorldConfig {
            local_damping: alpha,
            ..self.config.clone()
        };
        check_config(&c)?;
        self.config = c;
        Ok(())
    }

    /// Sets the safety factor of the time-step estimate ([`WorldConfig::safety_factor`]) in
    /// (0, [`MAX_SAFETY_FACTOR`]]. The current step is left alone: a boundary whose policy
    /// follows the estimate, or [`World::set_time_step`], picks the new limit up. A changed
    /// factor makes the next step rebuild the neighbour list, so that estimates kept per
    /// list (a boundary's cached stiffness sums) are taken again with it; the same factor
    /// changes nothing.
    /// Errors: [`Error::InvalidParameter`] outside that range or non-finite.
    pub fn set_safety_factor(&mut self, factor: f64) -> Result<(), Error> {
        let c = WorldConfig {
            safety_factor: factor,
            ..self.config.clone()
        };
        check_config(&c)?;
        if c.safety_factor != self.config.safety_factor {
            self.needs_rebuild = true;
        }
        self.config = c;
        Ok(())
    }

    /// Sets the Verlet skin \[m\] ([`WorldConfig::skin`]), finite and >= 0. A changed skin
    /// makes the next step rebuild the neighbour list with it (histories of touching pairs
    /// are kept: a touching pair is listed with any skin), and the rebuild's check of the
    /// current step against the new estimate is skipped once: a wider skin lists more
    /// pairs that do not touch, which lowers the estimate without changing the contacts,
    /// and a boundary whose policy follows the estimate picks the new limit up at the step
    /// after. The same skin changes nothing.
    /// Errors: [`Error::InvalidParameter`] if negative or non-finite; [`Error::InvalidCell`]
    /// if a periodic cell is narrower than twice the reach `2 r_max + skin` (the
    /// minimum-image limit).
    pub fn set_skin(&mut self, skin: f64) -> Result<(), Error> {
        let c = WorldConfig {
            skin: Some(skin),
            ..self.config.clone()
        };
        check_config(&c)?;
        let r_max = self.particles.radius.iter().fold(0.0f64, |a, &b| a.max(b));
        crate::neighbor::check_cell_reach(&self.domain, r_max, skin)?;
        if skin.to_bits() != self.skin.to_bits() {
            self.needs_rebuild = true;
            self.skin_changed = true;
            self.skin = skin;
        }
        self.config = c;
        Ok(())
    }

    /// Sets gravity \[m/s^2\]. Errors: [`Error::InvalidParameter`] if non-finite.
    pub fn set_gravity(&mut self, g: Vec3) -> Result<(), Error> {
        let c = WorldConfig {
            gravity: g,
            ..self.config.clone()
        };
        check_config(&c)?;
        self.config = c;
        Ok(())
    }
    /// Checks a world read from a file (a checkpoint, a saved sample) for consistency before
    /// it is used: every particle array as long as the positions, radii and masses finite
    /// and > 0, positions, velocities and spins finite, the step and time finite, the
    /// contact list's indices in range and sorted as the engine keeps them, one history
    /// and one reference position per entry. A world built through the API always passes;
    /// a file edited or damaged by hand gives the error instead of an index panic later.
    ///
    /// Errors: [`Error::LengthMismatch`] naming the array, [`Error::IndexOutOfRange`] for
    /// a pair index, [`Error::InvalidRadius`] / [`Error::InvalidMass`] /
    /// [`Error::NonFiniteVector`] naming the particle, [`Error::InvalidParameter`] for the
    /// step, time or contact-list tables.
    pub fn validate(&self) -> Result<(), Error> {
        let p = &self.particles;
        let n = p.position.len();
        let lens: [(&'static str, usize); 10] = [
            ("id", p.id.len()),
            ("velocity", p.velocity.len()),
            ("angular_velocity", p.angular_velocity.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("radius", p.radius.len()),
            ("mass", p.mass.len()),
            ("inertia", p.inertia.len()),
            ("fixed", p.fixed.len()),
            ("prescribed_velocity", p.prescribed_velocity.len()),
        ];
        for (what, got) in lens {
            if got != n {
                return Err(Error::LengthMismatch {
                    what,
                    got,
                    expected: n,
                });
            }
        }
        for i in 0..n {
            let r = p.radius[i];
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::InvalidRadius { index: i, value: r });
            }
            for m in [p.mass[i], p.inertia[i]] {
                if !(m.is_finite() && m > 0.0) {
                    return Err(Error::InvalidMass { index: i, value: m });
                }
            }
            for (what, v) in [
                ("position", p.position[i]),
                ("velocity", p.velocity[i]),
                ("angular velocity", p.angular_velocity[i]),
            ] {
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(Error::NonFiniteVector {
                        index: i,
                        what,
                        value: [v.x, v.y, v.z],
                    });
                }
            }
        }
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(Error::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad(
                "time step",
                self.dt,
                "a saved world's step must be finite and > 0 [s]",
            );
        }
        if !self.time.is_finite() {
            return bad("time", self.time, "must be finite [s]");
        }
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return bad("skin", self.skin, "must be finite and >= 0 [m]");
        }
        check_config(&self.config)?;
        let np = self.pairs.len();
        for pr in &self.pairs {
            for idx in [pr.i as usize, pr.j as usize] {
                if idx >= n {
                    return Err(Error::IndexOutOfRange { index: idx, len: n });
                }
            }
        }
        if self.pairs.windows(2).any(|w| w[0].i > w[1].i) {
            return bad(
                "pairs",
                np as f64,
                "the contact list must be sorted by its first index",
            );
        }
        for (what, got, expected) in [
            ("contact history", self.history.len(), np),
            ("j_list", self.j_list.len(), np),
            ("ext_force", self.ext_force.len(), n),
            ("ext_torque", self.ext_torque.len(), n),
        ] {
            if got != expected {
                return Err(Error::LengthMismatch {
                    what,
                    got,
                    expected,
                });
            }
        }
        // Empty until the first neighbour-list build.
        if !self.ref_position.is_empty() && self.ref_position.len() != n {
            return Err(Error::LengthMismatch {
                what: "ref_position",
                got: self.ref_position.len(),
                expected: n,
            });
        }
        if !self.out.is_empty() && self.out.len() != np {
            return Err(Error::LengthMismatch {
                what: "pair forces",
                got: self.out.len(),
                expected: np,
            });
        }
        for (what, start) in [("i_start", &self.i_start), ("j_start", &self.j_start)] {
            if start.is_empty() && np == 0 {
                continue;
            }
            let ok = start.len() == n + 1
                && start.windows(2).all(|w| w[0] <= w[1])
                && start.first() == Some(&0)
                && start.last().map(|&e| e as usize) == Some(np);
            if !ok {
                return Err(Error::InvalidParameter {
                    name: what,
                    value: start.len() as f64,
                    reason: "contact-list offsets must be n + 1 ascending entries from 0 to the pair count",
                });
            }
        }
        if self.j_list.iter().any(|&k| k as usize >= np) {
            return bad("j_list", np as f64, "entries must index the contact list");
        }
        Ok(())
    }

    /// The particles (positions at the current time, mid-step velocities).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }
    /// Mutable particles. Forces a neighbour rebuild at the next step (radii or positions
    /// may have changed arbitrarily); for per-step boundary control prefer
    /// [`World::set_prescribed_velocity`], and for velocity changes
    /// [`World::add_velocity`] / [`World::add_velocities`], which do not.
    pub fn particles_mut(&mut self) -> &mut Particles {
        self.needs_rebuild = true;
        self.forces_ready = false;
        self.constrained = None;
        self.step_over_mass.clear();
        &mut self.particles
    }
    /// Adds `dv` \[m/s\] to the velocity of particle `i` without invalidating the Verlet
    /// list: velocities do not move particles, so unlike [`World::particles_mut`] no
    /// neighbour rebuild is forced (positions and radii, which do invalidate the list, stay
    /// untouched). Call it between steps; the next [`World::compute_forces`] sees the new
    /// velocity. For a whole field at once (e.g. an affine velocity change of a periodic
    /// cell) use [`World::add_velocities`].
    ///
    /// The change of kinetic energy, `m (|v + dv|^2 - |v|^2) / 2`, is booked in
    /// [`EnergyLedger::prescribed_work`] (energy supplied from outside), so the energy
    /// balance stays closed. A fixed or velocity-prescribed particle accepts the change but
    /// its constraint overrides it at the next integration.
    ///
    /// Errors: [`Error::IndexOutOfRange`]; [`Error::NonFiniteVector`] if `dv` or the new
    /// velocity is not finite (nothing is changed on error).
    pub fn add_velocity(&mut self, i: usize, dv: Vec3) -> Result<(), Error> {
        let n = self.particles.len();
        if i >= n {
            return Err(Error::IndexOutOfRange { index: i, len: n });
        }
        let v1 = self.checked_new_velocity(i, dv)?;
        self.apply_velocity(i, v1);
        Ok(())
    }

    /// Adds `dv[i]` \[m/s\] to the velocity of every particle `i`, without forcing a
    /// neighbour rebuild (see [`World::add_velocity`], whose energy booking it shares).
    /// All entries are checked before any velocity changes, so on error the world is
    /// untouched.
    ///
    /// Errors: [`Error::LengthMismatch`] if `dv.len()` is not the particle count;
    /// [`Error::NonFiniteVector`] naming the first particle whose `dv` or new velocity is
    /// not finite.
    pub fn add_velocities(&mut self, dv: &[Vec3]) -> Result<(), Error> {
        let n = self.particles.len();
        if dv.len() != n {
            return Err(Error::LengthMismatch {
                what: "velocity increments",
                got: dv.len(),
                expected: n,
            });
        }
        for (i, d) in dv.iter().enumerate() {
            self.checked_new_velocity(i, *d)?;
        }
        for (i, d) in dv.iter().enumerate() {
            let v1 = self.particles.velocity[i] + d;
            self.apply_velocity(i, v1);
        }
        Ok(())
    }

    fn checked_new_velocity(&self, i: usize, dv: Vec3) -> Result<Vec3, Error> {
        let v1 = self.particles.velocity[i] + dv;
        if !(dv.iter().chain(v1.iter()).all(|x| x.is_finite())) {
            return Err(Error::NonFiniteVector {
                index: i,
                what: "velocity increment (or the velocity it gives)",
                value: dv.into(),
            });
        }
        Ok(v1)
    }

    fn apply_velocity(&mut self, i: usize, v1: Vec3) {
        let v0 = self.particles.velocity[i];
        self.ledger.prescribed_work +=
            0.5 * self.particles.mass[i] * (v1.norm_squared() - v0.norm_squared());
        self.particles.velocity[i] = v1;
    }

    /// Prescribes (or releases with `None`) the velocity of particle `i` \[m/s\].
    pub fn set_prescribed_velocity(&mut self, i: usize, v: Option<Vec3>) -> Result<(), Error> {
        self.particles.set_prescribed_velocity(i, v)?;
        self.constrained = None;
        Ok(())
    }
    /// The domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }
    /// The periodic cell, mutable (for servo control of its lengths and velocity gradient);
    /// `None` in an open domain. Cell changes are accounted for in the rebuild criterion.
    pub fn periodic_cell_mut(&mut self) -> Option<&mut crate::PeriodicCell> {
        match &mut self.domain {
            Domain::Periodic(c) => Some(c),
            Domain::Open => None,
        }
    }
    /// Engine settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }
    /// Effective Verlet skin \[m\].
    pub fn skin(&self) -> f64 {
        self.skin
    }
    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Number of completed steps.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Current time step \[s\].
    pub fn time_step(&self) -> f64 {
        self.dt
    }
    /// `true` when the current time step was set with [`World::force_time_step`] (no
    /// stability check, neither at the call nor at later rebuilds or in
    /// [`World::step_with`]); `false` after [`World::new`] or [`World::set_time_step`].
    pub fn time_step_is_forced(&self) -> bool {
        self.dt_forced
    }
    /// Number of neighbour-list builds so far.
    pub fn rebuild_count(&self) -> u64 {
        self.rebuilds
    }
    /// Wall-clock time per phase since creation (or the last [`World::reset_timing`]).
    pub fn timing(&self) -> Timing {
        self.timing
    }
    /// Zeroes the phase timers.
    pub fn reset_timing(&mut self) {
        self.timing = Timing::default();
    }
    /// The Verlet list (sorted by `(i, j, image)`), including listed pairs not in contact.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }
    /// Contact histories aligned with [`World::pairs`].
    pub fn histories(&self) -> &[ContactHistory] {
        &self.history
    }

    /// Critical time step estimate \[s\], safety factor included.
    ///
    /// Per particle, `sqrt(m / k_t)` and `sqrt(I / k_r)` with `k_t = sum (K_n + K_s)` and
    /// `k_r = sum (K_s r^2 + K_r)` over all pairs of the Verlet list that involve the
    /// particle, whether touching or not (so grains about to touch are counted: more
    /// conservative than current contacts only), and at least
    /// [`WorldConfig::assumed_contacts`] contacts with a same-size partner. `sqrt(m/k)` is
    /// the PFC criterion and is about half of the leapfrog limit `2 / omega` of a single
    /// spring, which leaves room for the coupling of many contacts. Viscous damping and
    /// external bodies are not included (bodies report their own limit).
    pub fn stable_time_step(&self) -> f64 {
        let n = self.particles.len();
        if n == 0 {
            return f64::INFINITY;
        }
        let p = &self.particles;
        let mut kt = vec![0.0; n];
        let mut kr = vec![0.0; n];
        for pair in &self.pairs {
            let (i, j) = (pair.i as usize, pair.j as usize);
            let s = self.law.stiffness(p.radius[i], p.radius[j]);
            let t = s.normal + s.tangential;
            kt[i] += t;
            kt[j] += t;
            kr[i] += s.tangential * p.radius[i] * p.radius[i] + s.rolling;
            kr[j] += s.tangential * p.radius[j] * p.radius[j] + s.rolling;
        }
        let mut dt = f64::INFINITY;
        for i in 0..n {
            let r = p.radius[i];
            let s = self.law.stiffness(r, r);
            let a = self.config.assumed_contacts as f64;
            let kt_i = kt[i].max(a * (s.normal + s.tangential));
            let kr_i = kr[i].max(a * (s.tangential * r * r + s.rolling));
            if kt_i > 0.0 {
                dt = dt.min((p.mass[i] / kt_i).sqrt());
            }
            if kr_i > 0.0 {
                dt = dt.min((p.inertia[i] / kr_i).sqrt());
            }
        }
        self.config.safety_factor * dt
    }

    /// Sets the time step \[s\]. Errors: [`Error::UnstableTimeStep`] above
    /// [`World::stable_time_step`], [`Error::InvalidParameter`] if not finite and > 0.
    pub fn set_time_step(&mut self, dt: f64) -> Result<(), Error> {
        check_dt(dt)?;
        if self.needs_rebuild {
            self.rebuild()?;
        }
        let limit = self.stable_time_step();
        if dt > limit {
            return Err(Error::UnstableTimeStep {
                requested: dt,
                limit,
            });
        }
        self.dt = dt;
        self.dt_forced = false;
        Ok(())
    }

    /// Sets the time step \[s\] without the stability check (for a step known to be stable
    /// by other means, e.g. to reproduce another code's run). Errors only if not finite and > 0.
    pub fn force_time_step(&mut self, dt: f64) -> Result<(), Error> {
        check_dt(dt)?;
        self.dt = dt;
        self.dt_forced = true;
        Ok(())
    }

    fn cell_change(&self) -> f64 {
        match &self.domain {
            Domain::Periodic(c) => {
                let d = c.h() - self.ref_h;
                d.column(0).norm() + d.column(1).norm() + d.column(2).norm()
            }
            Domain::Open => 0.0,
        }
    }

    fn rebuild(&mut self) -> Result<(), Error> {
        let t0 = Instant::now();
        if self.needs_rebuild {
            // The particles may have been edited through `particles_mut`.
            validate_particles(&self.particles)?;
            if self.particles.len() != self.ext_force.len() {
                return Err(Error::LengthMismatch {
                    what: "particles (changed through particles_mut)",
                    got: self.particles.len(),
                    expected: self.ext_force.len(),
                });
            }
        }
        let n = self.particles.len();
        // Wrap into the cell and re-express the stored images.
        if let Domain::Periodic(cell) = &self.domain {
            let mut wraps = vec![[0i32; 3]; n];
            let mut any = false;
            for i in 0..n {
                let k = cell.wrap_image(&self.particles.position[i]);
                if k != [0, 0, 0] {
                    any = true;
                    let s = cell.shift(k);
                    self.particles.position[i] -= s;
                    self.particles.velocity[i] -= cell.velocity_gradient() * s;
                    // Rounding can leave x exactly on the upper face; the grid clamps it.
                    wraps[i] = k;
                }
            }
            if any {
                for p in &mut self.pairs {
                    let (wi, wj) = (wraps[p.i as usize], wraps[p.j as usize]);
                    for k in 0..3 {
                        let v = p.image[k] as i32 + wj[k] - wi[k];
                        p.image[k] = v.clamp(i8::MIN as i32, i8::MAX as i32) as i8;
                    }
                }
                let mut idx: Vec<usize> = (0..self.pairs.len()).collect();
                idx.sort_by_key(|&k| self.pairs[k]);
                self.pairs = idx.iter().map(|&k| self.pairs[k]).collect();
                self.history = idx.iter().map(|&k| self.history[k]).collect();
            }
        }
        let new_pairs = build_pairs(
            &self.particles.position,
            &self.particles.radius,
            &self.domain,
            self.skin,
        )?;
        // Merge: both lists sorted by key; carry history of pairs kept.
        let mut new_hist = vec![ContactHistory::default(); new_pairs.len()];
        let mut a = 0;
        for (k, p) in new_pairs.iter().enumerate() {
            while a < self.pairs.len() && self.pairs[a] < *p {
                self.drop_history(a);
                a += 1;
            }
            if a < self.pairs.len() && self.pairs[a] == *p {
                new_hist[k] = self.history[a];
                a += 1;
            }
        }
        while a < self.pairs.len() {
            self.drop_history(a);
            a += 1;
        }
        self.pairs = new_pairs;
        self.history = new_hist;
        // CSR of the pairs per particle.
        let m = self.pairs.len();
        self.i_start = vec![0; n + 1];
        self.j_start = vec![0; n + 1];
        for p in &self.pairs {
            self.i_start[p.i as usize + 1] += 1;
            self.j_start[p.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.i_start[k + 1] += self.i_start[k];
            self.j_start[k + 1] += self.j_start[k];
        }
        let mut fill = self.j_start.clone();
        self.j_list = vec![0; m];
        for (k, p) in self.pairs.iter().enumerate() {
            let j = p.j as usize;
            self.j_list[fill[j] as usize] = k as u32;
            fill[j] += 1;
        }
        self.out = vec![PairOut::default(); m];
        self.plan_tasks();
        self.ref_position = self.particles.position.clone();
        if let Domain::Periodic(c) = &self.domain {
            self.ref_h = *c.h();
        }
        self.max_disp2 = 0.0;
        self.needs_rebuild = false;
        self.rebuilds += 1;
        self.timing.neighbour += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Checks that the pair list, histories and per-particle indices of a resumed world fit
    /// together (they are rebuilt consistently otherwise).
    fn check_lists(&self) -> Result<(), Error> {
        let (n, m) = (self.particles.len(), self.pairs.len());
        for (what, got, expected) in [
            ("contact histories (checkpoint)", self.history.len(), m),
            ("pair index i_start (checkpoint)", self.i_start.len(), n + 1),
            ("pair index j_start (checkpoint)", self.j_start.len(), n + 1),
            ("pair index j_list (checkpoint)", self.j_list.len(), m),
        ] {
            if got != expected {
                return Err(Error::LengthMismatch {
                    what,
                    got,
                    expected,
                });
            }
        }
        let ordered =
            |s: &[u32]| s[0] == 0 && s[n] as usize == m && s.windows(2).all(|w| w[0] <= w[1]);
        let bad_pair = if ordered(&self.i_start) && ordered(&self.j_start) {
            let by_i = (0..n).find(|&p| {
                self.pairs[self.i_start[p] as usize..self.i_start[p + 1] as usize]
                    .iter()
                    .any(|q| q.i as usize != p || q.j <= q.i || q.j as usize >= n)
            });
            by_i.or_else(|| {
                (0..n).find(|&p| {
                    let js = &self.j_list[self.j_start[p] as usize..self.j_start[p + 1] as usize];
                    // Ascending per particle: the kernel relies on it (see `open_particles`).
                    js.windows(2).any(|w| w[0] >= w[1])
                        || js
                            .iter()
                            .any(|&e| (e as usize) >= m || self.pairs[e as usize].j as usize != p)
                })
            })
        } else {
            Some(0)
        };
        match bad_pair {
            None => Ok(()),
            Some(p) => Err(Error::InvalidParameter {
                name: "pair index of a checkpoint (particle index)",
                value: p as f64,
                reason: "the pair list and its per-particle indices do not match; \
                         use an unedited checkpoint",
            }),
        }
    }

    /// Kernel tasks and the particles left to the gather, from the current lists.
    fn plan_tasks(&mut self) {
        self.chunks = pair_chunks(&self.i_start);
        self.open = open_particles(&self.chunks, &self.i_start, &self.j_start, &self.j_list);
        let mass = &self.particles.mass;
        // The kernel's own expression, evaluated once per list instead of every step.
        self.pair_m_eff = self
            .pairs
            .iter()
            .map(|p| {
                let (mi, mj) = (mass[p.i as usize], mass[p.j as usize]);
                mi * mj / (mi + mj)
            })
            .collect();
    }

    /// A listed pair vanishes from the list: if it still held history (it cannot touch,
    /// being beyond the cut-off), its stored energy is booked as dissipated.
    fn drop_history(&mut self, a: usize) {
        let h = self.history[a];
        if !h.is_fresh() {
            let p = self.pairs[a];
            let e = self.law.stored_energy(
                self.particles.radius[p.i as usize],
                self.particles.radius[p.j as usize],
                0.0,
                &h,
            );
            self.ledger.friction += e;
        }
    }

    /// Phase 1 of a step: updates the neighbour list if needed and computes all
    /// particle–particle contact forces into `particles().force` / `.torque`. External
    /// forces may then be added with [`World::force_sink`].
    ///
    /// Errors: from a rebuild (invalid particles after [`World::particles_mut`], a cell too
    /// small, [`Error::UnstableTimeStep`] for the new list unless the step was forced);
    /// for the first step of a resumed world, [`Error::LengthMismatch`] or
    /// [`Error::InvalidParameter`] if the checkpoint's pair list and indices do not fit
    /// together (an edited or truncated file).
    pub fn compute_forces(&mut self) -> Result<(), Error> {
        if self.needs_rebuild || 2.0 * self.max_disp2.sqrt() + self.cell_change() > self.skin {
            self.rebuild()?;
            let skin_changed = std::mem::take(&mut self.skin_changed);
            if !self.dt_forced && !skin_changed {
                // Between two estimates the packing may densify: the step is allowed the
                // default factor's slack (1 / 0.8) above the new estimate, and never less
                // than the raw estimate.
                let s = self.config.safety_factor;
                let raw = self.stable_time_step() / s;
                let limit = raw * (s / WorldConfig::default().safety_factor).max(1.0);
                if self.dt > limit {
                    return Err(Error::UnstableTimeStep {
                        requested: self.dt,
                        limit,
                    });
                }
            }
        }
        // A checkpoint from before the pair forces were saved has no outputs; they are
        // fully overwritten below, so resizing keeps a resumed run bitwise identical.
        if self.out.len() != self.pairs.len() {
            self.out = vec![PairOut::default(); self.pairs.len()];
        }
        if self.chunks.is_empty() {
            // Not serialised: derived from the lists (same chunks, same sums, after a resume),
            // which a checkpoint may carry inconsistent (edited or truncated file).
            self.check_lists()?;
            self.plan_tasks();
        }
        let t0 = Instant::now();
        let dt = self.dt;
        let law = &self.law;
        let (h, lgrad) = match &self.domain {
            Domain::Periodic(c) => (*c.h(), *c.velocity_gradient()),
            Domain::Open => (Mat3::zeros(), Mat3::zeros()),
        };
        // The 27 image shifts of this step and their affine velocities, computed once
        // with the same expression as for a single pair (same bits).
        let shifts: [(Vec3, Vec3); 27] = std::array::from_fn(|c| {
            let k = [
                (c % 3) as f64 - 1.0,
                ((c / 3) % 3) as f64 - 1.0,
                (c / 9) as f64 - 1.0,
            ];
            let sh = h * Vec3::new(k[0], k[1], k[2]);
            (sh, lgrad * sh)
        });
        // Each task owns whole particles (all pairs whose `i` is one of them), so it sums
        // their `i`-side forces in list order, as a per-particle gather would, and writes
        // them straight into `force`/`torque`; only the `j` side goes through `out`.
        let i_start = &self.i_start;
        let (j_start, j_list) = (&self.j_start, &self.j_list);
        let mut tasks = Vec::with_capacity(self.chunks.len());
        let p = &mut self.particles;
        // All re-sliced to one length: one bounds check on `j` then covers the four loads.
        let n = p.position.len();
        let (pos, vel, omg, rad) = (
            &p.position[..],
            &p.velocity[..n],
            &p.angular_velocity[..n],
            &p.radius[..n],
        );
        {
            let (mut hist, mut outs) = (&mut self.history[..], &mut self.out[..]);
            let (mut fs, mut ts) = (&mut p.force[..], &mut p.torque[..]);
            for w in self.chunks.windows(2) {
                let (p0, p1) = (w[0] as usize, w[1] as usize);
                let np = p1 - p0;
                let nk = (i_start[p1] - i_start[p0]) as usize;
                let (h0, h1) = std::mem::take(&mut hist).split_at_mut(nk);
                let (o0, o1) = std::mem::take(&mut outs).split_at_mut(nk);
                let (f0, f1) = std::mem::take(&mut fs).split_at_mut(np);
                let (t0, t1) = std::mem::take(&mut ts).split_at_mut(np);
                tasks.push((p0, h0, o0, f0, t0));
                (hist, outs, fs, ts) = (h1, o1, f1, t1);
            }
        }
        let pairs_all = &self.pairs[..];
        let pair_m_eff = &self.pair_m_eff[..];
        let sums: Vec<[f64; 3]> = tasks
            .into_par_iter()
            .with_max_len(1)
            .map(|(p0, hist, out, fc, tc)| {
                let mut s = [0.0f64; 3];
                let k0 = i_start[p0] as usize;
                let mut sep = [Vec3::zeros(); PAIR_BLOCK];
                let mut vel_j = [Vec3::zeros(); PAIR_BLOCK];
                let mut dist2s = [0.0f64; PAIR_BLOCK];
                let mut dists = [0.0f64; PAIR_BLOCK];
                let mut inv_dists = [0.0f64; PAIR_BLOCK];
                let mut touching = [false; PAIR_BLOCK];
                let mut arms = [(0.0f64, 0.0f64); PAIR_BLOCK];
                let mut geo = [ContactGeometry {
                    normal: Vec3::zeros(),
                    overlap: 0.0,
                    rel_velocity: Vec3::zeros(),
                    rel_rotation: Vec3::zeros(),
                    mean_spin_normal: 0.0,
                    r1: 0.0,
                    r2: 0.0,
                    m_eff: 0.0,
                    dt,
                }; PAIR_BLOCK];
                for (q, (fq, tq)) in fc.iter_mut().zip(tc.iter_mut()).enumerate() {
                    let i = p0 + q;
                    let mut fi = Vec3::zeros();
                    let mut ti = Vec3::zeros();
                    let (a, b) = (i_start[i] as usize, i_start[i + 1] as usize);
                    let (xi, vi, wi, ri) = (pos[i], vel[i], omg[i], rad[i]);
                    let mut k = a;
                    while k < b {
                        let e = (k + PAIR_BLOCK).min(b);
                        let blk = &pairs_all[k..e];
                        // First the pairs' separations and, for every pair, the distance
                        // and its inverse: no history is read, so the square roots and
                        // divisions of consecutive pairs overlap in the pipeline instead of
                        // each waiting at the head of its pair's law.
                        for (q, pr) in blk.iter().enumerate() {
                            let j = pr.j as usize;
                            let mut xj = pos[j];
                            let mut vj = vel[j];
                            if !pr.is_primary() {
                                let (sh, dv) = image_shift(&shifts, pr.image, &h, &lgrad);
                                xj += sh;
                                vj += dv;
                            }
                            let d = xj - xi;
                            sep[q] = d;
                            vel_j[q] = vj;
                            dist2s[q] = d.norm_squared();
                        }
                        for q in 0..blk.len() {
                            let dist = dist2s[q].sqrt();
                            dists[q] = dist;
                            inv_dists[q] = 1.0 / dist;
                        }
                        // Then the contacts' geometry and the carry of their histories
                        // onto the current frame (the divisions and roots of the law's
                        // head, overlapping across pairs in the same way).
                        for (q, ((pr, hk), &m_eff)) in blk
                            .iter()
                            .zip(hist[k - k0..e - k0].iter_mut())
                            .zip(pair_m_eff[k..e].iter())
                            .enumerate()
                        {
                            let j = pr.j as usize;
                            let rj = rad[j];
                            let rsum = ri + rj;
                            touching[q] = dist2s[q] < rsum * rsum;
                            if !touching[q] {
                                continue;
                            }
                            // One division instead of three (vector / scalar divides per component).
                            let nrm = sep[q] * inv_dists[q];
                            let overlap = rsum - dists[q];
                            let li = ri - 0.5 * overlap;
                            let lj = rj - 0.5 * overlap;
                            let wj = omg[j];
                            let vrel = vi - vel_j[q] + (li * wi + lj * wj).cross(&nrm);
                            geo[q] = ContactGeometry {
                                normal: nrm,
                                overlap,
                                rel_velocity: vrel,
                                rel_rotation: (wi - wj) * dt,
                                mean_spin_normal: 0.5 * (wi + wj).dot(&nrm) * dt,
                                r1: ri,
                                r2: rj,
                                m_eff,
                                dt,
                            };
                            arms[q] = (li, lj);
                            law.carry_history(&geo[q], hk);
                        }
                        // Last the laws, in list order (the sums' order of a plain loop).
                        for (q, ((pr, hk), ok)) in blk
                            .iter()
                            .zip(hist[k - k0..e - k0].iter_mut())
                            .zip(out[k - k0..e - k0].iter_mut())
                            .enumerate()
                        {
                            if !touching[q] {
                                if !hk.is_fresh() {
                                    let rj = rad[pr.j as usize];
                                    s[0] += law.stored_energy(ri, rj, 0.0, hk);
                                    *hk = ContactHistory::default();
                                }
                                *ok = PairOut::default();
                                // Adding the zero output keeps the sums' bits (signs of zero)
                                // those of a plain sum over the particle's pairs.
                                fi += Vec3::zeros();
                                ti += Vec3::zeros();
                                continue;
                            }
                            let g = &geo[q];
                            let (li, lj) = arms[q];
                            let o = law.contact_carried(g, hk);
                            let lever = g.normal.cross(&o.force);
                            *ok = PairOut {
                                f: o.force,
                                tj: lj * lever - o.moment,
                            };
                            fi += o.force;
                            ti += li * lever + o.moment;
                            s[0] += o.friction_dissipation;
                            s[1] += o.rolling_dissipation;
                            s[2] += o.viscous_dissipation;
                        }
                        k = e;
                    }
                    // All of this particle's j-side pairs already done by this task (in
                    // list order, as the gather would): finish its force here.
                    let (js, je) = (j_start[i] as usize, j_start[i + 1] as usize);
                    if js == je || j_list[js] as usize >= k0 {
                        for &e in &j_list[js..je] {
                            let o = &out[e as usize - k0];
                            fi -= o.f;
                            ti += o.tj;
                        }
                    }
                    *fq = fi;
                    *tq = ti;
                }
                s
            })
            .collect();
        for s in sums {
            self.ledger.friction += s[0];
            self.ledger.rolling += s[1];
            self.ledger.viscous += s[2];
        }
        let out = &self.out;
        let open = &self.open;
        self.particles
            .force
            .par_chunks_mut(GATHER_CHUNK)
            .zip(self.particles.torque.par_chunks_mut(GATHER_CHUNK))
            .enumerate()
            .with_max_len(1)
            .for_each(|(c, (fc, tc))| {
                let base = c * GATHER_CHUNK;
                let lo = open.partition_point(|&p| (p as usize) < base);
                let hi = open.partition_point(|&p| (p as usize) < base + fc.len());
                for &p in &open[lo..hi] {
                    let p = p as usize;
                    let k = p - base;
                    let mut f = fc[k];
                    let mut t = tc[k];
                    for &e in &j_list[j_start[p] as usize..j_start[p + 1] as usize] {
                        let o = &out[e as usize];
                        f -= o.f;
                        t += o.tj;
                    }
                    fc[k] = f;
                    tc[k] = t;
                }
            });
        if self.ext_dirty {
            for v in self.ext_force.iter_mut().chain(self.ext_torque.iter_mut()) {
                *v = Vec3::zeros();
            }
            self.ext_dirty = false;
        }
        self.forces_ready = true;
        self.timing.forces += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Between [`World::compute_forces`] and [`World::integrate`]: read-only particles, the
    /// law, the time step, and a sink for external forces.
    pub fn force_sink(&mut self) -> (&Particles, &L, f64, ForceSink<'_>) {
        self.ext_dirty = true;
        (
            &self.particles,
            &self.law,
            self.dt,
            ForceSink {
                force: &mut self.ext_force,
                torque: &mut self.ext_torque,
            },
        )
    }

    /// Phase 2 of a step: leapfrog (central-difference) update of velocities and angular
    /// velocities (with local damping and gravity), then positions, time and cell advance.
    /// Sphere orientations are not tracked (nothing in the contact laws depends on them). Computes the forces first if
    /// [`World::compute_forces`] was not called for this step.
    ///
    /// After it, `particles().force` holds the total force of the step (contacts, external,
    /// gravity; before local damping).
    ///
    /// Errors: [`Error::NonFiniteState`] if any position or velocity became non-finite.
    pub fn integrate(&mut self) -> Result<(), Error> {
        if !self.forces_ready {
            self.compute_forces()?;
        }
        let t0 = Instant::now();
        let dt = self.dt;
        let alpha = self.config.local_damping;
        let g = self.config.gravity;
        let p = &mut self.particles;
        if self.step_over_mass.len() != p.len() || self.step_over_mass_dt.to_bits() != dt.to_bits()
        {
            self.step_over_mass = p
                .mass
                .iter()
                .zip(&p.inertia)
                .map(|(m, j)| [dt / m, dt / j])
                .collect();
            self.step_over_mass_dt = dt;
        }
        let som = &self.step_over_mass[..];
        let (mass, inertia, fixed, presc) = (&p.mass, &p.inertia, &p.fixed, &p.prescribed_velocity);
        let (ef, et, rp) = (&self.ext_force, &self.ext_torque, &self.ref_position);
        // Without a sink handed out this step the external arrays are all zeros, and with
        // zero gravity its work terms are exact zeros: skipping those loads and dot products
        // leaves every bit as it was (x + 0 and the zero increments are kept as constants).
        let has_ext = self.ext_dirty;
        let has_g = g != Vec3::zeros();
        // Without constrained particles the two constraint arrays need not be read at all.
        let constrained = *self.constrained.get_or_insert_with(|| {
            p.fixed.iter().any(|&f| f) || p.prescribed_velocity.iter().any(Option::is_some)
        });
        // Per chunk: [damping, gravity, external, prescribed, max_disp2], first bad index.
        let res: Vec<([f64; 5], usize)> = p
            .position
            .par_chunks_mut(PART_CHUNK)
            .zip(p.velocity.par_chunks_mut(PART_CHUNK))
            .zip(p.angular_velocity.par_chunks_mut(PART_CHUNK))
            .zip(p.force.par_chunks_mut(PART_CHUNK))
            .zip(p.torque.par_chunks_mut(PART_CHUNK))
            .enumerate()
            .with_max_len(1)
            .map(|(c, ((((xc, vc), wc), fc), tc))| {
                let base = c * PART_CHUNK;
                let mut e = [0.0f64; 5];
                let mut bad = usize::MAX;
                for k in 0..xc.len() {
                    let i = base + k;
                    let m = mass[i];
                    let (f_ext, t_ext) = if has_ext {
                        (ef[i], et[i])
                    } else {
                        (Vec3::zeros(), Vec3::zeros())
                    };
                    let fg = m * g;
                    let f = fc[k] + f_ext + fg;
                    let t = tc[k] + t_ext;
                    fc[k] = f;
                    tc[k] = t;
                    let (v0, w0) = (vc[k], wc[k]);
                    let (pv, fx) = if constrained {
                        (presc[i], fixed[i])
                    } else {
                        (None, false)
                    };
                    let (v1, w1) = if let Some(vp) = pv {
                        (vp, Vec3::zeros())
                    } else if fx {
                        (Vec3::zeros(), Vec3::zeros())
                    } else {
                        let mut fd = f;
                        let mut td = t;
                        if alpha > 0.0 {
                            for a in 0..3 {
                                fd[a] -= alpha * f[a].abs() * sgn(v0[a]);
                                td[a] -= alpha * t[a].abs() * sgn(w0[a]);
                            }
                        }
                        let [dtm, dti] = som[i];
                        let v1 = v0 + dtm * fd;
                        let w1 = w0 + dti * td;
                        if alpha > 0.0 {
                            // (Without damping fd - f is exactly zero: nothing to book.)
                            let va = 0.5 * (v0 + v1);
                            let wa = 0.5 * (w0 + w1);
                            e[0] -= ((fd - f).dot(&va) + (td - t).dot(&wa)) * dt;
                        }
                        (v1, w1)
                    };
                    let va = 0.5 * (v0 + v1);
                    let wa = 0.5 * (w0 + w1);
                    if has_g {
                        e[1] += fg.dot(&va) * dt;
                    }
                    if has_ext {
                        e[2] += (f_ext.dot(&va) + t_ext.dot(&wa)) * dt;
                    }
                    if pv.is_some() || fx {
                        // Energy supplied by the constraint: kinetic change minus the work of
                        // the applied forces, minus what gravity/external already booked.
                        let dke = 0.5 * m * (v1.norm_squared() - v0.norm_squared())
                            + 0.5 * inertia[i] * (w1.norm_squared() - w0.norm_squared());
                        e[3] += dke - (f.dot(&va) + t.dot(&wa)) * dt;
                    }
                    vc[k] = v1;
                    wc[k] = w1;
                    xc[k] += v1 * dt;
                    let d2 = (xc[k] - rp[i]).norm_squared();
                    if !(d2.is_finite() && v1.iter().chain(w1.iter()).all(|x| x.is_finite())) {
                        bad = bad.min(i);
                    }
                    e[4] = e[4].max(d2);
                }
                (e, bad)
            })
            .collect();
        let mut bad = usize::MAX;
        for (e, b) in res {
            self.ledger.local_damping += e[0];
            self.ledger.gravity_work += e[1];
            self.ledger.external_work += e[2];
            self.ledger.prescribed_work += e[3];
            self.max_disp2 = self.max_disp2.max(e[4]);
            bad = bad.min(b);
        }
        self.forces_ready = false;
        if bad != usize::MAX {
            return Err(Error::NonFiniteState {
                index: bad,
                step: self.step,
            });
        }
        if let Domain::Periodic(c) = &mut self.domain {
            if *c.velocity_gradient() != Mat3::zeros() {
                c.advance(dt)?;
            }
        }
        self.time += dt;
        self.step += 1;
        self.timing.integrate += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// One full step without external bodies.
    pub fn step(&mut self) -> Result<(), Error> {
        self.compute_forces()?;
        self.integrate()
    }

    /// `n` steps without external bodies, on a rayon worker ([`crate::on_worker`]).
    pub fn run(&mut self, n: u64) -> Result<(), Error> {
        crate::on_worker(|| {
            for _ in 0..n {
                self.step()?;
            }
            Ok(())
        })
    }

    /// One step with external bodies: contact forces, each body's `add_forces` (in the
    /// given order), integration, each body's `after_integration`. Also checks each body's
    /// stable step unless the step was forced.
    pub fn step_with(&mut self, bodies: &mut [&mut dyn ExternalBody<L>]) -> Result<(), Error> {
        self.compute_forces()?;
        if !self.dt_forced {
            for b in bodies.iter() {
                if let Some(limit) = b.stable_time_step(&self.particles, &self.law) {
                    if self.dt > limit {
                        return Err(Error::UnstableTimeStep {
                            requested: self.dt,
                            limit,
                        });
                    }
                }
            }
        }
        {
            let (parts, law, dt, mut sink) = self.force_sink();
            for b in bodies.iter_mut() {
                b.add_forces(parts, law, dt, &mut sink)?;
            }
        }
        self.integrate()?;
        for b in bodies.iter_mut() {
            b.after_integration(&self.particles, self.dt)?;
        }
        Ok(())
    }

    fn pair_geometry(&self, k: usize) -> (usize, usize, Vec3, f64) {
        let pr = self.pairs[k];
        let (i, j) = (pr.i as usize, pr.j as usize);
        let mut xj = self.particles.position[j];
        if let Domain::Periodic(c) = &self.domain {
            xj += c.shift([pr.image[0] as i32, pr.image[1] as i32, pr.image[2] as i32]);
        }
        let d = xj - self.particles.position[i];
        let overlap = self.particles.radius[i] + self.particles.radius[j] - d.norm();
        (i, j, d, overlap)
    }

    /// Current particle–particle contacts (pairs with positive overlap at the current
    /// positions) with the forces of the last [`World::compute_forces`] (zero for a contact
    /// that formed during the last integration).
    pub fn contacts(&self) -> impl Iterator<Item = ContactInfo> + '_ {
        (0..self.pairs.len()).filter_map(move |k| {
            let (i, j, d, overlap) = self.pair_geometry(k);
            if overlap <= 0.0 {
                return None;
            }
            let n = d.normalize();
            let f = self.out.get(k).map(|o| o.f).unwrap_or_else(Vec3::zeros);
            let fnn = f.dot(&n);
            Some(ContactInfo {
                i,
                j,
                normal: n,
                branch: d,
                overlap,
                normal_force: -fnn,
                shear_force: f - fnn * n,
                force: f,
            })
        })
    }

    /// Number of contacts with positive overlap at the current positions.
    pub fn contact_count(&self) -> usize {
        (0..self.pairs.len())
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&k| self.pair_geometry(k).3 > 0.0)
            .count()
    }

    /// Coordination number Z = 2 N_c / N over all particles (rattlers included).
    pub fn coordination_number(&self) -> f64 {
        if self.particles.is_empty() {
            return 0.0;
        }
        2.0 * self.contact_count() as f64 / self.particles.len() as f64
    }

    /// Energy snapshot. The elastic energy uses the current positions for the normal spring
    /// and the stored shear/rolling springs; kinetic energy uses the mid-step velocities.
    /// With leapfrog the exactly conserved elastic term would be `k d_n d_(n+1) / 2`; using
    /// `k d_(n+1)^2 / 2` instead makes the balance close to O(k d v dt), i.e. small for
    /// a stable step (tests bound it).
    pub fn energy(&self) -> EnergyReport {
        let p = &self.particles;
        let elastic: f64 = (0..self.pairs.len())
            .map(|k| {
                let (i, j, _, overlap) = self.pair_geometry(k);
                let h = &self.history[k];
                if overlap <= 0.0 && h.is_fresh() {
                    0.0
                } else {
                    self.law
                        .stored_energy(p.radius[i], p.radius[j], overlap.max(0.0), h)
                }
            })
            .sum();
        EnergyReport {
            kinetic_translational: p.kinetic_energy_translational(),
            kinetic_rotational: p.kinetic_energy_rotational(),
            elastic,
            ledger: self.ledger,
        }
    }
}

#[inline(always)]
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Checks every particle: finite state, radius, mass and inertia finite and > 0.
fn validate_particles(particles: &Particles) -> Result<(), Error> {
    let n = particles.len();
    for (what, len) in [
        ("velocity", particles.velocity.len()),
        ("angular_velocity", particles.angular_velocity.len()),
        ("force", particles.force.len()),
        ("torque", particles.torque.len()),
        ("radius", particles.radius.len()),
        ("mass", particles.mass.len()),
        ("inertia", particles.inertia.len()),
        ("fixed", particles.fixed.len()),
        ("prescribed_velocity", particles.prescribed_velocity.len()),
        ("id", particles.id.len()),
    ] {
        if len != n {
            return Err(Error::LengthMismatch {
                what,
                got: len,
                expected: n,
            });
        }
    }
    for i in 0..n {
        for (what, v) in [
            ("position", &particles.position[i]),
            ("velocity", &particles.velocity[i]),
            ("angular velocity", &particles.angular_velocity[i]),
        ] {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(Error::NonFiniteVector {
                    index: i,
                    what,
                    value: (*v).into(),
                });
            }
        }
        if !(particles.radius[i].is_finite() && particles.radius[i] > 0.0) {
            return Err(Error::InvalidRadius {
                index: i,
                value: particles.radius[i],
            });
        }
        for m in [particles.mass[i], particles.inertia[i]] {
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::InvalidMass { index: i, value: m });
            }
        }
    }
    Ok(())
}

fn check_dt(dt: f64) -> Result<(), Error> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "dt",
            value: dt,
            reason: "time step must be finite and > 0",
        })
    }
}
