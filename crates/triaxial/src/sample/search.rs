//! A target void ratio: the one pass (the preparation friction steered down during one
//! compaction) and the friction search (a full preparation per trial).

use super::preparation::{
    full_compaction, membrane_first_stage, membrane_second_stage, walls_first_stage,
    walls_second_stage,
};
use super::{
    generate_cloud, prepare, Law, PorosityMeasure, PreparedSample, SampleBoundary, SampleSpec,
};
use crate::error::{check, Result, TriaxialError};
pub use crate::measure::{boundary_porosity, porosity_in_measurement_sphere};
use boundary_conditions::{compact_isotropic, BoundaryKind};
use dem_core::World;
use serde::{Deserialize, Serialize};

/// A target void ratio and the preparation frictions a preparation may use to reach it:
/// the parameters of [`prepare_to_void_ratio`] and of the examples' preparation
/// ([`crate::config::prepare_closest`], [`crate::config::prepare_or_reuse`]), which turns
/// them into a [`OnePassConfig`] ([`VoidRatioTarget::one_pass`]). The void ratio grows with
/// the preparation friction, so `mu_low` gives the densest sample and `mu_high` the loosest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VoidRatioTarget {
    /// Target void ratio \[-\], > 0, measured as the spec's [`SampleSpec::porosity_measure`]
    /// says.
    pub void_ratio: f64,
    /// Accepted `|e - void_ratio|` \[-\], > 0.
    pub tolerance: f64,
    /// Lowest preparation friction \[-\], >= 0.
    pub mu_low: f64,
    /// Highest preparation friction \[-\], > `mu_low`.
    pub mu_high: f64,
    /// Most trials (full preparations) of the friction search, >= 2; for the one pass, a
    /// quarter of its friction levels and one more than its re-aims.
    pub max_trials: usize,
}

impl VoidRatioTarget {
    /// `void_ratio` within `tolerance`, preparation friction in `[mu_low, mu_high]`, at most
    /// `max_trials` trials.
    pub fn new(
        void_ratio: f64,
        tolerance: f64,
        mu_low: f64,
        mu_high: f64,
        max_trials: usize,
    ) -> Self {
        Self {
            void_ratio,
            tolerance,
            mu_low,
            mu_high,
            max_trials,
        }
    }

    /// Checks every field. Errors: [`TriaxialError::InvalidParameter`] naming it.
    pub fn validate(&self) -> Result<()> {
        check(
            "target void ratio",
            self.void_ratio,
            self.void_ratio > 0.0,
            "must be > 0",
        )?;
        check(
            "tolerance",
            self.tolerance,
            self.tolerance > 0.0,
            "must be > 0",
        )?;
        check("mu_low", self.mu_low, self.mu_low >= 0.0, "must be >= 0")?;
        check(
            "mu_high",
            self.mu_high,
            self.mu_high > self.mu_low,
            "must be > mu_low",
        )?;
        Ok(())
    }

    /// The one pass to this target: the friction steered down from `mu_high` to at most
    /// `mu_low`, with at most `4 max_trials` friction levels and `max_trials - 1` (at most
    /// 2) re-aims after the shearing-law consolidation; the other settings at their
    /// defaults.
    pub fn one_pass(&self) -> OnePassConfig {
        OnePassConfig {
            max_levels: 4 * self.max_trials.max(1),
            max_corrections: self.max_trials.saturating_sub(1).min(2),
            ..OnePassConfig::new(self.void_ratio, self.tolerance, self.mu_low, self.mu_high)
        }
    }
}

/// One trial of [`prepare_to_void_ratio`] (a full preparation at this friction), or one
/// friction level of [`prepare_one_pass`] (the void ratio it settled at, was extrapolated
/// to when left early, or fell to when it overshot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrictionTrial {
    /// Preparation friction \[-\].
    pub friction: f64,
    /// Void ratio reached \[-\].
    pub void_ratio: f64,
}

