//! Configurations of the root examples (serde, TOML files) and their one command-line
//! parser.
//!
//! Every example accepts `--config FILE.toml` (a file with any subset of the keys; the
//! rest keep their defaults) and `--KEY VALUE` for any key of its configuration, dashes or
//! underscores alike (`--cell-pressure 2e5`), dotted for nested tables
//! (`--membrane.edge-diameters 1.5`), comma separated for lists (`--fluid-moduli 8e8,2e9`);
//! a boolean key is a flag (`--paper-scale`). Options are applied after the file, in order.
//! The files shipped in `examples/configs/` equal the defaults (tested).
//!
//! Units: SI (Pa, m, s); strains and ratios dimensionless, compression positive.

use crate::error::{Result, TriaxialError};
use crate::membrane::MembraneSettings;
use crate::protocol::VolumeSource;
use crate::sample::{
    prepare_one_pass_reporting, FrictionTrial, PorosityMeasure, PreparedSample, SampleSpec,
    SpecimenShape, VoidRatioTarget,
};
use boundary_conditions::BoundaryKind;
use dem_core::ContactLawModel;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod runs;
pub use runs::{
    column_name, fluid_case_name, run_drained_compare, run_undrained_cyclic,
    run_undrained_monotonic, RunError, TestRun,
};

/// The largest inertia number an example accepts (`inertia`) \[-\]: the stability edge of
/// the strain rate measured at paper scale (docs/speed-accuracy.md, "Inertia number"): at
/// 1e-3 the rigid box's q_peak is 10 % above the paper's I = 1e-4 and the membrane sample
/// folded through itself at 11.9 % axial strain, so faster is not a quasi-static test.
pub const MAX_INERTIA_NUMBER: f64 = 1e-3;

/// The preparation settings every example exposes (`--preparation.max-steps 2000000`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PreparationSettings {
    /// Tolerance on the target void ratio \[-\] (default 0.01).
    pub e0_tolerance: f64,
    /// Step budget of each consolidation stage ([`SampleSpec::max_steps`], default
    /// 400 000). Low confining stresses need more: the compaction's dynamic stress
    /// (`rho v^2` of grains thrown by the closing faces) is a larger share of a small target.
    pub max_steps: u64,
    /// Relative tolerance on every boundary stress at the end of consolidation
    /// ([`SampleSpec::stress_tolerance`], default 0.01).
    pub stress_tolerance: f64,
    /// Bound on the unbalanced force ratio at the end of consolidation
    /// ([`SampleSpec::unbalanced_tolerance`], default 0.01).
    pub unbalanced_tolerance: f64,
}

impl Default for PreparationSettings {
    fn default() -> Self {
        Self {
            e0_tolerance: 0.01,
            max_steps: 400_000,
            stress_tolerance: 0.01,
            unbalanced_tolerance: 0.01,
        }
    }
}

impl PreparationSettings {
    /// Writes the budget and tolerances into `spec`.
    pub fn apply(&self, spec: &mut SampleSpec) {
        spec.max_steps = self.max_steps;
        spec.stress_tolerance = self.stress_tolerance;
        spec.unbalanced_tolerance = self.unbalanced_tolerance;
    }

    fn validate(&self) -> Result<()> {
        crate::error::check(
            "preparation.e0_tolerance",
            self.e0_tolerance,
            self.e0_tolerance > 0.0 && self.e0_tolerance < 0.5,
            "must be in (0, 0.5) [-]",
        )?;
        if self.max_steps < 1000 {
            return Err(TriaxialError::InvalidParameter {
                name: "preparation.max_steps",
                value: self.max_steps as f64,
                reason: "must be >= 1000 steps",
            });
        }
        Ok(())
    }
}

/// Grains of `drained_compare`'s default scene (100 x 100 x 150 mm, or the cylinder of the
/// same volume): about the most with which the three columns, the membrane's included, run
/// in under 10 minutes on 2 cores (docs/performance.md, "The default command with the
/// membrane"). About 7 mass-median grain diameters across the membrane sample (400 grains
/// gave 6.6; the paper's 7,500-grain sample has about 16): a wall layer and an interior,
/// too few to resolve a shear band. The paper's scale is `--paper-scale`.
pub const DRAINED_COMPARE_GRAINS: usize = 560;

/// `examples/drained_compare.rs`: the paper's Section 3.2 comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DrainedCompareConfig {
    /// Output folder (CSV, VTK, SVG, the configuration used).
    pub out: String,
    /// The paper's scale: 7,500 grains, 200 x 200 x 300 mm (default: [`DRAINED_COMPARE_GRAINS`]
    /// grains at half size, 100 x 100 x 150 mm).
    pub paper_scale: bool,
    /// Grain count (absent: [`DRAINED_COMPARE_GRAINS`], or 7,500 at paper scale).
    pub n: Option<usize>,
    /// Axial strain at the end \[-\] (default 0.05; the paper's curves go to larger
    /// strains, `--strain 0.2`).
    pub strain: f64,
    /// Inertia number that sets the strain rate \[-\] (default 1e-4, the paper's cap).
    pub inertia: f64,
    /// Target void ratio of the preparation \[-\] (default 0.668, the paper's dense sample).
    pub e0: f64,
    /// Cell pressure \[Pa\] (default 400 kPa).
    pub cell_pressure: f64,
    /// Contact law of the grains while shearing ([`crate::SampleSpec::shear_law`], default
    /// the paper's with Table 1's parameters): any [`ContactLawModel`], named by `model`
    /// in a `[shear_law]` table (`model = "linear_spring"` with `k_n`, `k_t`, `mu`, `mu_r`,
    /// `gamma_n`, `gamma_t`); the preparation lowers its friction as for the paper's.
    pub shear_law: ContactLawModel,
    /// Seed of the grading and the cloud (the same for every boundary).
    pub seed: u64,
    /// Boundaries to run, in order. Default all three, the paper's comparison: RigidBox,
    /// PeriodicCell, FlexibleMembrane. The membrane's column costs several times a wall
    /// column per step (grains of about 14 mm at 400 kPa wrap the soft latex around them,
    /// so each grain touches many membrane facets; figures in `docs/performance.md`).
    pub boundaries: Vec<BoundaryKind>,
    /// How `e0` is measured (default [`PorosityMeasure::MeasurementSphere`]: in the 95 %
    /// sphere at the specimen's centre for every boundary, so the three samples share an
    /// interior void ratio; at a few hundred grains a rigid box's volume counts a loose wall layer that
    /// raises its void ratio by about 0.1–0.15, out of reach of 0.668). `Paper` measures the
    /// box and the cell by their volume, as the paper does at 7,500 grains.
    pub porosity_measure: PorosityMeasure,
    /// Folder of prepared samples, shared by every example ([`prepare_or_reuse`]): a
    /// sample there that was prepared for this run's spec and target is loaded instead of
    /// prepared, otherwise the new preparation is saved there. Absent (default): nothing
    /// saved. At paper scale it saves the preparation (about 5 minutes for the rigid box
    /// since the one pass, 45 before) on every later run (`--samples out/samples`).
    pub samples: Option<String>,
    /// Membrane settings (FlexibleMembrane only).
    pub membrane: MembraneSettings,
    /// Preparation budget and tolerances.
    pub preparation: PreparationSettings,
    /// Write a checkpoint of the running test every this many minutes of wall time
    /// \[min\] (default 10; 0: none), beside its CSV as `<test>.checkpoint.json`
    /// ([`crate::checkpoint`]); removed when the test ends.
    pub checkpoint_minutes: f64,
    /// Continue a killed run from this checkpoint (`--resume out/.../NAME.checkpoint.json`):
    /// give the same options as the killed run. Its tests before the checkpoint's are read
    /// back from their CSV files, the checkpoint's test continues to the same bits, the
    /// rest run as usual.
    pub resume: Option<String>,
    /// Speed–accuracy preset ([`crate::Preset`]: `fast`, `paper`, `converged`), or absent
    /// (default): the paper's setting. It sets the defaults of its knobs (the inertia
    /// number or cyclic period and `time_step_safety`); keys given explicitly still win.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<crate::Preset>,
    /// Time-step safety factor while shearing ([`crate::MonotonicConfig::time_step_safety`]),
    /// in (0, [`crate::MAX_TEST_SAFETY_FACTOR`]], or absent (default): the sample's 0.8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Cundall local damping of the grains while shearing
    /// ([`crate::MonotonicConfig::local_damping`]) in \[0, 1), or absent (default): the
    /// sample's 0.7.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Verlet skin while shearing in smallest grain radii
    /// ([`crate::MonotonicConfig::skin_radii`]), finite and > 0, or absent (default): the
    /// sample's 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skin_radii: Option<f64>,
    /// Steps between records while shearing ([`crate::RecordConfig::interval`]), >= 1, or
    /// absent (default): 1,000. A cost knob: a drained test's records do not feed back
    /// into it, so the grains move the same at any interval (tested); a coarser interval
    /// reads the peak from fewer points (docs/speed-accuracy.md, "Record and strain-fit
    /// intervals").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_interval: Option<u64>,
    /// Steps between strain fits (Eq. 9–11, [`crate::RecordConfig::fit_interval`]), >= 1,
    /// or absent (default): 10. The fitted strain rate is integrated over the interval, so
    /// the fit's columns (`eps_a_fit`, `eps_v_fit`, the strain matrix) change with it; a
    /// drained test's grains do not (tested).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_interval: Option<u64>,
    /// Accept the nearest reachable void ratio when the target is out of the preparation's
    /// reach (default false: an error that gives the reachable range).
    pub nearest: bool,
    /// Axial strains of the VTK snapshots of the grains (and the membrane) \[-\], written
    /// as `<column>_<k>.vtk` in this order (absent, the default: 0, half of `strain` and
    /// `strain`). `paper_figures` asks for the paper's Fig. 6 strains, 0.05 %, 3 % and 10 %.
    pub vtk_at: Option<Vec<f64>>,
}

