//! Test protocols on any [`Boundary`] (design §7, §4.9): drained and undrained monotonic
//! compression (strain controlled) and undrained cyclic loading (stress controlled), each
//! recording [`Record`] rows and checking quasi-static validity (inertia number).
//!
//! # Sign conventions
//! Compression positive for every stress and strain; `u > 0` when the sample tends to
//! contract. The boundary measures effective stresses (what the grains carry); total
//! stresses are effective + u. The cell pressure `sigma_c` is a total stress.
//!
//! # Undrained coupling on rigid and periodic boundaries
//! The lateral boundary is servo-controlled to the effective cell pressure
//! `sigma_c - u(eps_v)`. A stiff fluid makes that target depend strongly on the lateral
//! motion itself (`du = (K_f/n) d eps_v`), which would multiply the servo's loop gain by
//! `1 + r`, `r = alpha M C` (M the Biot modulus, C the lateral compliance of the servo:
//! volumetric strain per unit stress correction, measured from the boundary's contact
//! stiffness as the boundary's servo computes it). For K_f of order 1e9 Pa, `r` is 10 or
//! more and the explicit loop diverges. The protocols therefore hand the boundary the
//! target `T = sigma_c - u + e r/(1+r)` with `e = s_r - sigma_c + u` the total-stress
//! error: the servo then corrects the total-stress error by the boundary's own fraction per
//! step, whatever K_f. With `r = 0` (no fluid, K_f = 0) the target is exactly `sigma_c`,
//! the drained test. In a cyclic test the axial stress servo feels the same fluid, so its
//! target gets the same treatment and `C` adds the compliances of both servos. Targets
//! below zero (a liquefied sample) are set to zero.

use crate::error::{check, Result, TriaxialError};
use crate::progress::Progress;
use crate::record::Record;
use boundary_conditions::{
    particle_contacts, AxialControl, Boundary, BoundaryError, LateralControl,
};
use dem_core::ContactLaw;
use dem_core::{Domain, Vec3, World};
use granular_stats::{
    coordination_number, mechanical_coordination, Axis, Fabric, RattlerConfig, StrainAccumulator,
    StrainFitConfig,
};
use serde::{Deserialize, Serialize};
use std::time::Duration;
use undrained_biot::{ConstantModulus, FluidModel, PorePressure, PorePressureConfig};

/// What happens when the inertia number exceeds the cap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum InertiaPolicy {
    /// Keep running; count the records above the cap in [`TestResult::warnings`].
    #[default]
    Warn,
    /// Stop with [`TriaxialError::NotQuasiStatic`].
    Error,
    /// Strain-controlled tests only ([`run_monotonic`]): lower the axial strain rate so that
    /// `I` computed with the current mean effective stress `p'` stays at the cap, never above
    /// the configured rate. At every step the rate is set to
    /// `min(|rate|, cap / (d_mean sqrt(rho / p')))` with the configured sign, so an undrained
    /// test slows down as `u` builds and `p'` falls, and speeds back up (at most to the
    /// configured rate) when `p'` recovers. The price is run time: the step count grows as
    /// `1/sqrt(p')`; `max_steps` bounds it. A step at `p' <= 0` (liquefied) stops the test
    /// with [`TriaxialError::NotQuasiStatic`] (no finite rate is quasi-static there).
    /// A record's `I` (the mean rate since the last record at the record's `p'`) can still
    /// exceed the cap slightly while `p'` falls; such records are counted as with
    /// [`InertiaPolicy::Warn`]. A cyclic (stress-controlled) test refuses it
    /// ([`TriaxialError::Unsupported`]): its rate follows from the period.
    LimitRate,
}

/// Quasi-static validity check (design §3, paper 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuasiStatic {
    /// Cap on `I = |d eps_a/dt| d_mean sqrt(rho/p')` \[-\]. Default 1e-4 (the paper).
    pub max_inertia_number: f64,
    /// What to do above the cap. Default [`InertiaPolicy::Warn`].
    pub policy: InertiaPolicy,
}

impl Default for QuasiStatic {
    fn default() -> Self {
        Self {
            max_inertia_number: granular_stats::QUASI_STATIC_LIMIT,
            policy: InertiaPolicy::Warn,
        }
    }
}

/// The pore fluid of a Biot-coupled undrained test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "fluid", rename_all = "snake_case")]
pub enum Fluid {
    /// Constant `K_f` \[Pa\], >= 0. `0` means no fluid stiffness: `u` stays 0 and the test is
    /// the drained one (bitwise, tested).
    Constant {
        /// Effective fluid bulk modulus \[Pa\] (paper: 8e8 to 2e9).
        bulk_modulus: f64,
    },
    /// One of undrained-biot's laws (constant or quasi-saturated).
    Law(FluidModel),
}

/// Which volumetric strain drives the pore pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum VolumeSource {
    /// The boundary's volume (`-dV/V0`; membrane: Eq. 8).
    #[default]
    Boundary,
    /// The trace of the particle strain fit (paper Section 2.3), updated every
    /// `fit_interval` steps.
    ///
    /// **Not reliable on rigid and periodic boundaries yet**: the fitted trace is noisier
    /// than the boundary volume and lags the cell (periodic affine corrections every 20
    /// steps), and the stiffness-aware lateral target only accounts for the boundary's
    /// compliance: on a small periodic sample the pore pressure drifts into cavitation
    /// within a fraction of a percent of axial strain where the boundary source follows
    /// `u = K_f/n eps_v` (docs/performance.md, "Figures moved from the API docs"). Use it
    /// to compare traces, with a back pressure, and check the records.
    StrainFit,
}

/// The longest strain-fit interval \[steps\] ([`RecordConfig::fit_interval`]) with which
/// the examples run an undrained test whose pore pressure follows the fitted volume
/// ([`VolumeSource::StrainFit`]: the Biot update then runs once per fit) without a warning.
/// On the 2,000-grain loose rigid box of the paper's specimen (e0 0.793, fast preset, K_f
/// 8e8 Pa), 30 steps ran like 1 and 10 (q within 3.5 % of each other up to 1 % axial
/// strain; at K_f 2e9 Pa, 30 ran like 10), 50 and 100 drove the coupling unstable:
/// cavitation within 0.04 % of axial strain (docs/speed-accuracy.md, "The undrained
/// coupling interval"). The edge depends on the scene (the servo's and the fluid's
/// stiffness against the lag), so a longer interval is warned about, not refused.
pub const MAX_STRAIN_FIT_COUPLING_INTERVAL: u64 = 30;

/// The warning for an undrained test coupled to the fitted volume every `fit_interval`
/// steps past [`MAX_STRAIN_FIT_COUPLING_INTERVAL`], or `None` (also for
/// [`VolumeSource::Boundary`], whose update runs every step whatever the fit interval).
///
/// ```
/// use triaxial::protocol::{coupling_interval_warning, VolumeSource};
/// assert!(coupling_interval_warning(VolumeSource::StrainFit, 30).is_none());
/// assert!(coupling_interval_warning(VolumeSource::StrainFit, 50).unwrap().contains("50"));
/// assert!(coupling_interval_warning(VolumeSource::Boundary, 1000).is_none());
/// ```
pub fn coupling_interval_warning(source: VolumeSource, fit_interval: u64) -> Option<String> {
    (source == VolumeSource::StrainFit && fit_interval > MAX_STRAIN_FIT_COUPLING_INTERVAL).then(
        || {
            format!(
                "warning: fit_interval {fit_interval} with volume_source StrainFit updates the \
                 pore pressure every {fit_interval} steps, past the {MAX_STRAIN_FIT_COUPLING_INTERVAL} \
                 steps measured stable: 50 and 100 drove a 2,000-grain rigid box into \
                 cavitation within 0.04 % axial strain; expect the coupling to oscillate"
            )
        },
    )
}

