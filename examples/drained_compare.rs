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
use triaxial::config::{self, fail, Cli, DrainedCompareConfig, TestRun};
use triaxial::TestResult;

const USAGE: &str = "drained_compare: drained triaxial compression in RigidBox, PeriodicCell and FlexibleMembrane (paper Section 3.2)";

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
    fn new(kind: BoundaryKind, grains: usize, t: &TestRun) -> Self {
        let r = &t.result;
        let (first, last) = (r.records.first(), r.records.last());
        let steps = match (first, last) {
            (Some(a), Some(b)) => b.step - a.step,
            _ => 0,
        };
        let time = match (first, last) {
            (Some(a), Some(b)) => b.time - a.time,
            _ => 0.0,
        };
        let timed_steps = match (t.resumed_at, last) {
            (Some(k), Some(b)) => b.step.saturating_sub(k),
            _ => steps,
        };
        Self {
            kind,
            grains,
            prepare_s: t.prepare_s,
            shear_s: t.shear_s,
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
    println!(
        "drained compression at {} kPa: {n:?}, Toyoura grading scaled to fill, e0 target {}, to eps_a = {} at I = {:e}",
        sigma_c / 1e3, cfg.e0, cfg.strain, cfg.inertia
    );
    let start = Instant::now();
    let runs = config::run_drained_compare(&cfg).unwrap_or_else(|e| fail(&e.what, e.error));
    let mut rows: Vec<(BoundaryKind, [f64; 2], TestResult, PathBuf)> = Vec::new();
    let mut timing: Vec<ColumnTiming> = Vec::new();
    for (&kind, t) in cfg.boundaries.iter().zip(&runs) {
        let grains = t.result.records.first().map_or(0, |_| n_grains(&cfg, kind));
        timing.push(ColumnTiming::new(kind, grains, t));
        rows.push((kind, t.e0, t.result.clone(), t.csv.clone()));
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
