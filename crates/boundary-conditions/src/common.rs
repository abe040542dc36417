//! Pieces shared by the boundaries: per-particle stiffness cache, sample statistics,
//! the quasi-static check, the servo law.

use crate::control::{AxialControl, ServoConfig, TimeStepPolicy};
use crate::error::{BoundaryError, Result};
use dem_core::{ContactLaw, Particles, World};
use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::borrow::Cow;

/// Per-particle sums of the stiffnesses of listed pairs, as dem-core's own estimate counts
/// them, refreshed when the neighbour list is rebuilt.
///
/// Serde: the contents and the list they belong to, so that a boundary read back from a
/// checkpoint keeps the cache it had. Rebuilt on load instead, a cache filled at a later
/// step than the saved one would report a neighbour-list change and re-set the time step
/// to the limit of the moment ([`apply_time_step`]), which drifts between rebuilds with
/// the grains near a wall or a membrane: the resumed run would take another step. The
/// world's own step can be infinite (no stiffness at all), which JSON cannot hold: saved as
/// `None`.
#[derive(Debug, Clone, Default)]
pub(crate) struct PairStiffness {
    /// Translational `sum (K_n + K_s)` \[N/m\], with dem-core's assumed minimum.
    pub kt: Vec<f64>,
    /// Rotational `sum (K_s r^2 + K_r)` \[N m/rad\], same minimum rule.
    pub kr: Vec<f64>,
    /// World's own stable step (safety included) \[s\].
    pub world_dt: f64,
    /// Rebuild count the cache belongs to.
    pub rebuild: u64,
    /// Step count and pair count when filled (a different world, e.g. after a law change,
    /// can share the rebuild count).
    pub step: u64,
    pub pairs: usize,
    pub valid: bool,
}

impl PairStiffness {
    /// True when the cache describes the world's current neighbour list.
    pub fn is_current<L: ContactLaw>(&self, world: &World<L>) -> bool {
        self.valid
            && self.rebuild == world.rebuild_count()
            && self.pairs == world.pairs().len()
            && self.step <= world.step_count()
    }

    /// Refreshes the cache if the world rebuilt its list since. Returns true if refreshed.
    pub fn refresh<L: ContactLaw>(&mut self, world: &World<L>) -> bool {
        if self.is_current(world) {
            return false;
        }
        let p = world.particles();
        let law = world.law();
        let n = p.len();
        self.kt.clear();
        self.kt.resize(n, 0.0);
        self.kr.clear();
        self.kr.resize(n, 0.0);
        for pair in world.pairs() {
            let (i, j) = (pair.i as usize, pair.j as usize);
            let s = law.stiffness(p.radius[i], p.radius[j]);
            let t = s.normal + s.tangential;
            self.kt[i] += t;
            self.kt[j] += t;
            self.kr[i] += s.tangential * p.radius[i] * p.radius[i] + s.rolling;
            self.kr[j] += s.tangential * p.radius[j] * p.radius[j] + s.rolling;
        }
        let a = world.config().assumed_contacts as f64;
        for i in 0..n {
            let r = p.radius[i];
            let s = law.stiffness(r, r);
            self.kt[i] = self.kt[i].max(a * (s.normal + s.tangential));
            self.kr[i] = self.kr[i].max(a * (s.tangential * r * r + s.rolling));
        }
        self.world_dt = world.stable_time_step();
        self.rebuild = world.rebuild_count();
        self.step = world.step_count();
        self.pairs = world.pairs().len();
        self.valid = true;
        true
    }
}

#[derive(Serialize)]
struct PairStiffnessOut<'a> {
    kt: &'a [f64],
    kr: &'a [f64],
    world_dt: Option<f64>,
    rebuild: u64,
    step: u64,
    pairs: usize,
    valid: bool,
}

#[derive(Deserialize)]
struct PairStiffnessIn {
    kt: Vec<f64>,
    kr: Vec<f64>,
    world_dt: Option<f64>,
    rebuild: u64,
    step: u64,
    pairs: usize,
    valid: bool,
}