/// Drainage condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "drainage", rename_all = "snake_case")]
pub enum Drainage {
    /// Volume free, `u = 0`, lateral effective stress = `sigma_c`.
    Drained,
    /// Pore pressure from undrained-biot: `du = (K_f/n) alpha d eps_v` (design §7).
    Biot {
        /// Fluid law.
        fluid: Fluid,
        /// Coupling parameters (Biot coefficient, grain modulus, pressures).
        config: PorePressureConfig,
        /// Volumetric strain used.
        source: VolumeSource,
    },
    /// Classical constant-volume test (rigid and periodic): lateral boundaries keep the
    /// volume; `u = sigma_c - s_r'`.
    ConstantVolume,
}

/// How often and what to record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecordConfig {
    /// Steps between records, >= 1 (default 500). A record is also taken at the start and
    /// at the end.
    pub interval: u64,
    /// Steps between strain fits (Eq. 9–11), >= 1 (default 10); the fitted strain rate is
    /// integrated over the interval (rectangle rule). Also the interval at which the
    /// undrained servo compliance is re-measured.
    pub fit_interval: u64,
    /// Rattler criterion of `Z_mech`.
    pub rattler: RattlerConfig,
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self {
            interval: 500,
            fit_interval: 10,
            rattler: RattlerConfig::default(),
        }
    }
}

/// Drained or undrained monotonic compression, strain controlled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonotonicConfig {
    /// Total cell pressure `sigma_c` \[Pa\], > 0.
    pub cell_pressure: f64,
    /// Axial strain rate \[1/s\], compression positive, != 0.
    pub axial_strain_rate: f64,
    /// Axial strain at which the test stops \[-\] (same sign as the rate).
    pub target_axial_strain: f64,
    /// Drainage.
    pub drainage: Drainage,
    /// Recording.
    pub records: RecordConfig,
    /// Quasi-static check.
    pub quasi_static: QuasiStatic,
    /// Step budget (error when used up).
    pub max_steps: u64,
    /// Axial strains \[-\] at which a particle VTK snapshot is kept in the result.
    pub vtk_at: Vec<f64>,
    /// Print a progress line on stderr (every 2 s).
    pub progress: bool,
    /// Allow a `cell_pressure` other than the consolidation stress of the sample
    /// ([`crate::SampleSpec::cell_pressure`]): off by default, and then
    /// [`crate::PreparedSample`]'s runners refuse such a test
    /// ([`TriaxialError::CellPressureMismatch`]). On, the test starts by loading or
    /// unloading the sample to its cell pressure (e.g. an over-consolidated sample).
    #[serde(default)]
    pub other_cell_pressure: bool,
    /// Drive the platen at a constant true (logarithmic) strain rate
    /// ([`AxialControl::TrueStrainRate`]) instead of the engineering rate on the reference
    /// height (default false). `target_axial_strain` and the records' `eps_a` stay
    /// engineering strains.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub true_strain_rate: bool,
    /// Safety factor of the time-step estimate during the test
    /// ([`dem_core::WorldConfig::safety_factor`]), or `None` (default): the sample's own
    /// (0.8). Set on the world when the test starts, so it stays for the rest of the
    /// world's life (a checkpoint keeps it). The speed–accuracy knob of the step size:
    /// steps scale as 1 / factor; in (0, [`MAX_TEST_SAFETY_FACTOR`]] (docs/speed-accuracy.md,
    /// "Time-step factor").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Cundall local damping coefficient during the test
    /// ([`dem_core::WorldConfig::local_damping`]) in \[0, 1), or `None` (default): the
    /// sample's own (0.7, PFC's quasi-static default). Set on the world when the test starts
    /// (a checkpoint keeps it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Verlet skin during the test in units of the smallest grain radius \[-\]
    /// ([`dem_core::WorldConfig::skin`] = `skin_radii` x r_min), or `None` (default): the
    /// sample's own (0.5 r_min). Set on the world when the test starts (a checkpoint keeps
    /// it). A cost knob that also moves the step: a wider skin rebuilds the neighbour list
    /// less often but lists more pairs, and the grains' step estimate counts every listed
    /// pair, so it also shortens the step; finite and > 0, and in a periodic cell at most
    /// what its minimum image allows (docs/speed-accuracy.md, "Neighbour skin").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_radii: Option<f64>,
}

impl MonotonicConfig {
    /// The platen control for an axial strain rate `rate` \[1/s\] (the quasi-static check
    /// is the protocol's, so the boundary's is off).
    fn axial_control(&self, rate: f64) -> AxialControl {
        if self.true_strain_rate {
            AxialControl::TrueStrainRate {
                rate,
                allow_dynamic: true,
            }
        } else {
            AxialControl::StrainRate {
                rate,
                allow_dynamic: true,
            }
        }
    }

    /// A drained test at `cell_pressure` \[Pa\] to `target_axial_strain` \[-\] at `rate` \[1/s\].
    pub fn drained(cell_pressure: f64, rate: f64, target_axial_strain: f64) -> Self {
        Self {
            cell_pressure,
            axial_strain_rate: rate,
            target_axial_strain,
            drainage: Drainage::Drained,
            records: RecordConfig::default(),
            quasi_static: QuasiStatic::default(),
            max_steps: 10_000_000,
            vtk_at: Vec::new(),
            progress: false,
            other_cell_pressure: false,
            true_strain_rate: false,
            time_step_safety: None,
            local_damping: None,
            skin_radii: None,
        }
    }
}

/// Undrained (or drained) cyclic loading, stress controlled: the deviator follows
/// `q(t) = q_cyc sin(2 pi t / T)` about the consolidated state, `q_cyc = 2 CSR p'_0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CyclicConfig {
    /// Total cell pressure `sigma_c` \[Pa\], > 0.
    pub cell_pressure: f64,
    /// Cyclic stress ratio `CSR = q_cyc / (2 p'_0)` \[-\], > 0.
    pub csr: f64,
    /// Period `T` of one cycle \[s\] (simulated time), > 0.
    pub period: f64,
    /// Drainage.
    pub drainage: Drainage,
    /// Stop after this many cycles \[-\] (> 0).
    pub max_cycles: f64,
    /// Stop at this double-amplitude axial strain within a cycle \[-\] (default 0.05).
    pub max_double_amplitude: f64,
    /// Stop at this pore pressure ratio `u/p'_0` \[-\] (default 0.95).
    pub max_pore_pressure_ratio: f64,
    /// Recording.
    pub records: RecordConfig,
    /// Quasi-static check.
    pub quasi_static: QuasiStatic,
    /// Step budget (the test then stops with [`StopReason::StepBudget`]).
    pub max_steps: u64,
    /// Print a progress line on stderr (every 2 s).
    pub progress: bool,
    /// Allow a `cell_pressure` other than the sample's consolidation stress (see
    /// [`MonotonicConfig::other_cell_pressure`]).
    #[serde(default)]
    pub other_cell_pressure: bool,
    /// Safety factor of the time-step estimate during the test
    /// ([`dem_core::WorldConfig::safety_factor`]), or `None` (default): the sample's own
    /// (0.8). Set on the world when the test starts, so it stays for the rest of the
    /// world's life (a checkpoint keeps it). The speed–accuracy knob of the step size:
    /// steps scale as 1 / factor; in (0, [`MAX_TEST_SAFETY_FACTOR`]] (docs/speed-accuracy.md,
    /// "Time-step factor").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Cundall local damping coefficient during the test
    /// ([`dem_core::WorldConfig::local_damping`]) in \[0, 1), or `None` (default): the
    /// sample's own (0.7, PFC's quasi-static default). Set on the world when the test starts
    /// (a checkpoint keeps it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Verlet skin during the test in units of the smallest grain radius \[-\]
    /// ([`dem_core::WorldConfig::skin`] = `skin_radii` x r_min), or `None` (default): the
    /// sample's own (0.5 r_min). Set on the world when the test starts (a checkpoint keeps
    /// it). A cost knob that also moves the step: a wider skin rebuilds the neighbour list
    /// less often but lists more pairs, and the grains' step estimate counts every listed
    /// pair, so it also shortens the step; finite and > 0, and in a periodic cell at most
    /// what its minimum image allows (docs/speed-accuracy.md, "Neighbour skin").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_radii: Option<f64>,
}