impl Default for DrainedCompareConfig {
    fn default() -> Self {
        Self {
            out: "out/drained_compare".into(),
            paper_scale: false,
            n: None,
            strain: 0.05,
            inertia: 1e-4,
            e0: 0.668,
            cell_pressure: 400e3,
            shear_law: ContactLawModel::default(),
            seed: 2024,
            boundaries: vec![
                BoundaryKind::RigidBox,
                BoundaryKind::PeriodicCell,
                BoundaryKind::FlexibleMembrane,
            ],
            porosity_measure: PorosityMeasure::MeasurementSphere,
            samples: None,
            membrane: MembraneSettings::default(),
            preparation: PreparationSettings::default(),
            checkpoint_minutes: 10.0,
            resume: None,
            nearest: false,
            preset: None,
            time_step_safety: None,
            local_damping: None,
            skin_radii: None,
            record_interval: None,
            fit_interval: None,
            vtk_at: None,
        }
    }
}

impl DrainedCompareConfig {
    /// The spec of one boundary's sample: Toyoura grading scaled to `n` grains, the box
    /// `W x W x 1.5 W` (W = 0.1 m, paper scale 0.2 m) for the rigid box and the periodic
    /// cell, and for the membrane the cylinder of the **same volume and height** (diameter
    /// `W sqrt(4/pi)`), so the scaled grading, and with the same seed the grains, are
    /// identical in the three.
    pub fn spec(&self, kind: BoundaryKind) -> SampleSpec {
        let (n, w) = if self.paper_scale {
            (self.n.unwrap_or(7500), 0.2)
        } else {
            (self.n.unwrap_or(DRAINED_COMPARE_GRAINS), 0.1)
        };
        let shape = match kind {
            BoundaryKind::FlexibleMembrane => SpecimenShape::Cylinder {
                diameter: w * (4.0 / std::f64::consts::PI).sqrt(),
                height: 1.5 * w,
            },
            _ => SpecimenShape::Box {
                width_x: w,
                width_y: w,
                height: 1.5 * w,
            },
        };
        let mut s = SampleSpec::new(kind, shape, n, self.cell_pressure);
        s.seed = self.seed;
        s.membrane = self.membrane;
        s.porosity_measure = self.porosity_measure;
        self.preparation.apply(&mut s);
        s.shear_law = self.shear_law;
        s
    }
}

/// `examples/undrained_monotonic.rs`: paper Section 4.1, Fig. 7–9.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UndrainedMonotonicConfig {
    /// Output folder.
    pub out: String,
    /// Boundary (default FlexibleMembrane, the paper's; PeriodicCell and RigidBox also run).
    pub boundary: BoundaryKind,
    /// The paper's scale: 7,500 grains, 200 x 300 mm.
    pub paper_scale: bool,
    /// Grain count (absent: 400, or 7,500 at paper scale).
    pub n: Option<usize>,
    /// Target void ratio \[-\] (default 0.79, the paper's loose sample).
    pub e0: f64,
    /// Rolling friction during compaction \[-\] (default 0.3; ASSUMPTION: the paper sets
    /// its loose sample with both friction coefficients but prints neither. Sliding
    /// friction alone, up to 1, does not reach the loose sample's void ratio; with 0.3 it
    /// does: docs/performance.md, "Figures moved from the API docs"). The preparation
    /// friction is searched in \[0.1, 1\] for `e0`.
    pub preparation_rolling_friction: f64,
    /// Cell pressure \[Pa\] (default 400 kPa).
    pub cell_pressure: f64,
    /// Contact law of the grains while shearing ([`crate::SampleSpec::shear_law`], default
    /// the paper's with Table 1's parameters): any [`ContactLawModel`], named by `model`
    /// in a `[shear_law]` table (`model = "linear_spring"` with `k_n`, `k_t`, `mu`, `mu_r`,
    /// `gamma_n`, `gamma_t`); the preparation lowers its friction as for the paper's.
    pub shear_law: ContactLawModel,
    /// Seed.
    pub seed: u64,
    /// Back pressure of the pore fluid \[Pa, gauge\] (default 300 kPa; ASSUMPTION: the paper
    /// gives none; without one a dilating sample would cavitate, which undrained-biot
    /// refuses).
    pub back_pressure: f64,
    /// Fluid bulk moduli K_f \[Pa\], one test each (default 8e8 and 2e9, the paper's).
    pub fluid_moduli: Vec<f64>,
    /// Volumetric strain that drives u (default the boundary's: membrane Eq. 8).
    pub volume_source: VolumeSource,
    /// Also run the constant-volume test (rigid box and periodic cell only; ignored on the
    /// membrane, which cannot hold a volume).
    pub constant_volume: bool,
    /// Also run a drained test on the same sample, first, named `drained` (default false):
    /// the paper's loose drained test (Fig. 4–5) on the loose sample of its undrained tests.
    pub drained: bool,
    /// Axial strain at the end \[-\] (default 0.05).
    pub strain: f64,
    /// Inertia number that sets the strain rate \[-\] (default 1e-4).
    pub inertia: f64,
    /// Lower the strain rate as `p'` falls so that `I` stays at `inertia`
    /// ([`crate::InertiaPolicy::LimitRate`]; default false: a constant rate, as in the
    /// laboratory, with the records above 1.5 `inertia` counted in the warnings). The test
    /// takes more steps the lower `p'` goes.
    pub limit_rate: bool,
    /// Folder of prepared samples, shared by every example ([`prepare_or_reuse`]): the
    /// sample is loaded from there when it was prepared for this run's spec and target,
    /// else prepared and saved there. Absent (default): nothing saved.
    pub samples: Option<String>,
    /// Membrane settings.
    pub membrane: MembraneSettings,
    /// Preparation budget and tolerances.
    pub preparation: PreparationSettings,
    /// Write a checkpoint of the running test every this many minutes of wall time
    /// \[min\] (default 10; 0: none), beside its CSV as `<test>.checkpoint.json`
    /// ([`crate::checkpoint`]); removed when the test ends.
    pub checkpoint_minutes: f64,
    /// Continue a killed run from this checkpoint (`--resume out/.../NAME.checkpoint.json`):
    /// give the same options as the killed run. Its tests before the checkpoint's are read
    /// back from their CSV files, the checkpoint's test continues to the same bits, the
    /// rest run as usual.
    pub resume: Option<String>,
    /// Speed–accuracy preset ([`crate::Preset`]: `fast`, `paper`, `converged`), or absent
    /// (default): the paper's setting. It sets the defaults of its knobs (the inertia
    /// number or cyclic period and `time_step_safety`); keys given explicitly still win.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<crate::Preset>,
    /// Time-step safety factor while shearing ([`crate::MonotonicConfig::time_step_safety`]),
    /// in (0, [`crate::MAX_TEST_SAFETY_FACTOR`]], or absent (default): the sample's 0.8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Cundall local damping of the grains while shearing
    /// ([`crate::MonotonicConfig::local_damping`]) in \[0, 1), or absent (default): the
    /// sample's 0.7.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Verlet skin while shearing in smallest grain radii
    /// ([`crate::MonotonicConfig::skin_radii`]), finite and > 0, or absent (default): the
    /// sample's 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skin_radii: Option<f64>,
    /// Steps between strain fits (Eq. 9–11, [`crate::RecordConfig::fit_interval`]), >= 1,
    /// or absent (default): 10. With `volume_source = "StrainFit"` it is the coupling
    /// interval of the test: the pore pressure is updated from the fitted volumetric strain
    /// at each fit, so every this many steps (with the boundary's volume, every step);
    /// measured in docs/speed-accuracy.md, "The undrained coupling interval".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_interval: Option<u64>,
    /// Accept the nearest reachable void ratio when the target is out of the preparation's
    /// reach (default false: an error that gives the reachable range).
    pub nearest: bool,
}