impl Serialize for PairStiffness {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        PairStiffnessOut {
            kt: &self.kt,
            kr: &self.kr,
            world_dt: self.world_dt.is_finite().then_some(self.world_dt),
            rebuild: self.rebuild,
            step: self.step,
            pairs: self.pairs,
            valid: self.valid,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for PairStiffness {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let c = PairStiffnessIn::deserialize(d)?;
        if c.kt.len() != c.kr.len() {
            return Err(serde::de::Error::custom(format!(
                "pair-stiffness cache: {} translational and {} rotational entries",
                c.kt.len(),
                c.kr.len()
            )));
        }
        Ok(Self {
            kt: c.kt,
            kr: c.kr,
            world_dt: c.world_dt.unwrap_or(f64::INFINITY),
            rebuild: c.rebuild,
            step: c.step,
            pairs: c.pairs,
            valid: c.valid,
        })
    }
}

/// Mean diameter \[m\] and mean grain density \[kg/m^3\] (total mass / total volume).
/// A boundary is built for one particle set: stepping a world whose particle count changed
/// (particles added or removed after construction) is refused instead of indexing
/// per-particle wall histories out of range.
pub(crate) fn check_particle_count<L: ContactLaw>(expected: usize, world: &World<L>) -> Result<()> {
    let got = world.particles().len();
    if got != expected {
        return Err(BoundaryError::ParticleCountMismatch { expected, got });
    }
    Ok(())
}

pub(crate) fn sample_scales(p: &Particles) -> (f64, f64) {
    let d = p.mean_diameter();
    let vol = p.solid_volume();
    let m: f64 = p.mass.iter().sum();
    (d, if vol > 0.0 { m / vol } else { 0.0 })
}

/// Validates an axial control against the quasi-static and speed caps.
pub(crate) fn check_axial(
    control: &AxialControl,
    servo: &ServoConfig,
    h0: f64,
    d_mean: f64,
    rho: f64,
    p_ref: f64,
) -> Result<()> {
    control.validate()?;
    if let AxialControl::StrainRate {
        rate,
        allow_dynamic,
    }
    | AxialControl::TrueStrainRate {
        rate,
        allow_dynamic,
    } = *control
    {
        let speed = rate.abs() * h0;
        if speed > servo.max_platen_speed {
            return Err(BoundaryError::PlatenSpeedAboveCap {
                speed,
                cap: servo.max_platen_speed,
            });
        }
        if !allow_dynamic && rate != 0.0 {
            if p_ref.is_nan() || p_ref <= 0.0 {
                return Err(BoundaryError::NoConfinement { rate, p_ref });
            }
            let i = granular_stats::inertia_number(rate, d_mean, rho, p_ref)?;
            if i > servo.max_inertia_number {
                return Err(BoundaryError::RateAboveQuasiStaticCap {
                    rate,
                    inertia_number: i,
                    cap: servo.max_inertia_number,
                    p_ref,
                });
            }
        }
    }
    Ok(())
}

/// Servo speed along the outward normal \[m/s\] (or strain rate when `area` is a volume
/// ratio): `alpha (measured - target) area / (k dt)`, capped at `cap`. Returns
/// `(speed, saturated)`. With no stiffness the face moves at the cap towards the target.
pub(crate) fn servo_speed(
    measured: f64,
    target: f64,
    area: f64,
    k: f64,
    dt: f64,
    alpha: f64,
    cap: f64,
) -> (f64, bool) {
    let err = measured - target;
    if err == 0.0 {
        return (0.0, false);
    }
    let raw = if k > 0.0 {
        alpha * err * area / (k * dt)
    } else {
        cap * err.signum()
    };
    if raw.abs() > cap {
        (cap * raw.signum(), true)
    } else {
        (raw, false)
    }
}

/// Applies the time-step policy: `limit` is the combined stable step \[s\]. A step set
/// with [`World::force_time_step`] is the caller's word and is kept under every policy.
pub(crate) fn apply_time_step<L: ContactLaw>(
    world: &mut World<L>,
    policy: TimeStepPolicy,
    limit: f64,
    event: bool,
) -> Result<()> {
    let dt = world.time_step();
    if world.time_step_is_forced() {
        return Ok(());
    }
    match policy {
        TimeStepPolicy::Auto => {
            if limit.is_finite() && (dt > limit || (event && dt != limit)) {
                match world.set_time_step(limit) {
                    // The world rebuilt its list inside and found a lower limit of its own.
                    Err(dem_core::Error::UnstableTimeStep { limit: l, .. }) => {
                        world.set_time_step(l)?
                    }
                    r => r?,
                }
            }
            Ok(())
        }
        TimeStepPolicy::Check => {
            if dt > limit {
                Err(BoundaryError::UnstableTimeStep {
                    requested: dt,
                    limit,
                })
            } else {
                Ok(())
            }
        }
    }
}

/// Per plane wall, the particles that can touch it or come within `r + skin` of it before
/// the next refresh, so that the per-step wall loops visit those instead of every particle.
///
/// Built from the positions of a neighbour-list rebuild: until the next rebuild no particle
/// moves more than half the world's skin from them (dem-core's rebuild rule), and the lists
/// are rebuilt whenever a wall has moved more than half the skin since. A particle is
/// listed for a wall when its gap is below `r + 3 skin` (one skin of that is the limit test's
/// reach, one the travel of particle and wall, one the step that triggers the next rebuild)
/// or its history with the wall is not fresh; any other particle is farther than
/// `r + skin` from the wall until the lists are rebuilt, and the loops would skip it. The
/// lists are ascending, so the loops visit the listed particles in the order of a full loop
/// and give the same bits. Not saved: rebuilt at the first step after a load.
#[derive(Debug, Clone, Default)]
pub(crate) struct WallCandidates {
    /// Per wall, ascending particle indices.
    pub lists: Vec<Vec<u32>>,
    /// Every particle listed for some wall, ascending.
    pub any: Vec<u32>,
    /// Wall positions at the build \[m\].
    built_at: Vec<f64>,
    rebuild: u64,
    particles: usize,
    valid: bool,
}

impl WallCandidates {
    /// Rebuilds the lists if the world rebuilt its neighbour list or a wall moved more
    /// than half the skin since the last build. `gap(w, i)` is particle `i`'s centre
    /// distance to wall `w` (positive inside), `fresh(w, i)` whether its history with the
    /// wall is fresh.
    pub fn refresh<L: ContactLaw>(
        &mut self,
        world: &World<L>,
        walls: &[f64],
        gap: impl Fn(usize, usize) -> f64,
        fresh: impl Fn(usize, usize) -> bool,
    ) {
        if self.is_current(world, walls) {
            return;
        }
        let skin = world.skin();
        let p = world.particles();
        self.lists.resize(walls.len(), Vec::new());
        for (w, list) in self.lists.iter_mut().enumerate() {
            list.clear();
            list.extend(
                (0..p.len())
                    .filter(|&i| gap(w, i) < p.radius[i] + 3.0 * skin || !fresh(w, i))
                    .map(|i| i as u32),
            );
        }
        self.any.clear();
        for list in &self.lists {
            self.any.extend_from_slice(list);
        }
        self.any.sort_unstable();
        self.any.dedup();
        self.built_at.clear();
        self.built_at.extend_from_slice(walls);
        self.rebuild = world.rebuild_count();
        self.particles = p.len();
        self.valid = true;
    }