impl CyclicConfig {
    /// Defaults for a cyclic test: 5 % double amplitude and `r_u = 0.95` stops.
    pub fn new(
        cell_pressure: f64,
        csr: f64,
        period: f64,
        max_cycles: f64,
        drainage: Drainage,
    ) -> Self {
        Self {
            cell_pressure,
            csr,
            period,
            drainage,
            max_cycles,
            max_double_amplitude: 0.05,
            max_pore_pressure_ratio: 0.95,
            records: RecordConfig::default(),
            quasi_static: QuasiStatic::default(),
            max_steps: 10_000_000,
            progress: false,
            other_cell_pressure: false,
            time_step_safety: None,
            local_damping: None,
            skin_radii: None,
        }
    }
}

/// Why a test stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The target axial strain was reached (monotonic).
    TargetStrain,
    /// The cycle count was reached.
    Cycles,
    /// The double-amplitude axial strain reached its limit.
    DoubleAmplitude,
    /// The pore pressure ratio reached its limit.
    PorePressureRatio,
    /// The step budget of a cyclic test ran out.
    StepBudget,
    /// The pore pressure of an undrained test reached the fluid's cavitation limit
    /// (`PorePressureConfig::min_absolute_pressure`): the model does not follow a fluid past
    /// it, so the test ends there, as a laboratory test would be reported (the records up to
    /// it are the result). Raise the back pressure to go further.
    Cavitation,
}

/// A particle snapshot as legacy VTK text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VtkSnapshot {
    /// Axial strain at the snapshot \[-\].
    pub axial_strain: f64,
    /// World step.
    pub step: u64,
    /// The file's text ([`crate::vtk::particles_vtk`]).
    pub text: String,
    /// A boundary with a surface mesh ([`Boundary::surface_mesh`]: the membrane): the mesh at
    /// the same instant as legacy VTK text ([`crate::vtk::mesh_vtk`]: node positions \[m\],
    /// triangles, nodal `displacement` from the membrane's stress-free reference \[m\]).
    /// `None` for the other boundaries.
    #[serde(default)]
    pub membrane: Option<String>,
}

/// Legacy VTK text of `b`'s surface mesh ([`Boundary::surface_mesh`]), `None` without one.
fn surface_mesh_vtk<L: ContactLaw, B: Boundary<L> + ?Sized>(
    b: &B,
    title: &str,
) -> Result<Option<String>> {
    let Some(m) = b.surface_mesh() else {
        return Ok(None);
    };
    let arr = |v: &[Vec3]| v.iter().map(|x| [x.x, x.y, x.z]).collect::<Vec<_>>();
    let (nodes, disp) = (arr(&m.positions), arr(&m.displacement));
    crate::vtk::mesh_vtk(title, &nodes, &m.triangles, &[("displacement", &disp)]).map(Some)
}

/// Void ratio in the specimen's 95 % measurement sphere \[-\], NaN when the boundary does
/// not say where its specimen is ([`Boundary::specimen_extent`]).
fn sphere_void_ratio<L: ContactLaw, B: Boundary<L> + ?Sized>(
    world: &World<L>,
    b: &B,
) -> Result<f64> {
    if b.specimen_extent(world).is_none() {
        return Ok(f64::NAN);
    }
    Ok(crate::measure::porosity_in_measurement_sphere(world, b)?.void_ratio)
}

/// The runners of a prepared sample: each test on a copy of it.
impl crate::PreparedSample {
    /// Refuses a test whose cell pressure is not this sample's consolidation stress, unless
    /// the test asks for it (`other_cell_pressure`). A cell pressure that is not a valid
    /// number is left to the protocol's own check.
    pub(crate) fn check_cell_pressure(&self, cell_pressure: f64, other: bool) -> Result<()> {
        let c = self.spec.cell_pressure;
        let valid = cell_pressure.is_finite() && cell_pressure > 0.0;
        if valid && !other && (cell_pressure - c).abs() > 1e-9 * c {
            return Err(TriaxialError::CellPressureMismatch {
                test: cell_pressure,
                consolidation: c,
            });
        }
        Ok(())
    }

    /// Runs [`crate::run_monotonic`] on a copy of this sample (the sample is unchanged, so
    /// one packing serves several tests).
    ///
    /// Errors: those of [`crate::run_monotonic`], and
    /// [`TriaxialError::CellPressureMismatch`] for a cell pressure other than the
    /// sample's consolidation stress unless `cfg.other_cell_pressure`.
    pub fn run_monotonic(&self, cfg: &crate::MonotonicConfig) -> Result<crate::TestResult> {
        self.check_cell_pressure(cfg.cell_pressure, cfg.other_cell_pressure)?;
        let mut world = self.world.clone();
        let mut b = self.boundary.clone();
        monotonic(&mut world, &mut b, cfg, &mut NoObserver, None)
    }

    /// Runs [`crate::run_cyclic`] on a copy of this sample. Errors: those of
    /// [`crate::run_cyclic`], and [`TriaxialError::CellPressureMismatch`] as
    /// [`crate::PreparedSample::run_monotonic`].
    pub fn run_cyclic(&self, cfg: &crate::CyclicConfig) -> Result<crate::TestResult> {
        self.check_cell_pressure(cfg.cell_pressure, cfg.other_cell_pressure)?;
        let mut world = self.world.clone();
        let mut b = self.boundary.clone();
        cyclic(&mut world, &mut b, cfg, &mut NoObserver, None)
    }
}

/// What a protocol returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// Boundary name.
    pub boundary: String,
    /// Records in time order (first at the start of shearing).
    pub records: Vec<Record>,
    /// Why it stopped.
    pub stop: StopReason,
    /// Largest inertia number recorded \[-\].
    pub max_inertia_number: f64,
    /// Records whose inertia number exceeded the cap.
    pub records_above_inertia_cap: usize,
    /// Human-readable warnings (quasi-static check, clamped targets).
    pub warnings: Vec<String>,
    /// Particle snapshots requested by `vtk_at`.
    pub vtk: Vec<VtkSnapshot>,
}