impl UndrainedMonotonicConfig {
    /// The sample spec of this run ([`undrained_spec`] with the preparation rolling
    /// friction and the preparation settings).
    pub fn spec(&self) -> SampleSpec {
        let mut spec = undrained_spec(
            self.boundary,
            self.paper_scale,
            self.n,
            self.e0,
            self.cell_pressure,
            self.seed,
            self.membrane,
        );
        spec.preparation_rolling_friction = self.preparation_rolling_friction;
        self.preparation.apply(&mut spec);
        spec.shear_law = self.shear_law;
        spec
    }
}

impl Default for UndrainedMonotonicConfig {
    fn default() -> Self {
        Self {
            out: "out/undrained_monotonic".into(),
            boundary: BoundaryKind::FlexibleMembrane,
            paper_scale: false,
            n: None,
            e0: 0.79,
            preparation_rolling_friction: 0.3,
            cell_pressure: 400e3,
            shear_law: ContactLawModel::default(),
            seed: 79,
            back_pressure: 300e3,
            fluid_moduli: vec![8e8, 2e9],
            volume_source: VolumeSource::Boundary,
            constant_volume: true,
            drained: false,
            strain: 0.05,
            inertia: 1e-4,
            limit_rate: false,
            samples: None,
            membrane: MembraneSettings::default(),
            preparation: PreparationSettings::default(),
            checkpoint_minutes: 10.0,
            resume: None,
            nearest: false,
            preset: None,
            time_step_safety: None,
            local_damping: None,
            skin_radii: None,
            fit_interval: None,
        }
    }
}

/// `examples/undrained_cyclic.rs`: paper Section 4.2, Fig. 10–11.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UndrainedCyclicConfig {
    /// Output folder.
    pub out: String,
    /// Boundary (default FlexibleMembrane).
    pub boundary: BoundaryKind,
    /// The paper's scale: 7,500 grains, 200 x 300 mm.
    pub paper_scale: bool,
    /// Grain count (absent: 400, or 7,500 at paper scale).
    pub n: Option<usize>,
    /// Target void ratio \[-\] (default 0.79).
    pub e0: f64,
    /// Rolling friction during compaction \[-\] (default 0.3; ASSUMPTION: the paper sets
    /// its loose sample with both friction coefficients but prints neither. Sliding
    /// friction alone, up to 1, does not reach the loose sample's void ratio; with 0.3 it
    /// does: docs/performance.md, "Figures moved from the API docs"). The preparation
    /// friction is searched in \[0.1, 1\] for `e0`.
    pub preparation_rolling_friction: f64,
    /// Cell pressure \[Pa\] (default 400 kPa).
    pub cell_pressure: f64,
    /// Contact law of the grains while shearing ([`crate::SampleSpec::shear_law`], default
    /// the paper's with Table 1's parameters): any [`ContactLawModel`], named by `model`
    /// in a `[shear_law]` table (`model = "linear_spring"` with `k_n`, `k_t`, `mu`, `mu_r`,
    /// `gamma_n`, `gamma_t`); the preparation lowers its friction as for the paper's.
    pub shear_law: ContactLawModel,
    /// Seed.
    pub seed: u64,
    /// Back pressure \[Pa, gauge\] (default 300 kPa, ASSUMPTION as in the monotonic test).
    pub back_pressure: f64,
    /// Fluid bulk moduli K_f \[Pa\] (default 8e8 and 2e9).
    pub fluid_moduli: Vec<f64>,
    /// Volumetric strain that drives u.
    pub volume_source: VolumeSource,
    /// Cyclic stress ratio q_cyc / (2 p'_0) \[-\] (default 0.2; ASSUMPTION: the paper does
    /// not print its CSR).
    pub csr: f64,
    /// Cycle count at which the test stops \[-\] (default 20).
    pub cycles: f64,
    /// Period of one cycle \[s\], simulated time (default 0.05 s).
    pub period: f64,
    /// Folder of prepared samples, shared by every example ([`prepare_or_reuse`]): the
    /// sample is loaded from there when it was prepared for this run's spec and target,
    /// else prepared and saved there. Absent (default): nothing saved.
    pub samples: Option<String>,
    /// Membrane settings.
    pub membrane: MembraneSettings,
    /// Preparation budget and tolerances.
    pub preparation: PreparationSettings,
    /// Write a checkpoint of the running test every this many minutes of wall time
    /// \[min\] (default 10; 0: none), beside its CSV as `<test>.checkpoint.json`
    /// ([`crate::checkpoint`]); removed when the test ends.
    pub checkpoint_minutes: f64,
    /// Continue a killed run from this checkpoint (`--resume out/.../NAME.checkpoint.json`):
    /// give the same options as the killed run. Its tests before the checkpoint's are read
    /// back from their CSV files, the checkpoint's test continues to the same bits, the
    /// rest run as usual.
    pub resume: Option<String>,
    /// Speed–accuracy preset ([`crate::Preset`]: `fast`, `paper`, `converged`), or absent
    /// (default): the paper's setting. It sets the defaults of its knobs (the inertia
    /// number or cyclic period and `time_step_safety`); keys given explicitly still win.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<crate::Preset>,
    /// Time-step safety factor while shearing ([`crate::MonotonicConfig::time_step_safety`]),
    /// in (0, [`crate::MAX_TEST_SAFETY_FACTOR`]], or absent (default): the sample's 0.8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Cundall local damping of the grains while shearing
    /// ([`crate::MonotonicConfig::local_damping`]) in \[0, 1), or absent (default): the
    /// sample's 0.7.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Verlet skin while shearing in smallest grain radii
    /// ([`crate::MonotonicConfig::skin_radii`]), finite and > 0, or absent (default): the
    /// sample's 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skin_radii: Option<f64>,
    /// Accept the nearest reachable void ratio when the target is out of the preparation's
    /// reach (default false: an error that gives the reachable range).
    pub nearest: bool,
}