/// What [`prepare_to_void_ratio`] or [`prepare_one_pass`] reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VoidRatioSearch {
    /// Target void ratio \[-\].
    pub target: f64,
    /// Void ratio reached by the returned sample \[-\].
    pub reached: f64,
    /// Its preparation friction \[-\].
    pub friction: f64,
    /// Every trial in order (regula falsi: the bracket ends first, the second only when the
    /// first missed the target), or every friction level of the one pass.
    pub trials: Vec<FrictionTrial>,
    /// True if `|reached - target| <= tolerance`.
    pub converged: bool,
}

/// Prepares `spec` with the preparation friction chosen in `[mu_low, mu_high]` of `target`
/// so that the void ratio is within its `tolerance` of its `void_ratio` (regula falsi with
/// the Illinois modification on `e(mu) - target`; the void ratio grows with the friction). Each trial is
/// a full preparation of the same cloud, so the result is reproducible. After `max_trials`
/// the trial closest to the target is returned with `converged = false`.
///
/// Errors: [`TriaxialError::VoidRatioUnreachable`] when the target is outside the void
/// ratios of the two bracket ends; invalid bracket; errors of [`prepare`].
pub fn prepare_to_void_ratio(
    spec: &SampleSpec,
    target: &VoidRatioTarget,
) -> Result<(PreparedSample, VoidRatioSearch)> {
    prepare_to_void_ratio_reporting(spec, target, |_| {})
}

