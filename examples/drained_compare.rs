//! The paper's Section 3.2 comparison: the same grading, grain count, void ratio target and
//! contact law, drained at 400 kPa, in a rigid box, a periodic cell and the flexible
//! membrane.
//!
//! ```text
//! cargo run --release --example drained_compare                  # all three, 560 grains, under 10 min
//! cargo run --release --example drained_compare -- --boundaries RigidBox,PeriodicCell
//!                                                                 # the two rigid boundaries only
//! cargo run --release --example drained_compare -- --paper-scale # 7,500 grains, 200 x 200 x 300 mm
//! cargo run --release --example drained_compare -- --paper-scale --samples out/samples
//!                                                                 # save the samples, reuse them next time
//! options: --config examples/configs/drained_compare.toml, or any key: --out DIR --n N
//!          --strain EPS --inertia I --e0 E --boundaries RigidBox,FlexibleMembrane ... (--help)
//! ```
//!
//! The membrane specimen is the cylinder of the same volume and height as the box (diameter
//! `W sqrt(4/pi)`), so the grains are the same in the three. The void ratio is measured in
//! the 95 % measurement sphere (design §8) of every boundary (`porosity_measure`): at a few
//! hundred grains the rigid box's own volume counts a loose layer along its walls, which puts
//! e = 0.668 out of its reach; `--porosity-measure Paper` measures the box and the cell by
//! their volume, as the paper does at 7,500 grains.
//!
//! Prints a table of the initial coordination number and fabric anisotropy, the peak
//! deviator and its strain, and the volumetric strain at the end; writes one CSV per
//! boundary (design §12 columns with units), VTK snapshots of the particles (and of the
//! membrane mesh) at eps_a = 0, half and the end, the configuration used, and with the
//! `plots` feature (on by default) SVG charts of the three runs.

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use std::time::Instant;
use triaxial::checkpoint::TestPlan;
use triaxial::config::{self, fail, Cli, DrainedCompareConfig, ExampleTests, TestStatus};
use triaxial::{MonotonicConfig, PorosityMeasure, StopReason, TestResult, VoidRatioTarget};

const USAGE: &str = "drained_compare: drained triaxial compression in RigidBox, PeriodicCell and FlexibleMembrane (paper Section 3.2)";

fn file_name(kind: BoundaryKind) -> &'static str {
    match kind {
        BoundaryKind::RigidBox => "rigid_box",
        BoundaryKind::PeriodicCell => "periodic_cell",
        BoundaryKind::FlexibleMembrane => "flexible_membrane",
    }
}

/// The grain count of a column's sample.
fn n_grains(cfg: &DrainedCompareConfig, kind: BoundaryKind) -> usize {
    match cfg.spec(kind).sizing {
        triaxial::Sizing::Count { n } => n,
        _ => cfg.spec(kind).grading().map_or(0, |(_, n)| n),
    }
}

/// One column's cost, printed as the machine-readable `column=...` line.
struct ColumnTiming {
    kind: BoundaryKind,
    grains: usize,
    prepare_s: f64,
    shear_s: f64,
    steps: u64,
    /// Steps `shear_s` covers: all of them, or those since the checkpoint of a resumed run.
    timed_steps: u64,
    /// Mean time step of the shearing \[s\].
    dt_s: f64,
    strain: f64,
}

impl ColumnTiming {
    fn new(
        kind: BoundaryKind,
        grains: usize,
        prepare_s: f64,
        shear_s: f64,
        resumed_at: Option<u64>,
        r: &TestResult,
    ) -> Self {
        let (first, last) = (r.records.first(), r.records.last());
        let steps = match (first, last) {
            (Some(a), Some(b)) => b.step - a.step,
            _ => 0,
        };
        let time = match (first, last) {
            (Some(a), Some(b)) => b.time - a.time,
            _ => 0.0,
        };
        let timed_steps = match (resumed_at, last) {
            (Some(k), Some(b)) => b.step.saturating_sub(k),
            _ => steps,
        };
        Self {
            kind,
            grains,
            prepare_s,
            shear_s,
            steps,
            timed_steps,
            dt_s: if steps > 0 { time / steps as f64 } else { 0.0 },
            strain: last.map_or(0.0, |b| b.eps_a),
        }
    }
}