impl TestResult {
    /// The record with the largest deviator.
    pub fn peak(&self) -> Option<&Record> {
        self.records.iter().max_by(|a, b| a.q.total_cmp(&b.q))
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
enum Coupling {
    Drained,
    Biot {
        pore: Option<PorePressure<FluidModel>>,
        source: VolumeSource,
    },
    ConstantVolume,
}

/// Shared machinery of the protocols. Serde: a checkpoint holds it (every `f64` that can be
/// infinite is written exactly, see [`exact`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Runner {
    sigma_c: f64,
    coupling: Coupling,
    rec: RecordConfig,
    qs: QuasiStatic,
    acc: StrainAccumulator,
    t0: f64,
    solids: f64,
    /// Convex-hull volume of the grain centres at the start \[m^3\] (`None` in a periodic
    /// cell, where the hull of wrapped centres would be the cell: `eps_v_hull` is the cell's
    /// `eps_v` there).
    hull0: Option<f64>,
    d_mean: f64,
    rho: f64,
    p0: f64,
    x0: Vec<Vec3>,
    u: f64,
    compliance: [f64; 2],
    axial_servo: bool,
    last: Option<(f64, f64)>,
    since_fit: u64,
    #[serde(with = "exact::result")]
    result: TestResult,
    clamped: u64,
}

/// Volume of the convex hull of the grain centres \[m^3\] on an open domain, `None` in a
/// periodic cell.
fn centre_hull_volume<L: ContactLaw>(world: &World<L>) -> Result<Option<f64>> {
    match world.domain() {
        Domain::Open => Ok(Some(granular_stats::convex_hull_volume(
            &world.particles().position,
        )?)),
        Domain::Periodic(_) => Ok(None),
    }
}

fn mean_scales(world: &World<impl dem_core::ContactLaw>) -> (f64, f64, f64) {
    let p = world.particles();
    let d = p.mean_diameter();
    let vs = p.solid_volume();
    let m: f64 = p.mass.iter().sum();
    (d, m / vs, vs)
}

impl Runner {
    fn new<L: ContactLaw, B: Boundary<L> + ?Sized>(
        world: &World<L>,
        b: &mut B,
        sigma_c: f64,
        drainage: &Drainage,
        rec: RecordConfig,
        qs: QuasiStatic,
        name: &str,
    ) -> Result<Self> {
        check("cell_pressure", sigma_c, sigma_c > 0.0, "must be > 0 [Pa]")?;
        if rec.interval == 0 || rec.fit_interval == 0 {
            return Err(TriaxialError::InvalidParameter {
                name: "records.interval / records.fit_interval",
                value: 0.0,
                reason: "must be >= 1 step",
            });
        }
        check(
            "max_inertia_number",
            qs.max_inertia_number,
            qs.max_inertia_number > 0.0,
            "must be > 0",
        )?;
        let coupling = match *drainage {
            Drainage::Drained => Coupling::Drained,
            Drainage::ConstantVolume => Coupling::ConstantVolume,
            Drainage::Biot {
                fluid,
                config,
                source,
            } => {
                let pore = match fluid {
                    Fluid::Constant { bulk_modulus } => {
                        check(
                            "bulk_modulus",
                            bulk_modulus,
                            bulk_modulus >= 0.0,
                            "must be >= 0 [Pa]",
                        )?;
                        if bulk_modulus == 0.0 {
                            None
                        } else {
                            Some(PorePressure::new(
                                config,
                                FluidModel::Constant(ConstantModulus::new(bulk_modulus)?),
                            )?)
                        }
                    }
                    Fluid::Law(m) => Some(PorePressure::new(config, m)?),
                };
                Coupling::Biot { pore, source }
            }
        };
        b.reset_reference();
        let s = b.state();
        let (d_mean, rho, solids) = mean_scales(world);
        let p0 = s.mean_stress();
        check(
            "initial mean effective stress",
            p0,
            p0 > 0.0,
            "consolidate the sample first (p'_0 must be > 0)",
        )?;
        let mut r = Self {
            sigma_c,
            coupling,
            rec,
            qs,
            acc: StrainAccumulator::new(),
            t0: world.time(),
            solids,
            hull0: centre_hull_volume(world)?,
            d_mean,
            rho,
            p0,
            x0: world.particles().position.clone(),
            u: 0.0,
            compliance: [0.0; 2],
            axial_servo: false,
            last: None,
            since_fit: 0,
            result: TestResult {
                boundary: name.to_string(),
                records: Vec::new(),
                stop: StopReason::TargetStrain,
                max_inertia_number: 0.0,
                records_above_inertia_cap: 0,
                warnings: Vec::new(),
                vtk: Vec::new(),
            },
            clamped: 0,
        };
        r.compliance = b.servo_compliance(world);
        match r.coupling {
            // The boundary says whether it can hold its volume (the membrane cannot).
            Coupling::ConstantVolume => b
                .set_lateral_control(LateralControl::ConstantVolume)
                .map_err(|e| match e {
                    BoundaryError::Unsupported { .. } => TriaxialError::Unsupported {
                        what: "Drainage::ConstantVolume on a boundary that cannot hold its volume (the FlexibleMembrane)",
                        alternative: "use Drainage::Biot with a stiff fluid (e.g. Fluid::Constant { bulk_modulus: 2e9 }), or a RigidBox / PeriodicCell for the constant-volume test",
                    },
                    other => other.into(),
                })?,
            _ => b.set_lateral_control(LateralControl::Stress { target: sigma_c })?,
        }
        Ok(r)
    }

    /// `r = alpha M C` of the servos that move (see the module docs).
    fn coupling_ratio(&self, m: f64) -> f64 {
        let c = if self.axial_servo {
            self.compliance[0] + self.compliance[1]
        } else {
            self.compliance[0]
        };
        m * c
    }

    /// Effective axial target for a total axial target `total` \[Pa\] under the same
    /// stiffness-aware rule as the lateral one.
    fn axial_target<L: ContactLaw, B: Boundary<L> + ?Sized>(
        &self,
        b: &B,
        total: f64,
    ) -> Result<f64> {
        let base = total - self.u;
        if let Coupling::Biot {
            pore: Some(pore), ..
        } = &self.coupling
        {
            let s = b.state();
            let n = 1.0 - self.solids / s.volume;
            let r = self.coupling_ratio(pore.volumetric_stiffness(n)?);
            // The axial servo acts on the top platen's stress (AxialControl::Stress).
            let e = s.axial_stress_top - base;
            return Ok(base + e * (r / (1.0 + r)));
        }
        Ok(base)
    }

    /// Lateral control for the next step.
    fn lateral<L: ContactLaw, B: Boundary<L> + ?Sized>(&mut self, b: &mut B) -> Result<()> {
        if let Coupling::Biot {
            pore: Some(pore), ..
        } = &self.coupling
        {
            let s = b.state();
            let n = 1.0 - self.solids / s.volume;
            let m = pore.volumetric_stiffness(n)?;
            let r = self.coupling_ratio(m);
            let e = s.lateral_stress_mean() - self.sigma_c + self.u;
            let mut t = self.sigma_c - self.u + e * (r / (1.0 + r));
            if t < 0.0 {
                t = 0.0;
                self.clamped += 1;
            }
            b.set_lateral_control(LateralControl::Stress { target: t })?;
        }
        Ok(())
    }

    /// After a step: strain fit, pore pressure. `Some(StopReason::Cavitation)` when the
    /// pore pressure would fall below the cavitation limit (the update is refused, `u` keeps
    /// its last value): the test ends there.
    fn after_step<L: ContactLaw, B: Boundary<L> + ?Sized>(
        &mut self,
        world: &World<L>,
        b: &B,
    ) -> Result<Option<StopReason>> {
        self.since_fit += 1;
        let fitted = if self.since_fit >= self.rec.fit_interval {
            let p = world.particles();
            let dt = world.time_step() * self.since_fit as f64;
            self.acc
                .add_particles(&p.position, &p.velocity, dt, &StrainFitConfig::default())?;
            self.since_fit = 0;
            if matches!(self.coupling, Coupling::Biot { pore: Some(_), .. }) {
                self.compliance = b.servo_compliance(world);
            }
            true
        } else {
            false
        };
        if matches!(self.coupling, Coupling::Drained) {
            return Ok(None);
        }
        let s = b.state();
        match &mut self.coupling {
            Coupling::Drained => {}
            Coupling::ConstantVolume => {
                self.u = undrained_biot::constant_volume::equivalent_pore_pressure(
                    self.sigma_c,
                    s.lateral_stress_mean(),
                )?;
            }
            Coupling::Biot { pore, source } => {
                if let Some(pore) = pore {
                    let n = 1.0 - self.solids / s.volume;
                    let eps_v = match source {
                        VolumeSource::Boundary => Some(s.volumetric_strain),
                        VolumeSource::StrainFit => fitted.then(|| self.acc.volumetric_strain()),
                    };
                    if let Some(eps_v) = eps_v {
                        match pore.update_to_strain(eps_v, n) {
                            Ok(_) => {}
                            Err(undrained_biot::BiotError::Cavitation { .. }) => {
                                return Ok(Some(StopReason::Cavitation))
                            }
                            Err(e) => return Err(e.into()),
                        }
                    }
                    self.u = pore.excess_pressure();
                }
            }
        }
        Ok(None)
    }