impl UndrainedCyclicConfig {
    /// The sample spec of this run ([`undrained_spec`] with the preparation rolling
    /// friction and the preparation settings).
    pub fn spec(&self) -> SampleSpec {
        let mut spec = undrained_spec(
            self.boundary,
            self.paper_scale,
            self.n,
            self.e0,
            self.cell_pressure,
            self.seed,
            self.membrane,
        );
        spec.preparation_rolling_friction = self.preparation_rolling_friction;
        self.preparation.apply(&mut spec);
        spec.shear_law = self.shear_law;
        spec
    }
}

impl Default for UndrainedCyclicConfig {
    fn default() -> Self {
        Self {
            out: "out/undrained_cyclic".into(),
            boundary: BoundaryKind::FlexibleMembrane,
            paper_scale: false,
            n: None,
            e0: 0.79,
            preparation_rolling_friction: 0.3,
            cell_pressure: 400e3,
            shear_law: ContactLawModel::default(),
            seed: 79,
            back_pressure: 300e3,
            fluid_moduli: vec![8e8, 2e9],
            volume_source: VolumeSource::Boundary,
            csr: 0.2,
            cycles: 20.0,
            period: 0.05,
            samples: None,
            membrane: MembraneSettings::default(),
            preparation: PreparationSettings::default(),
            checkpoint_minutes: 10.0,
            resume: None,
            nearest: false,
            preset: None,
            time_step_safety: None,
            local_damping: None,
            skin_radii: None,
        }
    }
}

/// The sample spec of the undrained examples: the membrane cylinder `D x 1.5 D`
/// (D = 0.1 m, paper scale 0.2 m) or the box `D x D x 1.5 D`, Toyoura grading scaled to `n`
/// grains, the expected solid fraction of the target void ratio, the void ratio measured in
/// the 95 % sphere whatever the boundary.
pub fn undrained_spec(
    boundary: BoundaryKind,
    paper_scale: bool,
    n: Option<usize>,
    e0: f64,
    cell_pressure: f64,
    seed: u64,
    membrane: MembraneSettings,
) -> SampleSpec {
    let (n, d) = if paper_scale {
        (n.unwrap_or(7500), 0.2)
    } else {
        (n.unwrap_or(400), 0.1)
    };
    let shape = match boundary {
        BoundaryKind::FlexibleMembrane => SpecimenShape::Cylinder {
            diameter: d,
            height: 1.5 * d,
        },
        _ => SpecimenShape::Box {
            width_x: d,
            width_y: d,
            height: 1.5 * d,
        },
    };
    let mut s = SampleSpec::new(boundary, shape, n, cell_pressure);
    s.seed = seed;
    s.expected_solid_fraction = 1.0 / (1.0 + e0);
    s.membrane = membrane;
    // The same interior measure on every boundary (the paper's for the membrane), so a rigid
    // or periodic run is prepared to the membrane sample's void ratio.
    s.porosity_measure = PorosityMeasure::MeasurementSphere;
    s
}

/// The examples' preparation: the one-pass preparation
/// ([`prepare_one_pass`](crate::prepare_one_pass)) to `search`'s void ratio within its
/// tolerance ([`VoidRatioTarget::one_pass`]: the friction steered down from `mu_high`, the
/// compaction of the cloud, to at most `mu_low`). A target out of that friction range's reach gives
/// the closest sample (the void ratio of `mu_high`, or of `mu_low`), said in the note.
/// Returns the sample and a one-line note of what was reached (printed and written into
/// the CSV headers).
///
/// Until issue 15 this ran [`prepare_to_void_ratio`](crate::prepare_to_void_ratio), a
/// regula falsi whose every trial was a full preparation from the cloud (17–46 minutes at
/// paper scale; `docs/performance.md`, "Preparation in one pass"). That search is still
/// there for callers who want each trial from the cloud.
///
/// With `progress`, each friction level is printed on stderr as it ends (friction, void
/// ratio, wall time).
///
/// Errors: those of [`prepare_one_pass`](crate::prepare_one_pass)
/// ([`TriaxialError::InvalidParameter`] for a bad target, tolerance or bracket,
/// [`TriaxialError::PreparationBudget`] when the steps or levels ran out); without
/// `nearest`, [`TriaxialError::VoidRatioUnreachable`] when the target lies outside every
/// void ratio the pass reached and [`TriaxialError::VoidRatioNotReached`] when it lies
/// between them but the closest sample is not within the tolerance.
pub fn prepare_closest(
    spec: &SampleSpec,
    search: &VoidRatioTarget,
    progress: bool,
    nearest: bool,
) -> Result<(PreparedSample, String)> {
    let (s, note, outcome) = one_pass_closest(spec, search, progress)?;
    if !outcome.converged && !nearest {
        return Err(unreachable(search, &outcome));
    }
    Ok((s, note))
}

/// [`prepare_closest`] with `nearest`, also returning the search.
fn one_pass_closest(
    spec: &SampleSpec,
    search: &VoidRatioTarget,
    progress: bool,
) -> Result<(PreparedSample, String, crate::VoidRatioSearch)> {
    let VoidRatioTarget {
        void_ratio: target,
        tolerance,
        mu_low,
        mu_high,
        ..
    } = *search;
    let start = std::time::Instant::now();
    let mut k = 0;
    let on_level = |t: &FrictionTrial| {
        k += 1;
        if progress {
            eprintln!(
                "  preparation level {k}: prep friction {:.3} -> e0 {:.3} (target {target}), {:.0} s elapsed",
                t.friction,
                t.void_ratio,
                start.elapsed().as_secs_f64()
            );
        }
    };
    let (s, outcome) = prepare_one_pass_reporting(spec, &search.one_pass(), on_level)?;
    let note = format!(
        "e0 {:.3} (target {target}, prep friction {:.3}, one pass: {} friction levels{})",
        outcome.reached,
        outcome.friction,
        outcome.trials.len(),
        if outcome.converged {
            String::new()
        } else if let TriaxialError::VoidRatioNotReached { e_low, e_high, .. } =
            unreachable(search, &outcome)
        {
            format!(", not within {tolerance}: the void ratios on the way spanned {e_low:.3}-{e_high:.3}")
        } else {
            format!(
                ", not within {tolerance}: outside the reach of prep friction {mu_low}-{mu_high}"
            )
        }
    );
    Ok((s, note, outcome))
}

/// The error of a target the one pass did not reach: out of the friction's reach when it
/// lies outside every void ratio the pass reached, else not reached.
fn unreachable(target: &VoidRatioTarget, search: &crate::VoidRatioSearch) -> TriaxialError {
    let e = search.trials.iter().map(|t| t.void_ratio);
    let e_low = e.clone().fold(search.reached, f64::min);
    let e_high = e.fold(search.reached, f64::max);
    if (e_low..=e_high).contains(&target.void_ratio) {
        TriaxialError::VoidRatioNotReached {
            target: target.void_ratio,
            reached: search.reached,
            tolerance: target.tolerance,
            e_low,
            e_high,
        }
    } else {
        TriaxialError::VoidRatioUnreachable {
            target: target.void_ratio,
            e_low,
            e_high,
            mu_low: target.mu_low,
            mu_high: target.mu_high,
        }
    }
}

/// A sample saved by [`prepare_or_reuse`]: the spec and search it was asked for (before the
/// search chose the preparation friction), the note of what was reached, the sample.
#[derive(Serialize, Deserialize)]
struct SavedSample {
    /// How it was prepared ([`PREPARATION_METHOD`]; absent in files written before).
    #[serde(default)]
    method: String,
    spec: SampleSpec,
    search: [f64; 4],
    max_trials: usize,
    note: String,
    /// Whether the target was met within the tolerance (absent in files written before:
    /// read from the note).
    #[serde(default)]
    converged: Option<bool>,
    /// The one pass's levels and outcome (absent in files written before).
    #[serde(default)]
    outcome: Option<crate::VoidRatioSearch>,
    sample: PreparedSample,
}