impl std::fmt::Display for ColumnTiming {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = if self.timed_steps > 0 {
            1e3 * self.shear_s / self.timed_steps as f64
        } else {
            0.0
        };
        write!(
            f,
            "column={:?} grains={} prepare_s={:.1} shear_s={:.1} steps={} dt_s={:.4e} ms_per_step={:.4} strain={:.5}",
            self.kind, self.grains, self.prepare_s, self.shear_s, self.steps, self.dt_s, ms, self.strain
        )
    }
}

fn main() {
    config::exit_quietly_on_closed_stdout();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg: DrainedCompareConfig = match config::from_args(&args, USAGE) {
        Ok(Cli::Run(c)) => c,
        Ok(Cli::Help(h)) => {
            println!("{h}");
            return;
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let out = PathBuf::from(&cfg.out);
    let sigma_c = cfg.cell_pressure;
    let n = cfg.spec(BoundaryKind::RigidBox).sizing;
    let names: Vec<String> = cfg
        .boundaries
        .iter()
        .map(|&k| file_name(k).into())
        .collect();
    let mut tests = ExampleTests::new(&out, names, cfg.checkpoint_minutes, cfg.resume.as_deref())
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        });
    println!(
        "drained compression at {} kPa: {n:?}, Toyoura grading scaled to fill, e0 target {}, to eps_a = {} at I = {:e}",
        sigma_c / 1e3, cfg.e0, cfg.strain, cfg.inertia
    );
    let start = Instant::now();
    let mut rows: Vec<(BoundaryKind, [f64; 2], TestResult, PathBuf)> = Vec::new();
    let mut timing: Vec<ColumnTiming> = Vec::new();
    for &kind in &cfg.boundaries {
        let name = file_name(kind);
        let csv = tests.csv(name);
        let status = tests
            .status(name)
            .unwrap_or_else(|e| fail(&format!("{kind:?}: --resume"), e));
        let mut resumed_at = None;
        let (r, e0, prepare_s, shear_s) = match status {
            TestStatus::Done(records) => {
                println!(
                    "{kind:?}: finished before the checkpoint; {} records read back from {}",
                    records.len(),
                    csv.display()
                );
                let r = TestResult {
                    boundary: format!("{kind:?}"),
                    stop: StopReason::TargetStrain,
                    max_inertia_number: records.iter().map(|x| x.inertia).fold(0.0, f64::max),
                    records_above_inertia_cap: 0,
                    warnings: Vec::new(),
                    vtk: Vec::new(),
                    records,
                };
                let first = r.records[0];
                let e0 = match cfg.porosity_measure {
                    PorosityMeasure::Paper => first.void_ratio,
                    _ => first.void_ratio_sphere,
                };
                (r, [e0, first.void_ratio], 0.0, 0.0)
            }
            TestStatus::Resume => {
                let (_, report) = tests.resumed_sample().expect("a checkpoint to resume");
                let e_volume = report.boundary_porosity / (1.0 - report.boundary_porosity);
                let e0 = [report.void_ratio, e_volume];
                println!(
                    "{kind:?}: resuming from {}",
                    cfg.resume.as_deref().unwrap_or("")
                );
                resumed_at = tests.resumed_step();
                let t = Instant::now();
                let r = tests
                    .resume(name)
                    .unwrap_or_else(|e| fail(&format!("{kind:?}: test failed"), e));
                (r, e0, 0.0, t.elapsed().as_secs_f64())
            }
            TestStatus::Fresh => {
                let t = Instant::now();
                let spec = cfg.spec(kind);
                let samples = cfg.samples.as_ref().map(PathBuf::from);
                let (s, note) = config::prepare_or_reuse(
                    &spec,
                    &VoidRatioTarget::new(cfg.e0, cfg.preparation.e0_tolerance, 0.02, 0.5, 6),
                    true,
                    cfg.nearest,
                    samples.as_deref(),
                )
                .unwrap_or_else(|e| fail(&format!("{kind:?}: preparation failed"), e));
                let prepare_s = if note.contains("; loaded from ") {
                    0.0
                } else {
                    t.elapsed().as_secs_f64()
                };
                println!(
                    "{kind:?}: prepared in {:.0} s: {note}",
                    t.elapsed().as_secs_f64()
                );
                if let Some(m) = s.report.measurement_sphere {
                    println!(
                        "{kind:?}: void ratio {:.3} in the 95 % measurement sphere ({} grains reach it), {:.3} from the {} volume; stresses x {:.1}, y {:.1}, top {:.1}, bottom {:.1} kPa",
                        m.void_ratio,
                        m.n_intersecting,
                        s.report.boundary_porosity / (1.0 - s.report.boundary_porosity),
                        if kind == BoundaryKind::FlexibleMembrane { "Eq. 8" } else { "boundary" },
                        s.report.stresses[0] / 1e3,
                        s.report.stresses[1] / 1e3,
                        s.report.stresses[2] / 1e3,
                        s.report.stresses[3] / 1e3
                    );
                }
                let p = s.world.particles();
                let d = p.mean_diameter();
                if let Some(pi) = s
                    .membrane_penetration_number()
                    .unwrap_or_else(|e| fail("grading", e))
                {
                    println!("{kind:?}: membrane penetration number p d50 / (E t) = {pi:.2} (laboratory, Toyoura in 0.3 mm latex at 400 kPa: 0.19)");
                }
                let rate = cfg.inertia / (d * (spec.grain_density / sigma_c).sqrt());
                let mut mc = MonotonicConfig::drained(sigma_c, rate, cfg.strain);
                mc.progress = true;
                mc.records.interval = 1000;
                mc.quasi_static.max_inertia_number = cfg.inertia * 1.5;
                mc.vtk_at = vec![0.0, 0.5 * cfg.strain, cfg.strain];
                let comments = vec![format!(
                    "drained_compare {kind:?}: {n:?}, sigma_c {sigma_c} Pa, rate {rate} 1/s, {note}"
                )];
                let t = Instant::now();
                let r = tests
                    .run(name, &s, &TestPlan::Monotonic(mc), comments)
                    .unwrap_or_else(|e| fail(&format!("{kind:?}: test failed"), e));
                let e_volume = s.report.boundary_porosity / (1.0 - s.report.boundary_porosity);
                (
                    r,
                    [s.report.void_ratio, e_volume],
                    prepare_s,
                    t.elapsed().as_secs_f64(),
                )
            }
        };
        println!(
            "{kind:?}: sheared in {shear_s:.0} s ({} records, stop {:?})",
            r.records.len(),
            r.stop
        );
        let grains = r.records.first().map_or(0, |_| n_grains(&cfg, kind));
        timing.push(ColumnTiming::new(
            kind, grains, prepare_s, shear_s, resumed_at, &r,
        ));
        for w in &r.warnings {
            println!("{kind:?}: warning: {w}");
        }
        for (k, snap) in r.vtk.iter().enumerate() {
            let path = out.join(format!("{name}_{k}.vtk"));
            triaxial::vtk::write_file(&path, &snap.text).unwrap_or_else(|e| fail("vtk", e));
            if let Some(m) = &snap.membrane {
                let path = out.join(format!("{name}_membrane_{k}.vtk"));
                triaxial::vtk::write_file(&path, m).unwrap_or_else(|e| fail("vtk", e));
            }
        }
        rows.push((kind, e0, r, csv));
    }
    println!();
    println!(
        "{:<17} {:>6} {:>6} {:>6} {:>7} {:>10} {:>11} {:>11} {:>8} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "boundary",
        "e0",
        "e0 vol",
        "Z0",
        "A0",
        "q_peak kPa",
        "eps_a pk %",
        "s_rg pk kPa",
        "phi' deg",
        "eps_v end %",
        "fit end %",
        "hull end %",
        "de_sphere",
        "max I"
    );
    for (kind, [e0, e_volume], r, _) in &rows {
        let first = &r.records[0];
        let peak = r.peak().expect("records");
        let last = r.records.last().expect("records");
        // Peak friction angle against the confinement the grains carry (the membrane's
        // hoop included), so that a stiff membrane's extra confinement is not read as
        // strength.
        let phi = r
            .records
            .iter()
            .filter(|x| x.s_a + x.s_r_grains > 0.0)
            .map(|x| ((x.s_a - x.s_r_grains) / (x.s_a + x.s_r_grains)).asin())
            .fold(f64::NEG_INFINITY, f64::max)
            .to_degrees();
        println!(
            "{:<17} {:>6.3} {:>6.3} {:>6.2} {:>7.3} {:>10.1} {:>11.2} {:>11.1} {:>8.2} {:>10.2} {:>10.2} {:>10.2} {:>9.4} {:>9.1e}",
            format!("{kind:?}"),
            e0,
            e_volume,
            first.z,
            first.fabric_a,
            peak.q / 1e3,
            100.0 * peak.eps_a,
            peak.s_r_grains / 1e3,
            phi,
            100.0 * last.eps_v,
            100.0 * last.eps_v_fit,
            100.0 * last.eps_v_hull,
            last.void_ratio_sphere - first.void_ratio_sphere,
            r.max_inertia_number
        );
    }
    println!(
        "(e0: void ratio as set by porosity_measure = {:?}; s_rg pk: lateral stress on the grains at the peak, the cell pressure plus the membrane's hoop; phi': peak friction angle asin((s_a - s_rg)/(s_a + s_rg)); e0 vol: from the boundary volume, the membrane's Eq. 8 volume; eps_v end: from that volume, fit end: trace of the strain fit of the grain motion (Eq. 9-11; one linear field, so a barrelling sample's bulge is partly missed), hull end: from the convex hull of the grain centres (the skeleton's outline, which the membrane's sag into the surface voids does not move; the cell's in the periodic cell), all > 0 contracting; de_sphere: change of the void ratio in the 95 % sphere over the test, > 0 dilating)",
        cfg.porosity_measure
    );
    if cfg.boundaries.contains(&BoundaryKind::FlexibleMembrane) {
        println!(
            "(membrane: eps_v from the Eq. 8 membrane volume; q from the mean of the two platens)"
        );
    }
    println!();
    for t in &timing {
        println!("{t}");
    }
    println!();
    for (kind, _, _, csv) in &rows {
        println!(
            "{kind:?}: CSV written to {} (VTK snapshots at eps_a = 0, half, end beside it)",
            csv.display()
        );
    }
    let used = out.join("config.toml");
    match config::to_toml(&cfg) {
        Ok(t) => triaxial::vtk::write_file(&used, &t).unwrap_or_else(|e| fail("config", e)),
        Err(e) => fail("config", e),
    }
    println!("configuration used: {}", used.display());
    #[cfg(feature = "plots")]
    {
        let runs: Vec<(String, &[triaxial::Record])> = rows
            .iter()
            .map(|(k, _, r, _)| (format!("{k:?}"), r.records.as_slice()))
            .collect();
        let runs: Vec<(&str, &[triaxial::Record])> =
            runs.iter().map(|(l, r)| (l.as_str(), *r)).collect();
        match triaxial::plot::record_plots(&out, "drained_compare", &runs) {
            Ok(paths) => {
                for p in paths {
                    println!("plot written to {}", p.display());
                }
            }
            Err(e) => fail("plots", e),
        }
    }
    println!("total wall time {:.0} s", start.elapsed().as_secs_f64());
}