/// [`prepare_to_void_ratio`], calling `on_trial` with each trial as it ends: a search on
/// thousands of grains runs for tens of minutes per trial, and this is where a caller can
/// show how it goes (the examples print each trial on stderr).
///
/// Errors: those of [`prepare_to_void_ratio`].
pub fn prepare_to_void_ratio_reporting(
    spec: &SampleSpec,
    search: &VoidRatioTarget,
    mut on_trial: impl FnMut(&FrictionTrial),
) -> Result<(PreparedSample, VoidRatioSearch)> {
    search.validate()?;
    let VoidRatioTarget {
        void_ratio: target,
        tolerance,
        mu_low,
        mu_high,
        max_trials,
    } = *search;
    let mut run = |mu: f64| -> Result<PreparedSample> {
        let mut s = spec.clone();
        s.preparation_friction = mu;
        let s = prepare(&s)?;
        on_trial(&FrictionTrial {
            friction: mu,
            void_ratio: s.report.void_ratio,
        });
        Ok(s)
    };
    let mut trials = Vec::new();
    let mut best: Option<PreparedSample> = None;
    let keep =
        |s: PreparedSample, trials: &mut Vec<FrictionTrial>, best: &mut Option<PreparedSample>| {
            trials.push(FrictionTrial {
                friction: s.spec.preparation_friction,
                void_ratio: s.report.void_ratio,
            });
            let better = best.as_ref().is_none_or(|b| {
                (s.report.void_ratio - target).abs() < (b.report.void_ratio - target).abs()
            });
            if better {
                *best = Some(s);
            }
        };
    let close = |b: &Option<PreparedSample>| {
        b.as_ref()
            .is_some_and(|s| (s.report.void_ratio - target).abs() <= tolerance)
    };
    let lo = run(mu_low)?;
    let (mut a, mut fa) = (mu_low, lo.report.void_ratio - target);
    keep(lo, &mut trials, &mut best);
    // A bracket end that already meets the target ends the search (it used to run on).
    if close(&best) {
        return Ok(finish_search(best, trials, target, true));
    }
    let hi = run(mu_high)?;
    let (mut b, mut fb) = (mu_high, hi.report.void_ratio - target);
    keep(hi, &mut trials, &mut best);
    if fa * fb > 0.0 {
        return Err(TriaxialError::VoidRatioUnreachable {
            target,
            e_low: trials[0].void_ratio,
            e_high: trials[1].void_ratio,
            mu_low,
            mu_high,
        });
    }
    if close(&best) {
        return Ok(finish_search(best, trials, target, true));
    }
    let mut side = 0i32;
    while !close(&best) && trials.len() < max_trials.max(2) {
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let s = run(c)?;
        let fc = s.report.void_ratio - target;
        keep(s, &mut trials, &mut best);
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    let converged = close(&best);
    Ok(finish_search(best, trials, target, converged))
}

fn finish_search(
    best: Option<PreparedSample>,
    trials: Vec<FrictionTrial>,
    target: f64,
    converged: bool,
) -> (PreparedSample, VoidRatioSearch) {
    let sample = best.expect("a trial was kept");
    let search = VoidRatioSearch {
        target,
        reached: sample.report.void_ratio,
        friction: sample.spec.preparation_friction,
        trials,
        converged,
    };
    (sample, search)
}

/// Settings of [`prepare_one_pass`]: the preparation friction is steered down during one
/// compaction of the cloud until the void ratio reaches the target (the YADE triaxial
/// recipe of lowering the friction under the confining stress, with a controller instead of
/// a fixed schedule).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OnePassConfig {
    /// Target void ratio \[-\], > 0, measured as the spec's
    /// [`SampleSpec::porosity_measure`] says.
    pub target: f64,
    /// Accepted `|e - target|` of the prepared sample \[-\], > 0. Default 0.01.
    pub tolerance: f64,
    /// Sliding friction of the compaction from the cloud \[-\] (default 0.5): the loosest
    /// void ratio the pass can give is the one this friction gives. Must be > `mu_min`.
    pub mu_start: f64,
    /// Lowest sliding friction the pass may lower to \[-\], >= 0 (default 0.02): the densest
    /// void ratio it can give.
    pub mu_min: f64,
    /// Factor of the first friction reduction, in (0, 1) (default 0.5); later reductions
    /// follow the slope of the void ratio against `ln(mu)` measured on the way, each by a
    /// factor in \[0.25, 0.9\].
    pub first_factor: f64,
    /// Steps between two measurements of the void ratio, >= 1 (default 1000).
    pub check_interval: u64,
    /// A friction level has settled when the void ratio changed by at most this over the
    /// last two measurements \[-\], > 0 (default 0.001), every boundary stress is within
    /// `stress_tolerance` of the target and the unbalanced force ratio is below
    /// `unbalanced_tolerance` (the spec's full tolerances, not the five times looser ones of
    /// the first stage of [`prepare`]: a packing that just meets those still creeps, by
    /// several hundredths of void ratio in a small periodic cell).
    pub settle_change: f64,
    /// A level is left before it has settled when the largest relative stress error is at
    /// most this \[-\] (the sample carries the load) and two void ratios in a row
    /// extrapolated from the last three measurements (Aitken) are above
    /// `target + tolerance` and within `tolerance` of each other (default 0.25).
    pub early_stress_error: f64,
    /// Most friction levels, restarts after an overshoot included, >= 1 (default 24).
    pub max_levels: usize,
    /// How often the pass aims again when the consolidation with the shearing law moved the
    /// void ratio out of the tolerance (default 2; each costs a second stage).
    pub max_corrections: usize,
}

impl Default for OnePassConfig {
    fn default() -> Self {
        Self {
            target: 0.668,
            tolerance: 0.01,
            mu_start: 0.5,
            mu_min: 0.02,
            first_factor: 0.5,
            check_interval: 1000,
            settle_change: 0.001,
            early_stress_error: 0.25,
            max_levels: 24,
            max_corrections: 2,
        }
    }
}

impl OnePassConfig {
    /// The defaults for `target` \[-\] within `tolerance` \[-\], friction in
    /// `[mu_min, mu_start]`.
    pub fn new(target: f64, tolerance: f64, mu_min: f64, mu_start: f64) -> Self {
        Self {
            target,
            tolerance,
            mu_start,
            mu_min,
            ..Default::default()
        }
    }