    fn record<L: ContactLaw, B: Boundary<L> + ?Sized>(
        &mut self,
        world: &World<L>,
        drv: &B,
        cycle: f64,
    ) -> Result<Record> {
        let b = drv;
        let s = b.state();
        let p = world.particles();
        let n = p.len();
        let contacts = particle_contacts(world);
        let z = coordination_number(n, &contacts)?;
        let mut bc = vec![0usize; n];
        for c in b.boundary_contacts() {
            if c.force.norm() > self.rec.rattler.force_tol {
                bc[c.i] += 1;
            }
        }
        let z_mech = mechanical_coordination(n, &contacts, Some(&bc), &self.rec.rattler)?.z_mech;
        let fabric_a = if contacts.is_empty() {
            0.0
        } else {
            Fabric::from_contacts(&contacts, None)?.anisotropy(Axis::Z)
        };
        let (sa, sr) = (s.axial_stress(), s.lateral_stress_mean());
        let p_eff = (sa + 2.0 * sr) / 3.0;
        let time = world.time() - self.t0;
        let eps_a = s.axial_strain;
        let rate = match self.last {
            Some((t, e)) if time > t => (eps_a - e) / (time - t),
            _ => match b.axial_control() {
                AxialControl::StrainRate { rate, .. }
                | AxialControl::TrueStrainRate { rate, .. } => rate,
                _ => 0.0,
            },
        };
        self.last = Some((time, eps_a));
        let inertia = if rate == 0.0 {
            0.0
        } else if p_eff > 0.0 {
            granular_stats::inertia_number(rate, self.d_mean, self.rho, p_eff)?
        } else {
            f64::INFINITY
        };
        let porosity = 1.0 - self.solids / s.volume;
        let eps_v_hull = match (self.hull0, centre_hull_volume(world)?) {
            (Some(v0), Some(v)) => -(v - v0) / v0,
            _ => s.volumetric_strain,
        };
        let e = self.acc.strain();
        let r = Record {
            step: world.step_count(),
            time,
            dt: world.time_step(),
            eps_a,
            eps_v: s.volumetric_strain,
            eps_x: s.lateral_strain[0],
            eps_y: s.lateral_strain[1],
            eps_a_fit: e[(2, 2)],
            eps_v_fit: e.trace(),
            strain_xx: e[(0, 0)],
            strain_xy: e[(0, 1)],
            strain_xz: e[(0, 2)],
            strain_yx: e[(1, 0)],
            strain_yy: e[(1, 1)],
            strain_yz: e[(1, 2)],
            strain_zx: e[(2, 0)],
            strain_zy: e[(2, 1)],
            strain_zz: e[(2, 2)],
            s_a: sa,
            s_r: sr,
            s_x: s.lateral_stress[0],
            s_y: s.lateral_stress[1],
            p: p_eff + self.u,
            p_eff,
            q: sa - sr,
            q_top: s.axial_stress_top - sr,
            q_bottom: s.axial_stress_bottom - sr,
            u: self.u,
            r_u: self.u / self.p0,
            porosity,
            void_ratio: porosity / (1.0 - porosity),
            void_ratio_sphere: sphere_void_ratio(world, drv)?,
            z,
            z_mech,
            fabric_a,
            inertia,
            kinetic_energy: p.kinetic_energy_translational() + p.kinetic_energy_rotational(),
            cycle,
            eps_v_hull,
            s_r_grains: b.lateral_stress_on_grains(),
        };
        self.result.max_inertia_number = self.result.max_inertia_number.max(inertia);
        if inertia > self.qs.max_inertia_number {
            self.result.records_above_inertia_cap += 1;
            if self.qs.policy == InertiaPolicy::Error {
                return Err(TriaxialError::NotQuasiStatic {
                    inertia_number: inertia,
                    cap: self.qs.max_inertia_number,
                    step: r.step,
                    axial_strain: eps_a,
                });
            }
        }
        self.result.records.push(r);
        Ok(r)
    }

    fn vtk<L: ContactLaw, B: Boundary<L> + ?Sized>(
        &mut self,
        world: &World<L>,
        eps_a: f64,
        drv: &B,
    ) -> Result<()> {
        let p = world.particles();
        let disp: Vec<[f64; 3]> = p
            .position
            .iter()
            .zip(&self.x0)
            .map(|(x, x0)| {
                let d = match world.domain() {
                    Domain::Periodic(c) => c.minimum_image(x0, x),
                    Domain::Open => x - x0,
                };
                [d.x, d.y, d.z]
            })
            .collect();
        let pos: Vec<[f64; 3]> = p.position.iter().map(|x| [x.x, x.y, x.z]).collect();
        let vel: Vec<[f64; 3]> = p.velocity.iter().map(|x| [x.x, x.y, x.z]).collect();
        let title = format!(
            "{} eps_a = {eps_a} step {}",
            self.result.boundary,
            world.step_count()
        );
        let text = crate::vtk::particles_vtk(&title, &pos, &p.radius, &vel, &disp)?;
        let membrane = surface_mesh_vtk(drv, &format!("{title} membrane"))?;
        self.result.vtk.push(VtkSnapshot {
            axial_strain: eps_a,
            step: world.step_count(),
            text,
            membrane,
        });
        Ok(())
    }