/// The preparation method of [`prepare_closest`], part of a saved sample's key: a sample
/// saved by the regula-falsi search of earlier versions has another key and is not loaded.
const PREPARATION_METHOD: &str = "one_pass";

/// FNV-1a, 64 bits: a file-name key that stays the same across Rust versions and machines
/// (std's hasher does not promise that).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The sample in a file written by [`prepare_or_reuse`] (a `--samples` folder's
/// `<boundary>_<key>.json`), checked ([`PreparedSample::validate`]), for analysing a
/// prepared sample outside a test (its grains, contacts and boundary). The spec and search
/// the file was made for are not compared with anything: [`prepare_or_reuse`] does that
/// before it reuses a file.
///
/// Errors: [`TriaxialError::Io`] for a file that cannot be read, [`TriaxialError::Parse`]
/// (naming the file) for one that is not a saved sample, the errors of
/// [`PreparedSample::validate`].
pub fn load_saved_sample(file: &Path) -> Result<PreparedSample> {
    let saved = read_saved_sample(file)?;
    saved.sample.validate()?;
    Ok(saved.sample)
}

/// The whole saved file of [`prepare_or_reuse`], not yet checked. Errors:
/// [`TriaxialError::Io`], [`TriaxialError::Parse`] naming the file.
fn read_saved_sample(file: &Path) -> Result<SavedSample> {
    let text = std::fs::read_to_string(file).map_err(|e| crate::error::io_err(file, e))?;
    serde_json::from_str(&text).map_err(|e| TriaxialError::Parse {
        line: e.line(),
        reason: format!("{}: not a saved sample ({e})", file.display()),
    })
}

/// [`prepare_closest`] with a folder of prepared samples, so that one preparation serves
/// every later run that asks for it. The key also holds the preparation method, so a
/// sample of the earlier regula-falsi search is prepared again, not loaded. The sample of
/// `spec` and `target` (every field) lives in `dir` as
/// `<boundary>_<key>.json`, the key a hash of the spec and the search; the file also holds
/// them, and they are compared in full before it is used. Found: loaded instead of
/// prepared, and a test on it gives the same bits as on the fresh preparation. Not found:
/// prepared and saved there. `None`: [`prepare_closest`] alone. The note says which
/// happened and names the file.
///
/// Errors: those of [`prepare_closest`]; [`TriaxialError::Io`] / [`TriaxialError::Parse`]
/// for a folder that cannot be written, or a file of that name that is not the saved
/// sample of this spec (it is left as it is: remove it or name another folder).
#[allow(clippy::too_many_arguments)]
pub fn prepare_or_reuse(
    spec: &SampleSpec,
    target: &VoidRatioTarget,
    progress: bool,
    nearest: bool,
    dir: Option<&Path>,
) -> Result<(PreparedSample, String)> {
    let Some(dir) = dir else {
        return prepare_closest(spec, target, progress, nearest);
    };
    let VoidRatioTarget {
        mu_low,
        mu_high,
        max_trials,
        ..
    } = *target;
    // The file key keeps the layout of the files written before the struct existed.
    let search = [target.void_ratio, target.tolerance, mu_low, mu_high];
    let parse = |reason: String| TriaxialError::Parse { line: 0, reason };
    let key = serde_json::to_string(&(PREPARATION_METHOD, spec, search, max_trials))
        .map_err(|e| parse(e.to_string()))?;
    let boundary = match spec.boundary {
        BoundaryKind::RigidBox => "rigid_box",
        BoundaryKind::PeriodicCell => "periodic_cell",
        BoundaryKind::FlexibleMembrane => "flexible_membrane",
    };
    let file = dir.join(format!("{boundary}_{:016x}.json", fnv1a(key.as_bytes())));
    if progress {
        let what = if file.exists() {
            "loading it"
        } else {
            "not there yet: preparing, then saving it"
        };
        eprintln!("  prepared sample {}: {what}", file.display());
    }
    if file.exists() {
        let saved = read_saved_sample(&file)?;
        if saved.method != PREPARATION_METHOD
            || saved.spec != *spec
            || saved.search != search
            || saved.max_trials != max_trials
        {
            return Err(parse(format!(
                "{}: holds the sample of another spec or search (a hash collision); remove it",
                file.display()
            )));
        }
        let converged = saved
            .converged
            .unwrap_or_else(|| !saved.note.contains(", not within "));
        if !converged && !nearest {
            return Err(match &saved.outcome {
                Some(outcome) => unreachable(target, outcome),
                None => TriaxialError::VoidRatioUnreachable {
                    target: target.void_ratio,
                    e_low: saved.sample.report.void_ratio,
                    e_high: saved.sample.report.void_ratio,
                    mu_low,
                    mu_high,
                },
            });
        }
        saved.sample.validate()?;
        let note = format!("{}; loaded from {}", saved.note, file.display());
        return Ok((saved.sample, note));
    }
    // Prepared with `nearest`, so that a sample out of reach is saved (and, without
    // `nearest`, reported as unreachable now and on the next run without preparing again).
    let (sample, note, outcome) = one_pass_closest(spec, target, progress)?;
    let converged = outcome.converged;
    let saved = SavedSample {
        method: PREPARATION_METHOD.to_string(),
        spec: spec.clone(),
        search,
        max_trials,
        note,
        converged: Some(converged),
        outcome: Some(outcome),
        sample,
    };
    let text = serde_json::to_string(&saved).map_err(|e| parse(e.to_string()))?;
    crate::files::write_atomic(&file, text.as_bytes())?;
    if !converged && !nearest {
        let outcome = saved.outcome.as_ref().expect("set above");
        return Err(unreachable(target, outcome));
    }
    let note = format!("{}; saved to {}", saved.note, file.display());
    Ok((saved.sample, note))
}

/// The undrained examples' preparation: [`prepare_or_reuse`] of `spec` to `e0` within
/// `tolerance`, preparation friction searched in \[0.1, 1\] (6 trials), every level
/// printed on stderr; then prints what was reached and, on the membrane, the membrane
/// penetration number. Returns the sample and the note of its preparation.
///
/// Errors: those of [`prepare_or_reuse`] and [`PreparedSample::membrane_penetration_number`].
pub fn prepare_undrained_sample(
    spec: &SampleSpec,
    e0: f64,
    tolerance: f64,
    nearest: bool,
    samples: Option<&str>,
) -> Result<(PreparedSample, String)> {
    let search = VoidRatioTarget::new(e0, tolerance, 0.1, 1.0, 6);
    let (s, note) = prepare_or_reuse(spec, &search, true, nearest, samples.map(Path::new))?;
    println!(
        "{:?}: prepared {} grains: {note}",
        spec.boundary, s.report.n_particles
    );
    if let Some(pi) = s.membrane_penetration_number()? {
        println!("membrane penetration number p d50 / (E t) = {pi:.2} (laboratory, Toyoura in 0.3 mm latex at 400 kPa: 0.19)");
        if let Some(w) = crate::membrane::penetration_warning(pi) {
            println!("{w}");
        }
        if let Some(w) = crate::membrane::damping_warning(&spec.membrane.inertia) {
            println!("{w}");
        }
    }
    Ok((s, note))
}

/// What [`from_args`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Cli<C> {
    /// Run with this configuration.
    Run(C),
    /// `--help` was given: print this text (usage and the defaults as TOML) and exit.
    Help(String),
}

/// Reads a configuration from a TOML file: keys absent from the file keep their defaults,
/// unknown keys are errors. Errors: [`TriaxialError::Io`], [`TriaxialError::Parse`] (with
/// the TOML error, which names the key and line).
pub fn load<C: DeserializeOwned>(path: &Path) -> Result<C> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::error::io_err(path, e))?;
    parse(&text)
}

