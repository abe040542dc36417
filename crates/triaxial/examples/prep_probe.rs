//! Probe: one-pass preparation vs. the regula-falsi search, timed.
//! `cargo run --release -p triaxial --example prep_probe -- N BOUNDARY one|search [paper]`
use boundary_conditions::BoundaryKind;
use std::time::Instant;
use triaxial::{config::DrainedCompareConfig, prepare_one_pass_reporting, prepare_to_void_ratio_reporting, OnePassConfig};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let kind = match a.get(2).map(|s| s.as_str()).unwrap_or("RigidBox") {
        "PeriodicCell" => BoundaryKind::PeriodicCell,
        "FlexibleMembrane" => BoundaryKind::FlexibleMembrane,
        _ => BoundaryKind::RigidBox,
    };
    let method = a.get(3).cloned().unwrap_or("one".into());
    let cfg = DrainedCompareConfig { paper_scale: true, n: Some(n), ..Default::default() };
    let spec = cfg.spec(kind);
    let t0 = Instant::now();
    let on = |t: &triaxial::FrictionTrial| eprintln!("  level/trial: mu {:.4} -> e {:.4}  {:.1} s", t.friction, t.void_ratio, t0.elapsed().as_secs_f64());
    let (s, search) = if method == "one" {
        prepare_one_pass_reporting(&spec, &OnePassConfig::new(0.668, 0.01, 0.02, 0.5), on).unwrap()
    } else {
        prepare_to_void_ratio_reporting(&spec, 0.668, 0.01, 0.02, 0.5, 6, on).unwrap()
    };
    let r = &s.report;
    println!("{method} {kind:?} n {n}: {:.1} s, {} levels/trials, converged {}, e {:.4} (box/vol e {:.4}), mu {:.4}, steps {} + {}, stresses {:?}, ub {:.4}",
        t0.elapsed().as_secs_f64(), search.trials.len(), search.converged, r.void_ratio,
        r.boundary_porosity / (1.0 - r.boundary_porosity), search.friction, r.compaction_steps, r.consolidation_steps,
        r.stresses.map(|x| (x / 100.0).round() / 10.0), r.unbalanced);
    if a.get(4).is_some() { s.save(std::path::Path::new(&format!("/tmp/probe_{method}_{n}_{kind:?}.json"))).unwrap(); }
}