    /// Checks every field. Errors: [`TriaxialError::InvalidParameter`] naming it.
    pub fn validate(&self) -> Result<()> {
        check(
            "target void ratio",
            self.target,
            self.target > 0.0,
            "must be > 0",
        )?;
        check(
            "tolerance",
            self.tolerance,
            self.tolerance > 0.0,
            "must be > 0",
        )?;
        check("mu_min", self.mu_min, self.mu_min >= 0.0, "must be >= 0")?;
        check(
            "mu_start",
            self.mu_start,
            self.mu_start > self.mu_min,
            "must be > mu_min",
        )?;
        check(
            "first_factor",
            self.first_factor,
            self.first_factor > 0.0 && self.first_factor < 1.0,
            "must be in (0, 1)",
        )?;
        check(
            "settle_change",
            self.settle_change,
            self.settle_change > 0.0,
            "must be > 0",
        )?;
        check(
            "early_stress_error",
            self.early_stress_error,
            self.early_stress_error > 0.0,
            "must be > 0",
        )?;
        if self.check_interval == 0 || self.max_levels == 0 {
            return Err(TriaxialError::InvalidParameter {
                name: "check_interval / max_levels",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

/// The void ratio of a sample under preparation, as `spec.porosity_measure` says (the
/// membrane's rigid first stage: the measurement sphere, or the cylinder's volume).
fn current_void_ratio(
    spec: &SampleSpec,
    world: &World<Law>,
    boundary: &SampleBoundary,
) -> Result<f64> {
    let by_volume =
        |b: &SampleBoundary| boundary_porosity(world.particles(), b.as_dyn().state().volume);
    let sphere = matches!(
        (spec.porosity_measure, boundary),
        (PorosityMeasure::MeasurementSphere, _)
            | (PorosityMeasure::Paper, SampleBoundary::RigidCylinder(_))
    );
    let n = if sphere {
        porosity_in_measurement_sphere(world, boundary)?.porosity
    } else {
        by_volume(boundary)
    };
    Ok(n / (1.0 - n))
}

/// How one friction level of the one pass ended.
#[derive(Debug)]
enum LevelEnd {
    /// Settled at this void ratio; `true` when the brake raised the friction on the way.
    Settled(f64, bool),
    /// Left early: this void ratio was extrapolated for the level, above the band.
    Early(f64),
    /// The void ratio fell below the band.
    Overshoot(f64),
}

/// Runs the current level (friction already set in `world`) until it ends.
#[allow(clippy::too_many_arguments)]
fn run_level(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
    aim: f64,
    first: bool,
    accept: bool,
    brake: Option<f64>,
    world: &mut World<Law>,
    boundary: &mut SampleBoundary,
    steps: &mut u64,
    levels: usize,
) -> Result<LevelEnd> {
    let p0 = spec.cell_pressure;
    let mut es: Vec<f64> = Vec::new();
    let mut last_inf: Option<f64> = None;
    let mut braked = false;
    // Armed, the brake reads the void ratio ten times per check: a collapsing packing can
    // cross the whole band between two checks. The checks themselves keep their interval.
    let peek = if brake.is_some() {
        (cfg.check_interval / 10).max(1)
    } else {
        cfg.check_interval
    };
    loop {
        if *steps >= spec.max_steps {
            return Err(TriaxialError::PreparationBudget {
                steps: *steps,
                levels,
                void_ratio: es.last().copied().unwrap_or(f64::NAN),
                target: cfg.target,
            });
        }
        let mut done = 0;
        while done < cfg.check_interval {
            let n = peek.min(cfg.check_interval - done);
            for _ in 0..n {
                boundary.as_dyn_mut().step(world)?;
            }
            done += n;
            if let Some(hold) = brake.filter(|_| !braked) {
                if current_void_ratio(spec, world, boundary)? <= aim + cfg.tolerance {
                    // Raising the friction stops the sliding that densifies the packing,
                    // so it settles near the void ratio it had when braked.
                    world.set_law(world.law().with_friction(hold))?;
                    braked = true;
                }
            }
        }
        *steps += cfg.check_interval;
        let e = current_void_ratio(spec, world, boundary)?;
        if !first && !accept && e < aim - cfg.tolerance {
            return Ok(LevelEnd::Overshoot(e));
        }
        let b = boundary.as_dyn();
        let s = b.state();
        let err = [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ]
        .iter()
        .map(|v| ((v - p0) / p0).abs())
        .fold(0.0, f64::max);
        let ub = boundary_conditions::unbalanced_force_ratio(world, b);
        // Over the last two checks: a slow creep must have faded too.
        let change = (es.len() >= 2).then(|| (es[es.len() - 2] - e).abs());
        es.push(e);
        if err <= spec.stress_tolerance
            && ub <= spec.unbalanced_tolerance
            && change.is_some_and(|c| c <= cfg.settle_change)
        {
            return Ok(LevelEnd::Settled(e, braked));
        }
        let e_inf = aitken(&es);
        if !accept && !braked && err <= cfg.early_stress_error {
            // Two extrapolations in a row above the band and within the tolerance of each
            // other: one alone is often far off while the packing still rearranges.
            if let (Some(a), Some(b)) = (e_inf, last_inf) {
                let band = aim + cfg.tolerance;
                if a > band && b > band && (a - b).abs() <= cfg.tolerance {
                    return Ok(LevelEnd::Early(a));
                }
            }
        }
        last_inf = e_inf;
    }
}

/// Aitken's extrapolation of the last three void ratios, when they fall at a slowing rate.
fn aitken(es: &[f64]) -> Option<f64> {
    let [.., a, b, c] = es else { return None };
    let (d1, d2) = (b - a, c - b);
    (d1 < 0.0 && d2 < 0.0 && d2 / d1 < 0.9).then(|| {
        let r = d2 / d1;
        c + d2 * r / (1.0 - r)
    })
}

/// After an overshoot (or a consolidation denser than the new aim): the friction of the
/// next run of the level, half-way (geometric mean) back to the level before; after three
/// restarts from the same start (the third braked), that start is dropped when an older
/// one (not the cloud's) is left, and the level that began there is run again half-way
/// between its friction and the one before it: the state a level was left early at can
/// carry more creep than its extrapolation said.
fn restart(
    starts: &mut Vec<(World<Law>, SampleBoundary, f64)>,
    hist: &mut Vec<(f64, f64)>,
    restarts: &mut usize,
    mu: &mut f64,
) {
    *restarts += 1;
    if *restarts >= 4 && starts.len() > 2 {
        if let Some((_, _, popped)) = starts.pop() {
            *mu = popped;
        }
        // The dropped level leaves the slope too: its end is no longer on the way down.
        hist.pop();
        *restarts = 0;
    }
    if let Some((_, _, prev)) = starts.last() {
        *mu = (prev * *mu).sqrt();
    }
}

/// The next, lower friction: along the slope of `e` against `ln(mu)` of the last two
/// levels when it is positive, else `first_factor`; by a factor in \[0.25, 0.9\]; not
/// below `mu_min`.
fn next_friction(cfg: &OnePassConfig, hist: &[(f64, f64)], mu: f64, aim: f64) -> f64 {
    let l = mu.ln();
    let mut step = cfg.first_factor.ln();
    if let [.., (l0, e0), (l1, e1)] = hist {
        let slope = (e1 - e0) / (l1 - l0);
        if slope.is_finite() && slope > 0.0 {
            step = (aim + 0.25 * cfg.tolerance - e1) / slope;
        }
    }
    let step = step.clamp(0.25f64.ln(), 0.9f64.ln());
    (l + step).exp().max(cfg.mu_min)
}

/// One-pass preparation of `spec` to `cfg.target`: one compaction of the cloud, its
/// sliding friction steered down from `cfg.mu_start` (rolling friction kept at
/// `spec.preparation_rolling_friction`) under the confining stress until the void ratio
/// (`spec.porosity_measure`) is within `cfg.tolerance` of the target; then, as in
/// [`prepare`], the shearing law and a consolidation to the full tolerances. When that
/// consolidation moves the void ratio out of the tolerance the pass aims again, by the
/// amount it moved, from the state it had reached (at most `cfg.max_corrections` times).
///
/// Each friction level runs until its void ratio settles, or is left early when the sample
/// carries the load and its extrapolated void ratio stays above the band. A level that
/// goes below the band is run again from its start (the world and boundary are cloned at
/// every level) with the friction half-way (geometric mean) to the level before: lowering
/// the friction only densifies a packing, so the pass never has to loosen one. After three
/// restarts from the same start the pass goes one level further back (the state a level
/// was left early at can carry more creep than its extrapolation said); back at the end of
/// the first level, the third run is accepted wherever it settles (a small packing can
/// creep through the band at any friction near the last one), and `converged` says
/// whether it is within the tolerance. The third restart from one start brakes: as its
/// void ratio enters the band the friction goes back up to the start's
/// (raising the friction stops the sliding that densifies), and the level settles where
/// the brake held it. A packing of a few hundred grains can jump from one stable
/// arrangement to a much denser one between two nearby frictions, across the band, which
/// no friction of its own reaches; the braked sample keeps the friction it was braked to
/// as its `spec.preparation_friction` (its [`FrictionTrial`] lists the lowered one).
///
/// The returned [`VoidRatioSearch`] lists every level in order (its friction and the void
/// ratio it reached or was extrapolated to); `friction` is the friction the returned
/// sample was compacted at (the last level's, or the one it was braked to), also written
/// into the sample's `spec.preparation_friction`. A target looser than `mu_start` gives or
/// denser than `mu_min` gives returns the closest sample with `converged = false`.
/// Deterministic: the same spec and settings give the same bits, with any thread count.
///
/// The membrane's rigid cylinder keeps platen friction `mu_start` while the grains' is
/// lowered (the first stage of [`prepare`] uses the preparation friction for both), and its
/// last level is consolidated to the full tolerances before the membrane is installed, as
/// in [`prepare`]. The report's `compaction_steps` counts every step of the first stage,
/// levels run again after an overshoot included.
///
/// Errors: [`OnePassConfig::validate`], [`SampleSpec::validate`], cloud generation;
/// [`TriaxialError::PreparationBudget`] when the first stage used `spec.max_steps` steps or
/// `cfg.max_levels` levels (raise them, or widen the tolerance); the errors of the second
/// stage of [`prepare`].
pub fn prepare_one_pass(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
) -> Result<(PreparedSample, VoidRatioSearch)> {
    prepare_one_pass_reporting(spec, cfg, |_| {})
}

/// [`prepare_one_pass`], calling `on_level` with each friction level as it ends.
///
/// Errors: those of [`prepare_one_pass`].
pub fn prepare_one_pass_reporting(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
    mut on_level: impl FnMut(&FrictionTrial),
) -> Result<(PreparedSample, VoidRatioSearch)> {
    cfg.validate()?;
    let mut spec = spec.clone();
    spec.preparation_friction = cfg.mu_start;
    spec.validate()?;
    let cloud = generate_cloud(&spec)?;
    let membrane = spec.boundary == BoundaryKind::FlexibleMembrane;
    let (mut world, mut boundary) = if membrane {
        let (w, b) = membrane_first_stage(&spec, &cloud, cfg.mu_start)?;
        (w, SampleBoundary::RigidCylinder(b))
    } else {
        walls_first_stage(&spec, &cloud, cfg.mu_start)?
    };
    boundary
        .as_dyn_mut()
        .set_isotropic_target(spec.cell_pressure)?;
    let second = |spec: &SampleSpec, world: &World<Law>, b: &SampleBoundary, steps: u64| match b {
        SampleBoundary::RigidCylinder(r) => {
            // The membrane is installed stress-free at the rigid cylinder's geometry, so
            // that geometry is consolidated to the full tolerances first, as in prepare().
            let (mut w, mut r) = (world.clone(), r.clone());
            let c = compact_isotropic(&mut r, &mut w, &full_compaction(spec))?;
            membrane_second_stage(spec, &cloud, &w, &r, steps + c.steps)
        }
        other => walls_second_stage(spec, &cloud, world, other.clone(), steps),
    };
    let target = cfg.target;
    let mut aim = target;
    let mut mu = cfg.mu_start;
    let mut steps = 0u64;
    let mut trials: Vec<FrictionTrial> = Vec::new();
    // (ln mu, void ratio) of the levels passed on the way down, for the slope.
    let mut hist: Vec<(f64, f64)> = Vec::new();
    // The states at the start of the levels on the way down (the last: the current level's),
    // each with the friction of the level before it; the first is the cloud.
    let mut starts = vec![(world.clone(), boundary.clone(), mu)];
    let mut corrections = 0usize;
    let mut best: Option<PreparedSample> = None;
    let set_mu = |world: &mut World<Law>, mu: f64| -> Result<()> {
        Ok(world.set_law(world.law().with_friction(mu))?)
    };
    let mut first = true;
    let mut restarts = 0usize;
    loop {
        if trials.len() >= cfg.max_levels {
            return Err(TriaxialError::PreparationBudget {
                steps,
                levels: trials.len(),
                void_ratio: trials.last().map_or(f64::NAN, |t| t.void_ratio),
                target,
            });
        }
        // Two restarts from the first level's end and the third run is accepted as it
        // settles (a packing that creeps through the band at any friction near the last).
        let accept = restarts >= 2 && starts.len() <= 2;
        // Three overshoots from the same start: the void ratio jumps across the band
        // between two frictions (a small packing collapses from one stable arrangement to a
        // denser one), so this run brakes, back to the start's friction, as it enters the
        // band; when it overshoots all the same, the pass goes one start back.
        let brake = starts.last().filter(|_| restarts == 3).map(|(_, _, m)| *m);
        let end = run_level(
            &spec,
            cfg,
            aim,
            first,
            accept,
            brake,
            &mut world,
            &mut boundary,
            &mut steps,
            trials.len(),
        )?;
        let e = match end {
            LevelEnd::Settled(e, _) | LevelEnd::Early(e) | LevelEnd::Overshoot(e) => e,
        };
        let t = FrictionTrial {
            friction: mu,
            void_ratio: e,
        };
        on_level(&t);
        trials.push(t);
        let was_first = first;
        first = false;
        let descend = |world: &mut World<Law>,
                       boundary: &SampleBoundary,
                       mu: &mut f64,
                       starts: &mut Vec<(World<Law>, SampleBoundary, f64)>,
                       hist: &mut Vec<(f64, f64)>,
                       e: f64,
                       aim: f64,
                       restarts: &mut usize|
         -> Result<()> {
            hist.push((mu.ln(), e));
            starts.push((world.clone(), boundary.clone(), *mu));
            *restarts = 0;
            *mu = next_friction(cfg, hist, *mu, aim);
            set_mu(world, *mu)
        };
        match end {
            LevelEnd::Overshoot(_) => {
                restart(&mut starts, &mut hist, &mut restarts, &mut mu);
                let top = starts.last().expect("the cloud's start is never removed");
                (world, boundary) = (top.0.clone(), top.1.clone());
                set_mu(&mut world, mu)?;
            }
            LevelEnd::Early(e) => descend(
                &mut world,
                &boundary,
                &mut mu,
                &mut starts,
                &mut hist,
                e,
                aim,
                &mut restarts,
            )?,
            LevelEnd::Settled(e, braked) => {
                if braked {
                    // The sample is in equilibrium with the friction it was braked to.
                    mu = brake.expect("braked only when armed");
                }
                let within = (e - aim).abs() <= cfg.tolerance || accept;
                let floor = mu <= cfg.mu_min;
                let too_loose_target = was_first && e < aim - cfg.tolerance;
                if within || floor || too_loose_target {
                    spec.preparation_friction = mu;
                    let sample = second(&spec, &world, &boundary, steps)?;
                    let e2 = sample.report.void_ratio;
                    let better = best
                        .as_ref()
                        .is_none_or(|b| (e2 - target).abs() < (b.report.void_ratio - target).abs());
                    if better {
                        best = Some(sample);
                    }
                    let done = (e2 - target).abs() <= cfg.tolerance;
                    if done || !within || corrections >= cfg.max_corrections {
                        return Ok(finish_search(best, trials, target, done));
                    }
                    corrections += 1;
                    aim -= e2 - e;
                    if e > aim + cfg.tolerance {
                        descend(
                            &mut world,
                            &boundary,
                            &mut mu,
                            &mut starts,
                            &mut hist,
                            e,
                            aim,
                            &mut restarts,
                        )?;
                    } else if was_first {
                        // Looser than the start friction gives: out of reach.
                        return Ok(finish_search(best, trials, target, false));
                    } else {
                        // Denser than the new aim: the level again from its start, with the
                        // friction half-way to the level before.
                        restart(&mut starts, &mut hist, &mut restarts, &mut mu);
                        let top = starts.last().expect("the cloud's start is never removed");
                        (world, boundary) = (top.0.clone(), top.1.clone());
                        set_mu(&mut world, mu)?;
                    }
                } else {
                    descend(
                        &mut world,
                        &boundary,
                        &mut mu,
                        &mut starts,
                        &mut hist,
                        e,
                        aim,
                        &mut restarts,
                    )?;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SpecimenShape;

    /// A small box settled at friction 0.5, its void ratio in the measurement sphere.
    fn settled_loose(n: usize) -> (SampleSpec, World<Law>, SampleBoundary, f64) {
        let shape = SpecimenShape::Box {
            width_x: 0.04,
            width_y: 0.04,
            height: 0.06,
        };
        let mut spec = SampleSpec::new(BoundaryKind::RigidBox, shape, n, 100e3);
        spec.shear_law = spec.shear_law.with_rolling_friction(0.0);
        spec.seed = 3;
        spec.porosity_measure = PorosityMeasure::MeasurementSphere;
        let cloud = generate_cloud(&spec).unwrap();
        let (mut world, mut boundary) = walls_first_stage(&spec, &cloud, 0.5).unwrap();
        boundary
            .as_dyn_mut()
            .set_isotropic_target(spec.cell_pressure)
            .unwrap();
        let cfg = OnePassConfig::default();
        let mut steps = 0;
        let end = run_level(
            &spec,
            &cfg,
            0.0,
            true,
            true,
            None,
            &mut world,
            &mut boundary,
            &mut steps,
            0,
        )
        .unwrap();
        let LevelEnd::Settled(e, false) = end else {
            panic!("the first level settles")
        };
        (spec, world, boundary, e)
    }

    #[test]
    fn a_braked_level_settles_in_the_band_a_plain_level_falls_through() {
        let (spec, world, boundary, e_loose) = settled_loose(150);
        // Friction cut tenfold: unbraked, the packing densifies far below a band set a
        // little under the loose void ratio.
        let cfg = OnePassConfig {
            tolerance: 0.005,
            ..OnePassConfig::default()
        };
        let aim = e_loose - 0.015;
        let run = |brake: Option<f64>| {
            let (mut w, mut b) = (world.clone(), boundary.clone());
            w.set_law(w.law().with_friction(0.05)).unwrap();
            let mut steps = 0;
            let end = run_level(
                &spec, &cfg, aim, false, false, brake, &mut w, &mut b, &mut steps, 1,
            )
            .unwrap();
            (end, w)
        };
        let (plain, _) = run(None);
        assert!(
            matches!(plain, LevelEnd::Overshoot(e) if e < aim - cfg.tolerance),
            "e_loose {e_loose}"
        );
        let (braked, w) = run(Some(0.5));
        match braked {
            LevelEnd::Settled(e, true) => {
                eprintln!("loose {e_loose}, aim {aim}, braked and settled at {e}");
                assert!((e - aim).abs() <= cfg.tolerance, "e {e}, aim {aim}");
                assert!(e < e_loose - 0.01, "densified before the brake: e {e}");
            }
            other => panic!("the braked level settles: {other:?}, e_loose {e_loose}, aim {aim}"),
        }
        // Left with the friction it was braked to.
        assert_eq!(w.law().friction(), 0.5);
    }
}