/// Parses TOML text (see [`load`]).
pub fn parse<C: DeserializeOwned>(text: &str) -> Result<C> {
    toml::from_str(text).map_err(|e| TriaxialError::Parse {
        line: 0,
        reason: e.to_string(),
    })
}

/// The configuration as TOML text (what the examples write beside their output).
pub fn to_toml<C: Serialize>(cfg: &C) -> Result<String> {
    toml::to_string(cfg).map_err(|e| TriaxialError::Parse {
        line: 0,
        reason: e.to_string(),
    })
}

/// The command-line parser of every example (module docs). `args` without the program
/// name; `usage` is the first part of the help text.
///
/// Errors: [`TriaxialError::Cli`] naming the option for an unknown key, a missing or
/// unparsable value; errors of [`load`] for the `--config` file.
pub fn from_args<
    C: Serialize + DeserializeOwned + Default + ExampleConfig + crate::PresetTarget,
>(
    args: &[String],
    usage: &str,
) -> Result<Cli<C>> {
    let cli = |option: &str, reason: String| TriaxialError::Cli {
        option: option.to_string(),
        reason,
    };
    if args.iter().any(|a| a == "-h" || a == "--help") {
        let defaults = to_toml(&C::default())?;
        return Ok(Cli::Help(format!(
            "{usage}\n\noptions: --config FILE.toml, then --KEY VALUE for any key below \
             or --KEY=VALUE (dashes or underscores; dotted for tables; lists comma separated; \
             booleans are flags, `--flag false` switches one off; several --config files apply in order); \
             --preset fast|paper|converged sets the speed-accuracy knobs' defaults (inertia, \
             or the cyclic period, and time_step_safety), which keys given explicitly override\n\n\
             defaults:\n{defaults}"
        )));
    }
    // Split `--key=value` into two arguments.
    let args: Vec<String> = args
        .iter()
        .flat_map(|a| match (a.starts_with("--"), a.split_once('=')) {
            (true, Some((k, v))) => vec![k.to_string(), v.to_string()],
            _ => vec![a.clone()],
        })
        .collect();
    let table = |c: &C| toml::Value::try_from(c).map_err(|e| cli("(defaults)", e.to_string()));
    let mut layered = layer_options::<C>(table(&C::default())?, &args)?;
    // A preset sets the defaults under the files and options: apply it to the defaults
    // and lay the same files and options over them again.
    if let Some(p) = layered.get("preset").cloned() {
        let preset: crate::Preset = p
            .try_into()
            .map_err(|e: toml::de::Error| cli("--preset", e.to_string()))?;
        let mut base = C::default();
        preset.apply(&mut base);
        layered = layer_options::<C>(table(&base)?, &args)?;
    }
    let cfg: C = layered
        .try_into()
        .map_err(|e: toml::de::Error| cli("(options)", e.to_string()))?;
    cfg.validate()?;
    Ok(Cli::Run(cfg))
}

/// `--config` files and `--KEY VALUE` options laid over `table`, in order.
fn layer_options<C: DeserializeOwned>(
    mut table: toml::Value,
    args: &[String],
) -> Result<toml::Value> {
    let cli = |option: &str, reason: String| TriaxialError::Cli {
        option: option.to_string(),
        reason,
    };
    let mut k = 0;
    while k < args.len() {
        let opt = &args[k];
        k += 1;
        if opt == "--config" {
            // Files apply in order, each over what came before it.
            let file = args
                .get(k)
                .ok_or_else(|| cli("--config", "needs a file name".into()))?;
            k += 1;
            let text = std::fs::read_to_string(file)
                .map_err(|e| crate::error::io_err(Path::new(file), e))?;
            let over: toml::Value = toml::from_str(&text).map_err(|e| TriaxialError::Parse {
                line: 0,
                reason: format!("{file}: {e}"),
            })?;
            merge(&mut table, over);
            // Check the file's keys and types now, so the error names the file.
            let _: C = table
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| cli("--config", format!("{file}: {e}")))?;
            continue;
        }
        let Some(key) = opt.strip_prefix("--") else {
            return Err(cli(opt, "expected --KEY (see --help)".into()));
        };
        let path: Vec<String> = key.split('.').map(|p| p.replace('-', "_")).collect();
        let current = lookup(&table, &path);
        let value = match current {
            Some(toml::Value::Boolean(_)) => match args.get(k).map(|v| v.as_str()) {
                // A flag, or a flag with an explicit value (`--paper-scale false`).
                Some("true") => {
                    k += 1;
                    toml::Value::Boolean(true)
                }
                Some("false") => {
                    k += 1;
                    toml::Value::Boolean(false)
                }
                _ => toml::Value::Boolean(true),
            },
            _ => {
                let text = args
                    .get(k)
                    .ok_or_else(|| cli(opt, "needs a value".into()))?;
                k += 1;
                typed(current, text).map_err(|r| cli(opt, r))?
            }
        };
        set(&mut table, &path, value).map_err(|r| cli(opt, r))?;
    }
    Ok(table)
}

/// `over`'s keys written into `base`, tables merged key by key.
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(bv) if bv.is_table() && v.is_table() => merge(bv, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

fn lookup<'a>(v: &'a toml::Value, path: &[String]) -> Option<&'a toml::Value> {
    path.iter().try_fold(v, |v, p| v.get(p.as_str()))
}

fn set(
    v: &mut toml::Value,
    path: &[String],
    value: toml::Value,
) -> std::result::Result<(), String> {
    let (last, dirs) = path.split_last().ok_or("empty key")?;
    let mut t = v;
    for d in dirs {
        t = t
            .get_mut(d.as_str())
            .ok_or_else(|| format!("no table {d}"))?;
    }
    t.as_table_mut()
        .ok_or_else(|| format!("{} is not a table", dirs.join(".")))?
        .insert(last.clone(), value);
    Ok(())
}

/// The text as the type of the key's current value (absent: a list when the text has a
/// comma, as optional lists like `vtk_at` are absent by default; else integer, float, bool
/// or string, the first that parses).
fn typed(current: Option<&toml::Value>, text: &str) -> std::result::Result<toml::Value, String> {
    use toml::Value as V;
    let float = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map(V::Float)
            .map_err(|e| format!("{s:?}: {e}"))
    };
    Ok(match current {
        Some(V::Integer(_)) => V::Integer(
            text.trim()
                .parse::<i64>()
                .map_err(|e| format!("{text:?}: {e}"))?,
        ),
        Some(V::Float(_)) => float(text)?,
        Some(V::String(_)) => V::String(text.to_string()),
        Some(V::Array(a)) => {
            let elem = a.first();
            V::Array(
                text.split(',')
                    .map(|s| typed(elem, s.trim()))
                    .collect::<std::result::Result<_, _>>()?,
            )
        }
        Some(other) => {
            return Err(format!(
                "cannot set a {} from the command line",
                other.type_str()
            ))
        }
        None if text.contains(',') => V::Array(
            text.split(',')
                .map(|s| typed(None, s.trim()))
                .collect::<std::result::Result<_, _>>()?,
        ),
        None => {
            if let Ok(i) = text.parse::<i64>() {
                V::Integer(i)
            } else if let Ok(x) = text.parse::<f64>() {
                V::Float(x)
            } else if let Ok(b) = text.parse::<bool>() {
                V::Boolean(b)
            } else {
                V::String(text.to_string())
            }
        }
    })
}

/// The preset impl of a monotonic example's configuration: `preset`, `inertia` and
/// `time_step_safety` set from the preset.
macro_rules! monotonic_preset_target {
    ($config:ty) => {
        impl crate::PresetTarget for $config {
            /// Sets `preset`, `inertia` and `time_step_safety`.
            fn apply_preset(&mut self, preset: crate::Preset) {
                let v = preset.values();
                self.preset = Some(preset);
                self.inertia = v.inertia;
                self.time_step_safety = Some(v.time_step_safety);
            }
        }
    };
}
monotonic_preset_target!(DrainedCompareConfig);
monotonic_preset_target!(UndrainedMonotonicConfig);

