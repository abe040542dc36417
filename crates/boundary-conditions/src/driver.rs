//! Running a boundary: equilibrium measures and isotropic compaction.

use crate::boundary::{Boundary, BoundaryState};
use crate::error::{check_param, check_target, BoundaryError, Result};
use dem_core::{ContactLaw, Mat3, World};
use granular_stats::Contact;
use serde::{Deserialize, Serialize};

/// Particle–particle contacts of `world` as granular-stats contacts (force of `i` on `j`).
pub fn particle_contacts<L: ContactLaw>(world: &World<L>) -> Vec<Contact> {
    world
        .contacts()
        .map(|c| Contact {
            i: c.i,
            j: c.j,
            normal: c.normal,
            branch: c.branch,
            force: -c.force,
        })
        .collect()
}

/// Love–Weber average stress \[Pa\] (compression positive) of the specimen: the
/// particle–particle contacts plus the particle–boundary contacts (branch from the centre
/// to the contact point), over the boundary's volume. In static equilibrium this equals the
/// stress from the boundary forces exactly (average stress theorem), whatever the size of
/// the grains next to the walls.
///
/// Errors: [`BoundaryError::Stats`] when there are no contacts or the volume is not > 0.
pub fn specimen_stress<L: ContactLaw>(
    world: &World<L>,
    boundary: &dyn Boundary<L>,
) -> Result<Mat3> {
    let mut c = particle_contacts(world);
    c.extend(boundary.boundary_contacts());
    Ok(granular_stats::love_weber_stress(
        &c,
        boundary.state().volume,
    )?)
}

/// Unbalanced force ratio \[-\]: mean magnitude of the net force on the particles over the
/// mean magnitude of the contact forces (particle–particle and particle–boundary), after
/// the last step (YADE's `unbalancedForce`). 0 in perfect equilibrium; `f64::INFINITY`
/// when no contact carries force.
pub fn unbalanced_force_ratio<L: ContactLaw>(world: &World<L>, boundary: &dyn Boundary<L>) -> f64 {
    let p = world.particles();
    if p.is_empty() {
        return 0.0;
    }
    let net: f64 = p.force.iter().map(|f| f.norm()).sum::<f64>() / p.len() as f64;
    let mut sum = 0.0;
    let mut n = 0usize;
    for c in world.contacts() {
        sum += c.force.norm();
        n += 1;
    }
    for c in boundary.boundary_contacts() {
        sum += c.force.norm();
        n += 1;
    }
    if n == 0 || sum == 0.0 {
        return f64::INFINITY;
    }
    net / (sum / n as f64)
}

/// Settings of [`compact_isotropic`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompactionConfig {
    /// Target isotropic stress \[Pa\], compression positive, > 0.
    pub target: f64,
    /// Relative tolerance on every boundary stress (lateral x, y, top, bottom) \[-\], > 0.
    /// Default 0.01.
    pub stress_tolerance: f64,
    /// Bound on the unbalanced force ratio \[-\], > 0. Default 0.01.
    pub unbalanced_tolerance: f64,
    /// Steps between two convergence checks, >= 1. Default 100.
    pub check_interval: u64,
    /// Consecutive checks that must pass, >= 1. Default 3 (guards against a passing
    /// snapshot of an oscillating state).
    pub checks_in_a_row: u32,
    /// Step budget. Default 200 000.
    pub max_steps: u64,
    /// Bound on the relative change of the boundary volume between two checks,
    /// `|V - V_prev| / V` \[-\], or `None` (default) for no volume criterion. A membrane
    /// keeps sinking into the surface voids of the sample long after the stresses and the
    /// forces on the grains have settled; this criterion waits for that creep to fade, so
    /// that it does not show up as volumetric strain in the test that follows.
    #[serde(default)]
    pub volume_tolerance: Option<f64>,
}

impl CompactionConfig {
    /// Defaults for a target stress \[Pa\].
    pub fn new(target: f64) -> Self {
        Self {
            target,
            stress_tolerance: 0.01,
            unbalanced_tolerance: 0.01,
            check_interval: 100,
            checks_in_a_row: 3,
            max_steps: 200_000,
            volume_tolerance: None,
        }
    }
}