    /// Lists every particle for each of `walls` walls: for a caller that cannot tell when
    /// the world rebuilds its list (a boundary stepped as a dem-core `ExternalBody`). The
    /// next refresh rebuilds the lists.
    pub fn list_all(&mut self, walls: usize, particles: usize) {
        let all_listed = !self.valid
            && self.lists.len() == walls
            && self.any.len() == particles
            && self.lists.iter().all(|l| l.len() == particles);
        if all_listed {
            return;
        }
        let all: Vec<u32> = (0..particles as u32).collect();
        self.lists = vec![all.clone(); walls];
        self.any = all;
        self.valid = false;
    }

    /// True when the lists were built for the world's current neighbour list (a rebuild
    /// since makes them stale until the next refresh).
    pub fn is_current<L: ContactLaw>(&self, world: &World<L>, walls: &[f64]) -> bool {
        let skin = world.skin();
        self.valid
            && self.rebuild == world.rebuild_count()
            && self.particles == world.particles().len()
            && self.built_at.len() == walls.len()
            && self
                .built_at
                .iter()
                .zip(walls)
                .all(|(a, b)| (a - b).abs() <= 0.5 * skin)
    }

    /// The particles near any of `walls` when the lists are current, every particle
    /// otherwise (in increasing index order either way).
    pub fn near_any<L: ContactLaw>(&self, world: &World<L>, walls: &[f64]) -> Cow<'_, [u32]> {
        if self.is_current(world, walls) {
            Cow::Borrowed(&self.any)
        } else {
            Cow::Owned((0..world.particles().len() as u32).collect())
        }
    }
}

/// The stable step `min(sqrt(m / k), sqrt(I / k_rot))` over grains, from each grain's pair
/// of ratios `(m / k, I / k_rot)` (`INFINITY` for a grain that does not bind) \[s\].
///
/// The order-free minimum is shared out between threads, and the roots are taken of the
/// minimum ratios: the same bits as the minimum of the roots (the root is correctly rounded
/// and monotone), two roots per call instead of two per grain. The boundaries' limits run
/// every step; serially this loop was 3.5 % of a 2-thread paper-scale box step.
pub(crate) fn stable_step_of_ratios(ratios: impl ParallelIterator<Item = (f64, f64)>) -> f64 {
    let (m_over_k, i_over_k) = ratios.reduce(
        || (f64::INFINITY, f64::INFINITY),
        |a, b| (a.0.min(b.0), a.1.min(b.1)),
    );
    m_over_k.sqrt().min(i_over_k.sqrt())
}