impl crate::PresetTarget for UndrainedCyclicConfig {
    /// Sets `preset`, `period` ([`crate::Preset::cyclic_period`]) and `time_step_safety`.
    fn apply_preset(&mut self, preset: crate::Preset) {
        self.preset = Some(preset);
        self.period = preset.cyclic_period();
        self.time_step_safety = Some(preset.values().time_step_safety);
    }
}

/// A configuration an example can check whole before any work ([`from_args`] calls it):
/// every number in its range, every folder writable, the size within the machine's memory.
pub trait ExampleConfig {
    /// Checks everything a run of this configuration will use.
    ///
    /// Errors: [`TriaxialError::InvalidParameter`] naming the key and its range,
    /// [`TriaxialError::Io`] naming a folder that cannot be written.
    fn validate(&self) -> Result<()>;
}

fn positive(name: &'static str, v: f64, reason: &'static str) -> Result<()> {
    crate::error::check(name, v, v > 0.0, reason).map(|_| ())
}

/// The keys every example shares: the output folder (non-empty, writable), the strain,
/// inertia number, target void ratio and cell pressure, the checkpoint interval and the
/// sample folder (writable).
fn validate_common(
    out: &str,
    strain: Option<f64>,
    inertia: Option<f64>,
    e0: f64,
    cell_pressure: f64,
    checkpoint_minutes: f64,
    samples: Option<&str>,
    time_step_safety: Option<f64>,
    local_damping: Option<f64>,
    skin_radii: Option<f64>,
) -> Result<()> {
    if let Some(f) = time_step_safety {
        crate::protocol::check_time_step_safety(f)?;
    }
    if let Some(r) = skin_radii {
        crate::protocol::check_skin_radii(r)?;
    }
    if let Some(a) = local_damping {
        crate::error::check(
            "local_damping",
            a,
            (0.0..1.0).contains(&a),
            "must be in [0, 1) [-] (0.7: PFC's quasi-static default)",
        )?;
    }
    if out.trim().is_empty() {
        return Err(TriaxialError::Cli {
            option: "--out".into(),
            reason: "is empty: name the output folder (e.g. --out out/run1)".into(),
        });
    }
    if let Some(e) = strain {
        crate::error::check("strain", e, e > 0.0 && e < 1.0, "must be in (0, 1) [-]")?;
    }
    if let Some(i) = inertia {
        crate::error::check(
            "inertia",
            i,
            i > 0.0 && i <= MAX_INERTIA_NUMBER,
            "must be in (0, 1e-3] [-] (1e-4: the paper's quasi-static cap; at 1e-3 the rigid box's q_peak is already 10 % above it and the paper-scale membrane folded through itself: docs/speed-accuracy.md)",
        )?;
    }
    crate::error::check("e0", e0, e0 > 0.0 && e0 < 10.0, "must be in (0, 10) [-]")?;
    positive("cell_pressure", cell_pressure, "must be > 0 [Pa]")?;
    crate::error::check(
        "checkpoint_minutes",
        checkpoint_minutes,
        checkpoint_minutes >= 0.0,
        "must be >= 0 [min] (0: no checkpoints)",
    )?;
    crate::check_writable_dir(Path::new(out))?;
    if let Some(dir) = samples {
        if dir.trim().is_empty() {
            return Err(TriaxialError::Cli {
                option: "--samples".into(),
                reason: "is empty: name the folder of prepared samples".into(),
            });
        }
        crate::check_writable_dir(Path::new(dir))?;
    }
    Ok(())
}

/// The memory the machine has free \[bytes\] (Linux `MemAvailable`), `None` elsewhere.
fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The spec checked, and its [`SampleSpec::memory_estimate`] against the machine's free
/// memory.
fn validate_spec(spec: &SampleSpec) -> Result<()> {
    // Memory first: the spec's own checks draw its radii.
    let need = spec.memory_estimate()?;
    if let Some(free) = available_memory() {
        if need > 0.8 * free {
            return Err(TriaxialError::InvalidParameter {
                name: "n / membrane.edge_diameters / membrane.row_diameters",
                value: need,
                reason: "the sample would need about this many bytes, more than 80 % of the memory free on this machine: fewer grains or a coarser membrane mesh",
            });
        }
    }
    spec.validate()
}

/// A step interval key (`record_interval`, `fit_interval`): absent, or at least one step.
fn validate_interval(name: &'static str, interval: Option<u64>) -> Result<()> {
    match interval {
        Some(k) => crate::error::check(name, k as f64, k >= 1, "must be >= 1 step").map(drop),
        None => Ok(()),
    }
}

fn validate_fluid_moduli(moduli: &[f64], back_pressure: f64) -> Result<()> {
    if moduli.is_empty() {
        return Err(TriaxialError::Cli {
            option: "--fluid-moduli".into(),
            reason: "is empty: give at least one K_f [Pa], e.g. 8e8,2e9".into(),
        });
    }
    for &k in moduli {
        crate::error::check(
            "fluid_moduli",
            k,
            k > 0.0,
            "each K_f must be > 0 [Pa] (K_f = 0 would be the drained test: run drained_compare)",
        )?;
    }
    crate::error::check(
        "back_pressure",
        back_pressure,
        back_pressure >= 0.0,
        "must be >= 0 [Pa, gauge]",
    )
    .map(|_| ())
}

impl ExampleConfig for DrainedCompareConfig {
    fn validate(&self) -> Result<()> {
        validate_common(
            &self.out,
            Some(self.strain),
            Some(self.inertia),
            self.e0,
            self.cell_pressure,
            self.checkpoint_minutes,
            self.samples.as_deref(),
            self.time_step_safety,
            self.local_damping,
            self.skin_radii,
        )?;
        if self.boundaries.is_empty() {
            return Err(TriaxialError::Cli {
                option: "--boundaries".into(),
                reason: "is empty: name at least one of RigidBox, PeriodicCell, FlexibleMembrane"
                    .into(),
            });
        }
        self.preparation.validate()?;
        for (name, interval) in [
            ("record_interval", self.record_interval),
            ("fit_interval", self.fit_interval),
        ] {
            validate_interval(name, interval)?;
        }
        for &eps in self.vtk_at.iter().flatten() {
            crate::error::check(
                "vtk_at",
                eps,
                (0.0..=self.strain).contains(&eps),
                "every snapshot strain must be in [0, strain] [-]",
            )?;
        }
        for &kind in &self.boundaries {
            validate_spec(&self.spec(kind))?;
        }
        Ok(())
    }
}

impl ExampleConfig for UndrainedMonotonicConfig {
    fn validate(&self) -> Result<()> {
        validate_common(
            &self.out,
            Some(self.strain),
            Some(self.inertia),
            self.e0,
            self.cell_pressure,
            self.checkpoint_minutes,
            self.samples.as_deref(),
            self.time_step_safety,
            self.local_damping,
            self.skin_radii,
        )?;
        validate_fluid_moduli(&self.fluid_moduli, self.back_pressure)?;
        validate_interval("fit_interval", self.fit_interval)?;
        self.preparation.validate()?;
        validate_spec(&self.spec())
    }
}

impl ExampleConfig for UndrainedCyclicConfig {
    fn validate(&self) -> Result<()> {
        validate_common(
            &self.out,
            None,
            None,
            self.e0,
            self.cell_pressure,
            self.checkpoint_minutes,
            self.samples.as_deref(),
            self.time_step_safety,
            self.local_damping,
            self.skin_radii,
        )?;
        validate_fluid_moduli(&self.fluid_moduli, self.back_pressure)?;
        positive("csr", self.csr, "must be > 0 [-]")?;
        positive("cycles", self.cycles, "must be > 0 [-]")?;
        positive("period", self.period, "must be > 0 [s]")?;
        self.preparation.validate()?;
        validate_spec(&self.spec())
    }
}

