//! Times one preparation of `drained_compare`'s paper-scale spec (any grain count): the
//! one pass (`prepare_one_pass`) or the regula-falsi search (`prepare_to_void_ratio`),
//! target e0 0.668 within 0.01, friction in [0.02, 0.5], each level or trial printed on
//! stderr as it ends (docs/performance.md, "Preparation in one pass").
//!
//! `cargo run --release -p triaxial --example prep_probe -- N BOUNDARY one|search [SAVE.json]`
//! (BOUNDARY: RigidBox, PeriodicCell or FlexibleMembrane; `DEM_PROBE_SMALL=1`: the default
//! 100 mm scale instead of the paper's 200 mm).
use boundary_conditions::BoundaryKind;
use std::time::Instant;
use triaxial::{
    config::DrainedCompareConfig, prepare_one_pass_reporting, prepare_to_void_ratio_reporting,
    FrictionTrial, OnePassConfig, TriaxialError, VoidRatioTarget,
};

fn main() -> Result<(), TriaxialError> {
    let a: Vec<String> = std::env::args().collect();
    let cli = |option: &str, reason: &str| TriaxialError::Cli {
        option: option.into(),
        reason: reason.into(),
    };
    let n: usize = match a.get(1) {
        Some(s) => s.parse().map_err(|_| cli("N", "a grain count"))?,
        None => 2000,
    };
    let kind = match a.get(2).map(|s| s.as_str()).unwrap_or("RigidBox") {
        "RigidBox" => BoundaryKind::RigidBox,
        "PeriodicCell" => BoundaryKind::PeriodicCell,
        "FlexibleMembrane" => BoundaryKind::FlexibleMembrane,
        _ => {
            return Err(cli(
                "BOUNDARY",
                "RigidBox, PeriodicCell or FlexibleMembrane",
            ))
        }
    };
    let method = a.get(3).map(|s| s.as_str()).unwrap_or("one");
    // `drained_compare`'s default scale (100 mm wide) with DEM_PROBE_SMALL=1, else paper scale.
    let cfg = DrainedCompareConfig {
        paper_scale: std::env::var("DEM_PROBE_SMALL").is_err(),
        n: Some(n),
        ..Default::default()
    };
    let spec = cfg.spec(kind);
    let t0 = Instant::now();
    let on = |t: &FrictionTrial| {
        eprintln!(
            "  mu {:.4} -> e {:.4}, {:.1} s",
            t.friction,
            t.void_ratio,
            t0.elapsed().as_secs_f64()
        )
    };
    let (s, search) = match method {
        "one" => {
            prepare_one_pass_reporting(&spec, &OnePassConfig::new(0.668, 0.01, 0.02, 0.5), on)?
        }
        "search" => prepare_to_void_ratio_reporting(
            &spec,
            &VoidRatioTarget::new(0.668, 0.01, 0.02, 0.5, 6),
            on,
        )?,
        _ => return Err(cli("METHOD", "one or search")),
    };
    let r = &s.report;
    println!(
        "{method} {kind:?} n {n}: {:.1} s, {} levels/trials, converged {}, e {:.4} (boundary volume {:.4}), mu {:.4}, steps {} + {}, stresses {:?} Pa, unbalanced {:.4}",
        t0.elapsed().as_secs_f64(),
        search.trials.len(),
        search.converged,
        r.void_ratio,
        r.boundary_porosity / (1.0 - r.boundary_porosity),
        search.friction,
        r.compaction_steps,
        r.consolidation_steps,
        r.stresses.map(|x| x.round()),
        r.unbalanced
    );
    if let Some(path) = a.get(4) {
        s.save(std::path::Path::new(path))?;
    }
    Ok(())
}