    fn finish(&self, stop: StopReason) -> TestResult {
        let mut result = self.result.clone();
        if result.records_above_inertia_cap > 0 {
            result.warnings.push(format!(
                "{} of {} records above the quasi-static cap I <= {:e} (max {:e})",
                result.records_above_inertia_cap,
                result.records.len(),
                self.qs.max_inertia_number,
                result.max_inertia_number
            ));
        }
        if self.clamped > 0 {
            result.warnings.push(format!(
                "lateral effective target clamped to 0 on {} steps (u >= sigma_c: liquefied)",
                self.clamped
            ));
        }
        result.stop = stop;
        result
    }
}

/// Drained or undrained monotonic compression of a consolidated sample (design §10):
/// the top platen moves at `axial_strain_rate` until `target_axial_strain`; the lateral
/// boundary holds `sigma_c - u` (drained: `sigma_c`) or the volume. The boundary's strain
/// reference is reset at the start. An undrained test whose pore pressure reaches the
/// cavitation limit ends there with [`StopReason::Cavitation`] (a result, not an error).
///
/// The quasi-static check: the rate's inertia number at `p'_0` is checked before the run
/// and each record's (from the measured axial rate and p') after; above the cap the policy
/// decides. The boundary's own check (`ServoConfig::max_inertia_number`, for a caller that
/// steps a boundary directly) is bypassed with `allow_dynamic`: it sees the boundary's total
/// stress, not the effective `p' = p - u` of an undrained test, and knows no policy.
///
/// Deterministic: the same bits with any number of rayon threads (tested). To stream the
/// records to a CSV file as they are made and to checkpoint and resume the test, run it
/// through [`crate::PreparedSample::run_monotonic_with`].
///
/// Errors: invalid config ([`TriaxialError::InvalidParameter`]),
/// [`TriaxialError::Unsupported`] for a constant-volume test on the membrane, before any
/// step; once the test has recorded, any error ([`TriaxialError::NotQuasiStatic`] under
/// [`InertiaPolicy::Error`], [`TriaxialError::StepBudget`], errors of the boundary, engine,
/// measurements or pore-pressure model) comes as [`TriaxialError::TestStopped`] with the
/// records made up to it ([`TriaxialError::root`] gives the cause).
pub fn run_monotonic<L: ContactLaw>(
    world: &mut World<L>,
    boundary: &mut dyn Boundary<L>,
    cfg: &MonotonicConfig,
) -> Result<TestResult> {
    monotonic(world, boundary, cfg, &mut NoObserver, None)
}

/// What a run reports as it goes, beyond its result: every record as it is made, and the
/// moments between two steps (right after a record) where its state can be saved.
pub(crate) trait Observer<L: ContactLaw, B: ?Sized>: Send {
    /// A record was made (in time order; not called for the records a resumed state
    /// already holds).
    fn record(&mut self, r: &Record) -> Result<()>;
    /// Between two steps, right after a record: `state` with `world` and `drv` is
    /// everything the run needs to continue.
    fn between(&mut self, world: &World<L>, drv: &B, state: StateRef<'_>) -> Result<()>;
}

/// The observer of the plain protocol functions: nothing to report.
pub(crate) struct NoObserver;

impl<L: ContactLaw, B: ?Sized> Observer<L, B> for NoObserver {
    fn record(&mut self, _r: &Record) -> Result<()> {
        Ok(())
    }
    fn between(&mut self, _w: &World<L>, _d: &B, _s: StateRef<'_>) -> Result<()> {
        Ok(())
    }
}

/// A running test's own state between two steps (with the world and the boundary, all a
/// checkpoint needs): serde, every `f64` read back to the same bits.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) enum ProtocolState {
    /// [`run_monotonic`]'s loop.
    Monotonic(MonotonicState),
    /// [`run_cyclic`]'s loop.
    Cyclic(CyclicState),
}

impl ProtocolState {
    /// The records made so far.
    pub(crate) fn records(&self) -> &[Record] {
        match self {
            ProtocolState::Monotonic(s) => &s.run.result.records,
            ProtocolState::Cyclic(s) => &s.run.result.records,
        }
    }
}

/// A borrowed [`ProtocolState`] (serialises to the same text).
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) enum StateRef<'a> {
    /// See [`ProtocolState::Monotonic`].
    Monotonic(&'a MonotonicState),
    /// See [`ProtocolState::Cyclic`].
    Cyclic(&'a CyclicState),
}

/// The largest time-step safety factor a test accepts
/// ([`MonotonicConfig::time_step_safety`]) \[-\]: 2.4 (3 times the default 0.8). The grains
/// alone stay bounded to dem-core's [`dem_core::MAX_SAFETY_FACTOR`] (2.8); in the drained
/// test of a 2,000-grain rigid box at 2.8 q_peak fell 6.6 % and eps_v at 10 % moved 1.3 %
/// (absolute) from the 0.8 run, while 1.6 to 2.4 stayed within the scatter between runs
/// (docs/speed-accuracy.md, "Time-step factor").
pub const MAX_TEST_SAFETY_FACTOR: f64 = 2.4;

/// Checks a test's time-step safety factor against [`MAX_TEST_SAFETY_FACTOR`].
pub(crate) fn check_time_step_safety(f: f64) -> Result<f64> {
    check(
        "time_step_safety",
        f,
        f > 0.0 && f <= MAX_TEST_SAFETY_FACTOR,
        "must be in (0, 2.4] [-] (default 0.8): at 2.8 the drained test's q_peak and eps_v left the scatter between runs (docs/speed-accuracy.md, \"Time-step factor\")",
    )
}

/// Checks a test's Verlet skin ([`MonotonicConfig::skin_radii`]): finite and > 0. The skin
/// has no stability edge (a touching pair is listed with any skin, so the forces at a
/// given step are the same bits); its upper limit is a periodic cell's minimum image,
/// checked by dem-core when the skin is set ([`dem_core::Error::InvalidCell`]).
pub(crate) fn check_skin_radii(s: f64) -> Result<f64> {
    check(
        "skin_radii",
        s,
        s.is_finite() && s > 0.0,
        "must be finite and > 0 smallest grain radii (default 0.5)",
    )
}

/// Sets a test's time-step safety factor, local damping and Verlet skin on the world
/// (nothing for `None`).
fn set_test_numerics<L: ContactLaw>(
    world: &mut World<L>,
    safety: Option<f64>,
    local_damping: Option<f64>,
    skin_radii: Option<f64>,
) -> Result<()> {
    if let Some(f) = safety {
        world.set_safety_factor(check_time_step_safety(f)?)?;
    }
    if let Some(a) = local_damping {
        world.set_local_damping(a)?;
    }
    if let Some(s) = skin_radii {
        let r_min = world.particles().min_radius();
        world.set_skin(check_skin_radii(s)? * r_min)?;
    }
    Ok(())
}

/// Wraps an error that stopped a test that had recorded, with its records.
fn stopped(e: TriaxialError, run: &Runner) -> TriaxialError {
    if run.result.records.is_empty() {
        e
    } else {
        TriaxialError::TestStopped {
            source: Box::new(e),
            records: run.result.records.clone(),
        }
    }
}

pub(crate) fn monotonic<L: ContactLaw, B: Boundary<L> + ?Sized, O: Observer<L, B>>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &MonotonicConfig,
    obs: &mut O,
    resume: Option<MonotonicState>,
) -> Result<TestResult> {
    dem_core::on_worker(|| {
        let mut state = match resume {
            Some(s) => s,
            None => {
                set_test_numerics(
                    world,
                    cfg.time_step_safety,
                    cfg.local_damping,
                    cfg.skin_radii,
                )?;
                MonotonicState::start(world, drv, cfg)?
            }
        };
        state
            .drive(world, drv, cfg, obs)
            .map_err(|e| stopped(e, &state.run))
    })
}

/// [`run_monotonic`]'s loop state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct MonotonicState {
    run: Runner,
    limiter: RateLimiter,
    /// The axial strain rate the boundary runs at \[1/s\].
    current: f64,
    target: f64,
    vtk_at: Vec<f64>,
    next_vtk: usize,
    steps: u64,
    since: u64,
}

impl MonotonicState {
    /// Checks `cfg`, resets the boundary's strain reference and sets its controls.
    fn start<L: ContactLaw, B: Boundary<L> + ?Sized>(
        world: &World<L>,
        drv: &mut B,
        cfg: &MonotonicConfig,
    ) -> Result<Self> {
        let rate = check(
            "axial_strain_rate",
            cfg.axial_strain_rate,
            cfg.axial_strain_rate != 0.0,
            "must be finite and != 0 [1/s]",
        )?;
        let target = check(
            "target_axial_strain",
            cfg.target_axial_strain,
            cfg.target_axial_strain * rate > 0.0 && cfg.target_axial_strain.abs() < 1.0,
            "must have the sign of the rate and |eps| < 1",
        )?;
        let name = drv.name();
        let mut run = Runner::new(
            world,
            &mut *drv,
            cfg.cell_pressure,
            &cfg.drainage,
            cfg.records,
            cfg.quasi_static,
            name,
        )?;
        let i0 = granular_stats::inertia_number(rate, run.d_mean, run.rho, run.p0)?;
        if i0 > cfg.quasi_static.max_inertia_number {
            match cfg.quasi_static.policy {
                InertiaPolicy::Error => {
                    return Err(TriaxialError::NotQuasiStatic {
                        inertia_number: i0,
                        cap: cfg.quasi_static.max_inertia_number,
                        step: world.step_count(),
                        axial_strain: 0.0,
                    })
                }
                InertiaPolicy::Warn => run.result.warnings.push(format!(
                    "rate {rate} 1/s gives I = {i0:e} at p'_0 = {} Pa, above the cap {:e}",
                    run.p0, cfg.quasi_static.max_inertia_number
                )),
                InertiaPolicy::LimitRate => {}
            }
        }
        let mut limiter = RateLimiter::new(&run, rate, &cfg.quasi_static);
        let current = limiter.rate_at(run.p0, world.step_count(), 0.0)?;
        drv.set_axial_control(cfg.axial_control(current))?;
        let mut vtk_at: Vec<f64> = cfg.vtk_at.clone();
        vtk_at.sort_by(f64::total_cmp);
        Ok(Self {
            run,
            limiter,
            current,
            target,
            vtk_at,
            next_vtk: 0,
            steps: 0,
            since: 0,
        })
    }