/// Where one test of an example stands in a run that may resume a killed one.
pub enum TestStatus {
    /// Finished before the checkpoint's test: its records, read back from its CSV.
    Done(Vec<crate::Record>),
    /// The checkpoint's test: continue it with [`ExampleTests::resume`].
    Resume,
    /// Not run yet: run it with [`ExampleTests::run`].
    Fresh,
}

/// The tests of one example run, in order, each writing `<out>/<name>.csv` as it goes and a
/// checkpoint `<out>/<name>.checkpoint.json` every `checkpoint_minutes`; with `resume`, the
/// tests before the checkpoint's are read back, the checkpoint's continues.
pub struct ExampleTests {
    out: std::path::PathBuf,
    names: Vec<String>,
    checkpoint_minutes: f64,
    resume: Option<crate::checkpoint::Checkpoint>,
    resume_at: usize,
}

impl ExampleTests {
    /// The tests `names` (in the order the example runs them) writing into `out`; `resume`:
    /// the checkpoint to continue (loaded and checked now, so a bad file fails before any
    /// work).
    ///
    /// Errors: [`TriaxialError::Io`] for an output folder that cannot be written; those of
    /// [`crate::checkpoint::Checkpoint::load`]; [`TriaxialError::Checkpoint`] when the
    /// checkpoint belongs to none of `names` (another example or other options).
    pub fn new(
        out: &Path,
        names: Vec<String>,
        checkpoint_minutes: f64,
        resume: Option<&str>,
    ) -> Result<Self> {
        crate::check_writable_dir(out)?;
        let (resume, resume_at) = match resume {
            None => (None, 0),
            Some(file) => {
                let cp = crate::checkpoint::Checkpoint::load(Path::new(file))?;
                let at = names.iter().position(|n| n == cp.label()).ok_or_else(|| {
                    TriaxialError::Checkpoint {
                        path: file.to_string(),
                        reason: format!(
                            "its test `{}` is none of this run's tests {names:?}: resume with the options of the run that wrote it",
                            cp.label()
                        ),
                    }
                })?;
                (Some(cp), at)
            }
        };
        Ok(Self {
            out: out.to_path_buf(),
            names,
            checkpoint_minutes,
            resume,
            resume_at,
        })
    }

    /// The CSV file of test `name`.
    pub fn csv(&self, name: &str) -> std::path::PathBuf {
        self.out.join(format!("{name}.csv"))
    }

    /// Where test `name` stands. Errors: [`TriaxialError::Io`] / [`TriaxialError::Parse`]
    /// for the CSV of a test that should have finished before the checkpoint and cannot be
    /// read, or was not finished (no `stop:` line).
    pub fn status(&self, name: &str) -> Result<TestStatus> {
        let Some(cp) = &self.resume else {
            return Ok(TestStatus::Fresh);
        };
        let k = self
            .names
            .iter()
            .position(|n| n == name)
            .unwrap_or(usize::MAX);
        if name == cp.label() {
            return Ok(TestStatus::Resume);
        }
        if k < self.resume_at {
            let path = self.csv(name);
            let text =
                std::fs::read_to_string(&path).map_err(|e| crate::error::io_err(&path, e))?;
            if !text.lines().any(|l| l.starts_with("# stop: ")) {
                return Err(TriaxialError::Parse {
                    line: 0,
                    reason: format!(
                        "{}: this test did not finish before the checkpoint's: run again without --resume",
                        path.display()
                    ),
                });
            }
            return crate::read_csv(&text).map(TestStatus::Done);
        }
        Ok(TestStatus::Fresh)
    }

    fn options(&self, name: &str, comments: Vec<String>) -> crate::checkpoint::RunOptions {
        crate::checkpoint::RunOptions {
            csv: Some(self.csv(name)),
            csv_comments: comments,
            checkpoint: (self.checkpoint_minutes > 0.0).then(|| {
                crate::checkpoint::CheckpointConfig::every_minutes(
                    self.out.join(format!("{name}.checkpoint.json")),
                    self.checkpoint_minutes,
                )
            }),
            label: name.to_string(),
            final_sample: None,
        }
    }

    /// Runs test `name` on `sample`, streaming its CSV and writing checkpoints; the CSV
    /// header gets `comments`. Errors: those of [`PreparedSample::run_with`].
    pub fn run(
        &self,
        name: &str,
        sample: &PreparedSample,
        plan: &crate::checkpoint::TestPlan,
        comments: Vec<String>,
    ) -> Result<crate::TestResult> {
        sample.run_with(plan, &self.options(name, comments))
    }

    /// Continues the checkpoint's test (named `name`), with the CSV comments of the run
    /// that wrote it. Errors: [`TriaxialError::Checkpoint`] when there is none to resume
    /// (or it was resumed already); those of [`crate::checkpoint::Checkpoint::resume`].
    pub fn resume(&mut self, name: &str) -> Result<crate::TestResult> {
        let cp = self
            .resume
            .take()
            .ok_or_else(|| TriaxialError::Checkpoint {
                path: String::new(),
                reason: format!("no checkpoint to resume test {name}"),
            })?;
        let opts = self.options(name, cp.csv_comments().to_vec());
        // Later tests run as usual.
        self.resume_at = 0;
        cp.resume(&opts)
    }

    /// The spec and preparation report of the checkpoint being resumed.
    pub fn resumed_sample(&self) -> Option<(&SampleSpec, &crate::PreparationReport)> {
        self.resume.as_ref().map(|c| (c.spec(), c.report()))
    }

    /// The world step the resumed checkpoint was written at, `None` without `--resume`.
    pub fn resumed_step(&self) -> Option<u64> {
        self.resume.as_ref().map(|c| c.step())
    }
}

/// Prints `what: <the error and its causes>` ([`crate::error_chain`]) to stderr and ends the
/// program with exit status 1: how the examples stop on an error. Takes any error, or a
/// plain message.
pub fn fail(what: &str, e: impl Into<Box<dyn std::error::Error>>) -> ! {
    let e: Box<dyn std::error::Error> = e.into();
    eprintln!("{what}: {}", crate::error_chain(&*e));
    std::process::exit(1)
}

/// Makes a closed stdout end the example quietly (exit 0) instead of a panic: `--help |
/// head` and a table piped into `head` stop the program as a C tool's would.
pub fn exit_quietly_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") {
            std::process::exit(0);
        }
        default(info);
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn search_over(es: &[f64], reached: f64) -> crate::VoidRatioSearch {
        crate::VoidRatioSearch {
            target: 0.668,
            reached,
            friction: 0.3,
            trials: es
                .iter()
                .map(|&void_ratio| FrictionTrial {
                    friction: 0.3,
                    void_ratio,
                })
                .collect(),
            converged: false,
        }
    }

    #[test]
    fn a_target_between_reached_void_ratios_is_not_reached_one_outside_them_is_unreachable() {
        let target = VoidRatioTarget::new(0.668, 0.01, 0.02, 0.5, 24);
        // The 500-grain membrane pass: levels on both sides of the target, the closest
        // consolidated sample 0.011 below it.
        match unreachable(&target, &search_over(&[0.692, 0.657, 0.680], 0.657)) {
            TriaxialError::VoidRatioNotReached {
                reached,
                e_low,
                e_high,
                tolerance,
                ..
            } => {
                assert_eq!(
                    (reached, e_low, e_high, tolerance),
                    (0.657, 0.657, 0.692, 0.01)
                );
            }
            other => panic!("{other}"),
        }
        // Looser than the start friction gives: out of reach.
        match unreachable(&target, &search_over(&[0.640], 0.641)) {
            TriaxialError::VoidRatioUnreachable { e_low, e_high, .. } => {
                assert_eq!((e_low, e_high), (0.640, 0.641));
            }
            other => panic!("{other}"),
        }
    }
}