/// What [`compact_isotropic`] reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompactionReport {
    /// Steps run.
    pub steps: u64,
    /// Boundary state at the end.
    pub state: BoundaryState,
    /// Unbalanced force ratio at the end \[-\].
    pub unbalanced: f64,
    /// Largest relative stress error at the end \[-\].
    pub stress_error: f64,
}

/// Isotropic compaction (or consolidation) to `cfg.target`: sets both controls to a stress
/// servo at the target and steps until every boundary stress is within the tolerance, the
/// unbalanced force ratio below its bound and (if set) the volume change since the last
/// check below `volume_tolerance`, `checks_in_a_row` checks in a row. Leaves the controls at
/// the target (the sample stays consolidated).
///
/// Errors: [`BoundaryError::InvalidStressTarget`], [`BoundaryError::InvalidParameter`],
/// [`BoundaryError::NotConverged`] with the last state when the budget runs out, and any
/// step error.
pub fn compact_isotropic<L: ContactLaw>(
    boundary: &mut dyn Boundary<L>,
    world: &mut World<L>,
    cfg: &CompactionConfig,
) -> Result<CompactionReport> {
    // On a rayon worker: each step's parallel regions then start from inside the pool.
    dem_core::on_worker(|| compact_on_worker(boundary, world, cfg))
}

fn compact_on_worker<L: ContactLaw>(
    boundary: &mut dyn Boundary<L>,
    world: &mut World<L>,
    cfg: &CompactionConfig,
) -> Result<CompactionReport> {
    check_target("isotropic compaction", cfg.target)?;
    if cfg.target == 0.0 {
        return Err(BoundaryError::InvalidStressTarget {
            what: "isotropic compaction (must be > 0)",
            value: 0.0,
        });
    }
    check_param(
        "stress_tolerance",
        cfg.stress_tolerance,
        cfg.stress_tolerance > 0.0,
        "must be > 0",
    )?;
    check_param(
        "unbalanced_tolerance",
        cfg.unbalanced_tolerance,
        cfg.unbalanced_tolerance > 0.0,
        "must be > 0",
    )?;
    if cfg.check_interval == 0 || cfg.checks_in_a_row == 0 {
        return Err(BoundaryError::InvalidParameter {
            name: "check_interval / checks_in_a_row",
            value: 0.0,
            reason: "must be >= 1",
        });
    }
    if let Some(v) = cfg.volume_tolerance {
        check_param("volume_tolerance", v, v > 0.0, "must be > 0, or None")?;
    }
    boundary.set_isotropic_target(cfg.target)?;
    let mut steps = 0u64;
    let mut passed = 0u32;
    let mut last = (0.0, f64::INFINITY, [0.0; 4], f64::INFINITY);
    let mut volume = boundary.state().volume;
    while steps < cfg.max_steps {
        for _ in 0..cfg.check_interval {
            boundary.step(world)?;
        }
        steps += cfg.check_interval;
        let s = boundary.state();
        let st = [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ];
        let err = st
            .iter()
            .map(|v| ((v - cfg.target) / cfg.target).abs())
            .fold(0.0, f64::max);
        let ub = unbalanced_force_ratio(world, boundary);
        let creep = ((s.volume - volume) / s.volume).abs();
        volume = s.volume;
        last = (err, ub, st, creep);
        let settled = cfg.volume_tolerance.is_none_or(|v| creep <= v);
        if err <= cfg.stress_tolerance && ub <= cfg.unbalanced_tolerance && settled {
            passed += 1;
            if passed >= cfg.checks_in_a_row {
                return Ok(CompactionReport {
                    steps,
                    state: s,
                    unbalanced: ub,
                    stress_error: err,
                });
            }
        } else {
            passed = 0;
        }
    }
    Err(BoundaryError::NotConverged {
        steps,
        target: cfg.target,
        stresses: last.2,
        unbalanced: last.1,
        volume_change: last.3,
    })
}