    /// Runs to the end from wherever the state is (the start, or a resumed checkpoint).
    fn drive<L: ContactLaw, B: Boundary<L> + ?Sized, O: Observer<L, B>>(
        &mut self,
        world: &mut World<L>,
        drv: &mut B,
        cfg: &MonotonicConfig,
        obs: &mut O,
    ) -> Result<TestResult> {
        let target = self.target;
        let mut progress = if cfg.progress {
            Progress::new(
                &self.run.result.boundary,
                target,
                "eps_a",
                Duration::from_secs(2),
            )
            .starting_from(drv.state().axial_strain)
        } else {
            Progress::silent()
        };
        if self.run.result.records.is_empty() {
            let r = self.run.record(world, &*drv, 0.0)?;
            obs.record(&r)?;
        }
        loop {
            let eps = drv.state().axial_strain;
            while self.next_vtk < self.vtk_at.len() && eps.abs() >= self.vtk_at[self.next_vtk].abs()
            {
                self.run.vtk(world, eps, drv)?;
                self.next_vtk += 1;
            }
            if eps.abs() >= target.abs() {
                return self.end(world, drv, obs, StopReason::TargetStrain);
            }
            if self.steps >= cfg.max_steps {
                return Err(TriaxialError::StepBudget {
                    max_steps: cfg.max_steps,
                    axial_strain: eps,
                });
            }
            self.run.lateral(&mut *drv)?;
            drv.step(world)?;
            let cavitation = self.run.after_step(world, &*drv)?;
            self.steps += 1;
            self.since += 1;
            if let Some(stop) = cavitation {
                return self.end(world, drv, obs, stop);
            }
            if self.since >= cfg.records.interval {
                self.since = 0;
                let r = self.run.record(world, &*drv, 0.0)?;
                obs.record(&r)?;
                progress.update(r.eps_a);
            }
            if self.limiter.active {
                let s = drv.state();
                let next =
                    self.limiter
                        .rate_at(s.mean_stress(), world.step_count(), s.axial_strain)?;
                if next != self.current {
                    self.current = next;
                    drv.set_axial_control(cfg.axial_control(self.current))?;
                }
            }
            if self.since == 0 {
                obs.between(world, &*drv, StateRef::Monotonic(self))?;
            }
        }
    }

    /// The last record (unless one was just taken) and the result.
    fn end<L: ContactLaw, B: Boundary<L> + ?Sized, O: Observer<L, B>>(
        &mut self,
        world: &World<L>,
        drv: &B,
        obs: &mut O,
        stop: StopReason,
    ) -> Result<TestResult> {
        if self.since > 0 {
            let r = self.run.record(world, drv, 0.0)?;
            obs.record(&r)?;
        }
        self.limiter.report(&mut self.run.result.warnings);
        if matches!(self.run.coupling, Coupling::Drained) {
            let recs = &self.run.result.records;
            let eps_a: Vec<f64> = recs.iter().map(|r| r.eps_a).collect();
            let eps_v: Vec<f64> = recs.iter().map(|r| r.eps_v).collect();
            if let Some(w) = crate::membrane::volume_runaway_warning(&eps_a, &eps_v) {
                self.run.result.warnings.push(w);
            }
        }
        Ok(self.run.finish(stop))
    }
}

/// [`InertiaPolicy::LimitRate`]: the axial strain rate that keeps `I` at the cap for the
/// current `p'` (the configured rate under any other policy).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RateLimiter {
    nominal: f64,
    /// `d_mean sqrt(rho)` \[m kg^0.5 m^-1.5\]: `I = |rate| scale / sqrt(p')`.
    scale: f64,
    cap: f64,
    active: bool,
    lowered: u64,
    slowest: f64,
}

impl RateLimiter {
    fn new(run: &Runner, nominal: f64, qs: &QuasiStatic) -> Self {
        Self {
            nominal,
            scale: run.d_mean * run.rho.sqrt(),
            cap: qs.max_inertia_number,
            active: qs.policy == InertiaPolicy::LimitRate,
            lowered: 0,
            slowest: nominal.abs(),
        }
    }

    /// The rate to run at with mean effective stress `p_eff` \[Pa\] (`step`, `eps_a` name
    /// the place in the error).
    fn rate_at(&mut self, p_eff: f64, step: u64, eps_a: f64) -> Result<f64> {
        if !self.active {
            return Ok(self.nominal);
        }
        if p_eff.is_nan() || p_eff <= 0.0 {
            return Err(TriaxialError::NotQuasiStatic {
                inertia_number: f64::INFINITY,
                cap: self.cap,
                step,
                axial_strain: eps_a,
            });
        }
        let limit = self.cap * p_eff.sqrt() / self.scale;
        if limit >= self.nominal.abs() {
            return Ok(self.nominal);
        }
        self.lowered += 1;
        self.slowest = self.slowest.min(limit);
        Ok(limit.copysign(self.nominal))
    }

    fn report(&self, warnings: &mut Vec<String>) {
        if self.lowered > 0 {
            warnings.push(format!(
                "strain rate lowered to keep I <= {:e} (InertiaPolicy::LimitRate) on {} steps, down to {:e} 1/s from the configured {:e} 1/s",
                self.cap,
                self.lowered,
                self.slowest,
                self.nominal.abs()
            ));
        }
    }
}

/// Cyclic loading of a consolidated sample (design §10): the top platen's stress servo
/// follows the effective axial target `sigma_c + q(t) - u` with
/// `q(t) = 2 CSR p'_0 sin(2 pi t/T)`, the lateral boundary as in [`run_monotonic`]. Stops
/// at `max_cycles`, at the double-amplitude axial strain (peak to peak within the current
/// or the previous cycle), at `r_u = u/p'_0` or at cavitation
/// ([`StopReason::Cavitation`]), whichever comes first. An axial target below zero
/// (extension beyond a liquefied state) is set to zero and counted in the warnings.
///
/// Errors: as [`run_monotonic`] (a cyclic test ends with [`StopReason::StepBudget`]
/// instead of an error when the budget runs out).
pub fn run_cyclic<L: ContactLaw>(
    world: &mut World<L>,
    boundary: &mut dyn Boundary<L>,
    cfg: &CyclicConfig,
) -> Result<TestResult> {
    cyclic(world, boundary, cfg, &mut NoObserver, None)
}

pub(crate) fn cyclic<L: ContactLaw, B: Boundary<L> + ?Sized, O: Observer<L, B>>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &CyclicConfig,
    obs: &mut O,
    resume: Option<CyclicState>,
) -> Result<TestResult> {
    dem_core::on_worker(|| {
        let mut state = match resume {
            Some(s) => s,
            None => {
                set_test_numerics(
                    world,
                    cfg.time_step_safety,
                    cfg.local_damping,
                    cfg.skin_radii,
                )?;
                CyclicState::start(world, drv, cfg)?
            }
        };
        state
            .drive(world, drv, cfg, obs)
            .map_err(|e| stopped(e, &state.run))
    })
}

/// [`run_cyclic`]'s loop state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct CyclicState {
    run: Runner,
    q_amp: f64,
    s_a0: f64,
    clamped_axial: u64,
    /// Smallest and largest axial strain of the previous and the current cycle (infinite
    /// before the first step of a cycle).
    #[serde(with = "exact::pairs")]
    window: [(f64, f64); 2],
    cycle_index: u64,
    steps: u64,
    since: u64,
}

impl CyclicState {
    /// Checks `cfg`, resets the boundary's strain reference and sets its controls.
    fn start<L: ContactLaw, B: Boundary<L> + ?Sized>(
        world: &World<L>,
        drv: &mut B,
        cfg: &CyclicConfig,
    ) -> Result<Self> {
        check("csr", cfg.csr, cfg.csr > 0.0, "must be > 0")?;
        check("period", cfg.period, cfg.period > 0.0, "must be > 0 [s]")?;
        check(
            "max_cycles",
            cfg.max_cycles,
            cfg.max_cycles > 0.0,
            "must be > 0",
        )?;
        check(
            "max_double_amplitude",
            cfg.max_double_amplitude,
            cfg.max_double_amplitude > 0.0,
            "must be > 0",
        )?;
        check(
            "max_pore_pressure_ratio",
            cfg.max_pore_pressure_ratio,
            cfg.max_pore_pressure_ratio > 0.0,
            "must be > 0",
        )?;
        if cfg.quasi_static.policy == InertiaPolicy::LimitRate {
            return Err(TriaxialError::Unsupported {
                what: "InertiaPolicy::LimitRate in a cyclic test (stress-controlled: the rate follows from the period)",
                alternative: "InertiaPolicy::Warn or Error, and a longer period",
            });
        }
        let name = drv.name();
        let mut run = Runner::new(
            world,
            &mut *drv,
            cfg.cell_pressure,
            &cfg.drainage,
            cfg.records,
            cfg.quasi_static,
            name,
        )?;
        let q_amp = 2.0 * cfg.csr * run.p0;
        run.axial_servo = true;
        // Start from the consolidated stress of the top platen, the one the axial servo
        // controls (AxialControl::Stress), so the first step does not jump. The bottom
        // platen may differ from it (on the membrane by the membrane's share of the axial
        // load and the wall friction); the recorded `q` is the mean of both platens.
        let s_a0 = drv.state().axial_stress_top;
        Ok(Self {
            run,
            q_amp,
            s_a0,
            clamped_axial: 0,
            window: [(f64::INFINITY, f64::NEG_INFINITY); 2],
            cycle_index: 0,
            steps: 0,
            since: 0,
        })
    }

    /// Runs to a stop from wherever the state is (the start, or a resumed checkpoint).
    fn drive<L: ContactLaw, B: Boundary<L> + ?Sized, O: Observer<L, B>>(
        &mut self,
        world: &mut World<L>,
        drv: &mut B,
        cfg: &CyclicConfig,
        obs: &mut O,
    ) -> Result<TestResult> {
        let mut progress = if cfg.progress {
            Progress::new(
                &self.run.result.boundary,
                cfg.max_cycles,
                "cycles",
                Duration::from_secs(2),
            )
            .starting_from((world.time() - self.run.t0) / cfg.period)
        } else {
            Progress::silent()
        };
        if self.run.result.records.is_empty() {
            let r = self.run.record(world, &*drv, 0.0)?;
            obs.record(&r)?;
        }
        let stop = loop {
            let time = world.time() - self.run.t0;
            let cycle = time / cfg.period;
            let s = drv.state();
            let k = cycle.floor() as u64;
            if k > self.cycle_index {
                self.cycle_index = k;
                self.window = [self.window[1], (f64::INFINITY, f64::NEG_INFINITY)];
            }
            let w = &mut self.window[1];
            w.0 = w.0.min(s.axial_strain);
            w.1 = w.1.max(s.axial_strain);
            let da = self
                .window
                .iter()
                .map(|(lo, hi)| if hi >= lo { hi - lo } else { 0.0 })
                .fold(0.0, f64::max);
            let stop = if self.run.u / self.run.p0 >= cfg.max_pore_pressure_ratio {
                Some(StopReason::PorePressureRatio)
            } else if da >= cfg.max_double_amplitude {
                Some(StopReason::DoubleAmplitude)
            } else if cycle >= cfg.max_cycles {
                Some(StopReason::Cycles)
            } else if self.steps >= cfg.max_steps {
                Some(StopReason::StepBudget)
            } else {
                None
            };
            if let Some(stop) = stop {
                break stop;
            }
            let q = self.q_amp * (2.0 * std::f64::consts::PI * cycle).sin();
            // Effective axial target: total sigma_c + q minus u; the consolidated offset
            // (s_a0 - sigma_c, zero after a perfect consolidation) is kept so q starts at 0.
            let mut t = self.run.axial_target(&*drv, self.s_a0 + q)?;
            if t < 0.0 {
                t = 0.0;
                self.clamped_axial += 1;
            }
            drv.set_axial_control(AxialControl::Stress { target: t })?;
            self.run.lateral(&mut *drv)?;
            drv.step(world)?;
            let cavitation = self.run.after_step(world, &*drv)?;
            self.steps += 1;
            self.since += 1;
            if let Some(stop) = cavitation {
                break stop;
            }
            if self.since >= cfg.records.interval {
                self.since = 0;
                let c = (world.time() - self.run.t0) / cfg.period;
                let r = self.run.record(world, &*drv, c)?;
                obs.record(&r)?;
                progress.update(c);
                obs.between(world, &*drv, StateRef::Cyclic(self))?;
            }
        };
        if self.since > 0 {
            let c = (world.time() - self.run.t0) / cfg.period;
            let r = self.run.record(world, &*drv, c)?;
            obs.record(&r)?;
        }
        let mut result = self.run.finish(stop);
        if self.clamped_axial > 0 {
            result.warnings.push(format!(
                "axial effective target clamped to 0 on {} steps (extension beyond liquefaction)",
                self.clamped_axial
            ));
        }
        Ok(result)
    }
}

/// Serde forms that read every `f64` back to the same bits, infinities and NaN included
/// (JSON numbers cannot hold them): such values are written as Rust's `{:?}` text.
mod exact {
    use super::*;
    use serde::{Deserializer, Serializer};

    fn text(x: f64) -> String {
        format!("{x:?}")
    }
    fn parse<E: serde::de::Error>(s: &str) -> std::result::Result<f64, E> {
        s.parse::<f64>()
            .map_err(|_| E::custom(format!("`{s}` is not a number")))
    }

    /// `[(f64, f64); 2]` as text.
    pub(super) mod pairs {
        use super::*;
        pub(crate) fn serialize<S: Serializer>(
            w: &[(f64, f64); 2],
            s: S,
        ) -> std::result::Result<S::Ok, S::Error> {
            let t: Vec<[String; 2]> = w.iter().map(|(a, b)| [text(*a), text(*b)]).collect();
            t.serialize(s)
        }
        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> std::result::Result<[(f64, f64); 2], D::Error> {
            let t: [[String; 2]; 2] = Deserialize::deserialize(d)?;
            Ok([
                (parse(&t[0][0])?, parse(&t[0][1])?),
                (parse(&t[1][0])?, parse(&t[1][1])?),
            ])
        }
    }

    /// A [`TestResult`] with its records as CSV text (exact, `inf` and `NaN` included:
    /// [`crate::read_csv`]) and its largest inertia number as text.
    pub(super) mod result {
        use super::*;

        #[derive(Serialize, Deserialize)]
        struct Form {
            boundary: String,
            records_csv: String,
            stop: StopReason,
            max_inertia_number: String,
            records_above_inertia_cap: usize,
            warnings: Vec<String>,
            vtk: Vec<VtkSnapshot>,
        }

        pub(crate) fn serialize<S: Serializer>(
            r: &TestResult,
            s: S,
        ) -> std::result::Result<S::Ok, S::Error> {
            Form {
                boundary: r.boundary.clone(),
                records_csv: crate::to_csv(&r.records, &[]),
                stop: r.stop,
                max_inertia_number: text(r.max_inertia_number),
                records_above_inertia_cap: r.records_above_inertia_cap,
                warnings: r.warnings.clone(),
                vtk: r.vtk.clone(),
            }
            .serialize(s)
        }
        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> std::result::Result<TestResult, D::Error> {
            let f = Form::deserialize(d)?;
            Ok(TestResult {
                boundary: f.boundary,
                records: crate::read_csv(&f.records_csv)
                    .map_err(|e| serde::de::Error::custom(format!("records: {e}")))?,
                stop: f.stop,
                max_inertia_number: parse(&f.max_inertia_number)?,
                records_above_inertia_cap: f.records_above_inertia_cap,
                warnings: f.warnings,
                vtk: f.vtk,
            })
        }
    }
}
