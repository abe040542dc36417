//! Test protocols on any [`Boundary`] (SPEC §4.6, §4.9): drained and undrained monotonic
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
    particle_contacts, AxialControl, Boundary, BoundaryKind, LateralControl, SurfaceLaw,
};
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

/// Quasi-static validity check (SPEC §4.2, paper 3.1).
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
    /// compliance. Measured: on a 300-grain periodic sample at 100 kPa, K_f = 2e8 Pa, the
    /// pore pressure drifted to about -600 kPa (a cavitation error) within 0.2 % axial
    /// strain, while the boundary source gave u = K_f/n eps_v within 0.02 %. Use it to
    /// compare traces, with a back pressure, and check the records.
    StrainFit,
}

/// Drainage condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "drainage", rename_all = "snake_case")]
pub enum Drainage {
    /// Volume free, `u = 0`, lateral effective stress = `sigma_c`.
    Drained,
    /// Pore pressure from undrained-biot: `du = (K_f/n) alpha d eps_v` (SPEC §4.6).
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
}

impl MonotonicConfig {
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
    /// FlexibleMembrane samples run through [`crate::PreparedSample`]: the membrane mesh at
    /// the same instant as legacy VTK text ([`crate::vtk::mesh_vtk`]: node positions \[m\],
    /// triangles, nodal `displacement` from the membrane's stress-free reference \[m\]).
    /// `None` for the other boundaries (and for a membrane driven through the
    /// `dyn Boundary` functions, which cannot see the mesh).
    #[serde(default)]
    pub membrane: Option<String>,
}

/// What a protocol needs of a boundary beyond [`Boundary`]: the membrane mesh for VTK
/// snapshots, when there is one.
pub(crate) trait Driven<L: SurfaceLaw> {
    fn dyn_mut(&mut self) -> &mut dyn Boundary<L>;
    fn dyn_ref(&self) -> &dyn Boundary<L>;
    /// Legacy VTK text of the membrane mesh, `None` without a membrane.
    fn membrane_vtk(&self, title: &str) -> Result<Option<String>>;
    /// Void ratio in the specimen's 95 % measurement sphere \[-\], NaN when the boundary
    /// does not say where its specimen is (a bare `dyn Boundary`).
    fn sphere_void_ratio(&self, world: &World<L>) -> Result<f64>;
}

impl<L: SurfaceLaw> Driven<L> for dyn Boundary<L> + '_ {
    fn dyn_mut(&mut self) -> &mut dyn Boundary<L> {
        self
    }
    fn dyn_ref(&self) -> &dyn Boundary<L> {
        self
    }
    fn membrane_vtk(&self, _title: &str) -> Result<Option<String>> {
        Ok(None)
    }
    fn sphere_void_ratio(&self, _world: &World<L>) -> Result<f64> {
        Ok(f64::NAN)
    }
}

impl Driven<crate::sample::Law> for crate::SampleBoundary {
    fn dyn_mut(&mut self) -> &mut dyn Boundary<crate::sample::Law> {
        self.as_dyn_mut()
    }
    fn dyn_ref(&self) -> &dyn Boundary<crate::sample::Law> {
        self.as_dyn()
    }
    fn membrane_vtk(&self, title: &str) -> Result<Option<String>> {
        let Some(m) = self.membrane().and_then(|b| b.membrane()) else {
            return Ok(None);
        };
        let arr = |v: &[Vec3]| v.iter().map(|x| [x.x, x.y, x.z]).collect::<Vec<_>>();
        let nodes = arr(m.positions());
        let disp: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .zip(m.reference_positions())
            .map(|(x, x0)| [x.x - x0.x, x.y - x0.y, x.z - x0.z])
            .collect();
        crate::vtk::mesh_vtk(title, &nodes, m.triangles(), &[("displacement", &disp)]).map(Some)
    }
    fn sphere_void_ratio(&self, world: &World<crate::sample::Law>) -> Result<f64> {
        Ok(crate::sample::porosity_in_measurement_sphere(world, self)?.void_ratio)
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

enum Coupling {
    Drained,
    Biot {
        pore: Option<PorePressure<FluidModel>>,
        source: VolumeSource,
    },
    ConstantVolume,
}

/// Shared machinery of the protocols.
struct Runner {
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
    result: TestResult,
    clamped: u64,
}

/// Volume of the convex hull of the grain centres \[m^3\] on an open domain, `None` in a
/// periodic cell.
fn centre_hull_volume<L: SurfaceLaw>(world: &World<L>) -> Result<Option<f64>> {
    match world.domain() {
        Domain::Open => Ok(Some(granular_stats::convex_hull_volume(
            &world.particles().position,
        )?)),
        Domain::Periodic(_) => Ok(None),
    }
}

/// Servo compliances `[lateral, axial]` \[1/Pa\]: volumetric strain per unit effective-stress
/// correction of the lateral servo (both directions) and of the axial (top platen) servo,
/// from the contact stiffness the boundary's servo uses.
fn servo_compliance<L: SurfaceLaw>(world: &World<L>, b: &dyn Boundary<L>) -> [f64; 2] {
    let p = world.particles();
    let law = world.law();
    let s = b.state();
    match b.kind() {
        BoundaryKind::RigidBox => {
            let n = p.len();
            let mut k = [0.0; 6];
            for c in b.boundary_contacts() {
                let w = c.j - n;
                if w < 6 {
                    k[w] += law.stiffness(p.radius[c.i], 0.0).normal;
                }
            }
            let (wx, wy, h) = (s.lateral_size[0], s.lateral_size[1], s.height);
            let area = [wy * h, wx * h];
            let width = [wx, wy];
            let lat = (0..2)
                .map(|a| {
                    let ka = 0.5 * (k[2 * a] + k[2 * a + 1]);
                    if ka > 0.0 {
                        2.0 * area[a] / (ka * width[a])
                    } else {
                        0.0
                    }
                })
                .sum();
            // Only the top platen (wall 5) moves.
            let ax = if k[5] > 0.0 {
                wx * wy / (k[5] * h)
            } else {
                0.0
            };
            [lat, ax]
        }
        BoundaryKind::FlexibleMembrane => {
            // The cell pressure is a load on the membrane, not a servo: the lateral target
            // is applied as given, whatever the fluid. The top platen (j = n + 1) is a
            // stress servo in cyclic tests: dz = dsigma A / k, d eps_v = dz / H.
            let n = p.len();
            let k: f64 = b
                .boundary_contacts()
                .iter()
                .filter(|c| c.j == n + 1)
                .map(|c| law.stiffness(p.radius[c.i], 0.0).normal)
                .sum();
            let area = s.volume / s.height;
            let ax = if k > 0.0 { area / (k * s.height) } else { 0.0 };
            [0.0, ax]
        }
        _ => {
            let v = s.volume;
            let mut k = [0.0; 3];
            for c in world.contacts() {
                let kn = law.stiffness(p.radius[c.i], p.radius[c.j]).normal;
                for (a, ka) in k.iter_mut().enumerate() {
                    let nl = c.normal[a] * c.branch[a];
                    *ka += kn * nl * nl;
                }
            }
            let c = k.map(|ka| if ka > 0.0 { v / ka } else { 0.0 });
            [c[0] + c[1], c[2]]
        }
    }
}

fn mean_scales(world: &World<impl dem_core::ContactLaw>) -> (f64, f64, f64) {
    let p = world.particles();
    let n = p.len().max(1) as f64;
    let d = p.radius.iter().map(|r| 2.0 * r).sum::<f64>() / n;
    let vs: f64 = p
        .radius
        .iter()
        .map(|&r| granular_stats::sphere_volume(r))
        .sum();
    let m: f64 = p.mass.iter().sum();
    (d, m / vs, vs)
}

impl Runner {
    fn new<L: SurfaceLaw>(
        world: &World<L>,
        b: &mut dyn Boundary<L>,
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
        if b.kind() == BoundaryKind::FlexibleMembrane && *drainage == Drainage::ConstantVolume {
            return Err(TriaxialError::Unsupported {
                what: "Drainage::ConstantVolume on the FlexibleMembrane",
                alternative: "a membrane cannot hold its volume; use Drainage::Biot with a stiff fluid (e.g. Fluid::Constant { bulk_modulus: 2e9 }), or a RigidBox / PeriodicCell for the constant-volume test",
            });
        }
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
        r.compliance = servo_compliance(world, b);
        match r.coupling {
            Coupling::ConstantVolume => b.set_lateral_control(LateralControl::ConstantVolume)?,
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
    fn axial_target<L: SurfaceLaw>(&self, b: &dyn Boundary<L>, total: f64) -> Result<f64> {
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
    fn lateral<L: SurfaceLaw>(&mut self, b: &mut dyn Boundary<L>) -> Result<()> {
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

    /// After a step: strain fit, pore pressure.
    fn after_step<L: SurfaceLaw>(&mut self, world: &World<L>, b: &dyn Boundary<L>) -> Result<()> {
        self.since_fit += 1;
        let fitted = if self.since_fit >= self.rec.fit_interval {
            let p = world.particles();
            let dt = world.time_step() * self.since_fit as f64;
            self.acc
                .add_particles(&p.position, &p.velocity, dt, &StrainFitConfig::default())?;
            self.since_fit = 0;
            if matches!(self.coupling, Coupling::Biot { pore: Some(_), .. }) {
                self.compliance = servo_compliance(world, b);
            }
            true
        } else {
            false
        };
        if matches!(self.coupling, Coupling::Drained) {
            return Ok(());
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
                    match source {
                        VolumeSource::Boundary => {
                            pore.update_to_strain(s.volumetric_strain, n)?;
                        }
                        VolumeSource::StrainFit => {
                            if fitted {
                                pore.update_to_strain(self.acc.volumetric_strain(), n)?;
                            }
                        }
                    }
                    self.u = pore.excess_pressure();
                }
            }
        }
        Ok(())
    }

    fn record<L: SurfaceLaw, B: Driven<L> + ?Sized>(
        &mut self,
        world: &World<L>,
        drv: &B,
        cycle: f64,
    ) -> Result<Record> {
        let b = drv.dyn_ref();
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
                AxialControl::StrainRate { rate, .. } => rate,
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
            void_ratio_sphere: drv.sphere_void_ratio(world)?,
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

    fn vtk<L: SurfaceLaw, B: Driven<L> + ?Sized>(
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
        let membrane = drv.membrane_vtk(&format!("{title} membrane"))?;
        self.result.vtk.push(VtkSnapshot {
            axial_strain: eps_a,
            step: world.step_count(),
            text,
            membrane,
        });
        Ok(())
    }

    fn finish(mut self, stop: StopReason) -> TestResult {
        if self.result.records_above_inertia_cap > 0 {
            self.result.warnings.push(format!(
                "{} of {} records above the quasi-static cap I <= {:e} (max {:e})",
                self.result.records_above_inertia_cap,
                self.result.records.len(),
                self.qs.max_inertia_number,
                self.result.max_inertia_number
            ));
        }
        if self.clamped > 0 {
            self.result.warnings.push(format!(
                "lateral effective target clamped to 0 on {} steps (u >= sigma_c: liquefied)",
                self.clamped
            ));
        }
        self.result.stop = stop;
        self.result
    }
}

/// Drained or undrained monotonic compression of a consolidated sample (SPEC §4.9):
/// the top platen moves at `axial_strain_rate` until `target_axial_strain`; the lateral
/// boundary holds `sigma_c - u` (drained: `sigma_c`) or the volume. The boundary's strain
/// reference is reset at the start.
///
/// The quasi-static check: the rate's inertia number at `p'_0` is checked before the run
/// and each record's (from the measured axial rate and p') after; above the cap the policy
/// decides (the boundary's own check is bypassed with `allow_dynamic`, this one replaces it).
///
/// Deterministic: the same bits with any number of rayon threads (tested).
///
/// Errors: invalid config ([`TriaxialError::InvalidParameter`]),
/// [`TriaxialError::NotQuasiStatic`] under [`InertiaPolicy::Error`],
/// [`TriaxialError::StepBudget`], [`TriaxialError::Unsupported`] for a constant-volume test on the membrane, and errors
/// of the boundary, engine, measurements or pore-pressure model.
pub fn run_monotonic<L: SurfaceLaw>(
    world: &mut World<L>,
    boundary: &mut dyn Boundary<L>,
    cfg: &MonotonicConfig,
) -> Result<TestResult> {
    monotonic(world, boundary, cfg)
}

pub(crate) fn monotonic<L: SurfaceLaw, B: Driven<L> + Send + ?Sized>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &MonotonicConfig,
) -> Result<TestResult> {
    dem_core::on_worker(|| monotonic_on_worker(world, drv, cfg))
}

fn monotonic_on_worker<L: SurfaceLaw, B: Driven<L> + ?Sized>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &MonotonicConfig,
) -> Result<TestResult> {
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
    let name = drv.dyn_ref().name();
    let mut run = Runner::new(
        world,
        drv.dyn_mut(),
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
    let mut current = limiter.rate_at(run.p0, world.step_count(), 0.0)?;
    drv.dyn_mut().set_axial_control(AxialControl::StrainRate {
        rate: current,
        allow_dynamic: true,
    })?;
    let mut progress = if cfg.progress {
        Progress::new(name, target, "eps_a", Duration::from_secs(2))
    } else {
        Progress::silent()
    };
    let mut vtk_at: Vec<f64> = cfg.vtk_at.clone();
    vtk_at.sort_by(f64::total_cmp);
    let mut next_vtk = 0;
    run.record(world, &*drv, 0.0)?;
    let mut steps = 0u64;
    let mut since = 0u64;
    loop {
        let eps = drv.dyn_ref().state().axial_strain;
        while next_vtk < vtk_at.len() && eps.abs() >= vtk_at[next_vtk].abs() {
            run.vtk(world, eps, drv)?;
            next_vtk += 1;
        }
        if eps.abs() >= target.abs() {
            if since > 0 {
                run.record(world, &*drv, 0.0)?;
            }
            limiter.report(&mut run.result.warnings);
            return Ok(run.finish(StopReason::TargetStrain));
        }
        if steps >= cfg.max_steps {
            return Err(TriaxialError::StepBudget {
                max_steps: cfg.max_steps,
                axial_strain: eps,
            });
        }
        run.lateral(drv.dyn_mut())?;
        drv.dyn_mut().step(world)?;
        run.after_step(world, drv.dyn_ref())?;
        steps += 1;
        since += 1;
        if since >= cfg.records.interval {
            since = 0;
            let r = run.record(world, &*drv, 0.0)?;
            progress.update(r.eps_a);
        }
        if limiter.active {
            let s = drv.dyn_ref().state();
            let next = limiter.rate_at(s.mean_stress(), world.step_count(), s.axial_strain)?;
            if next != current {
                current = next;
                drv.dyn_mut().set_axial_control(AxialControl::StrainRate {
                    rate: current,
                    allow_dynamic: true,
                })?;
            }
        }
    }
}

/// [`InertiaPolicy::LimitRate`]: the axial strain rate that keeps `I` at the cap for the
/// current `p'` (the configured rate under any other policy).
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

/// Cyclic loading of a consolidated sample (SPEC §4.9): the top platen's stress servo
/// follows the effective axial target `sigma_c + q(t) - u` with
/// `q(t) = 2 CSR p'_0 sin(2 pi t/T)`, the lateral boundary as in [`run_monotonic`]. Stops
/// at `max_cycles`, at the double-amplitude axial strain (peak to peak within the current
/// or the previous cycle) or at `r_u = u/p'_0`, whichever comes first. An axial target below
/// zero (extension beyond a liquefied state) is set to zero and counted in the warnings.
///
/// Errors: as [`run_monotonic`] (a cyclic test ends with [`StopReason::StepBudget`]
/// instead of an error when the budget runs out).
pub fn run_cyclic<L: SurfaceLaw>(
    world: &mut World<L>,
    boundary: &mut dyn Boundary<L>,
    cfg: &CyclicConfig,
) -> Result<TestResult> {
    cyclic(world, boundary, cfg)
}

pub(crate) fn cyclic<L: SurfaceLaw, B: Driven<L> + Send + ?Sized>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &CyclicConfig,
) -> Result<TestResult> {
    dem_core::on_worker(|| cyclic_on_worker(world, drv, cfg))
}

fn cyclic_on_worker<L: SurfaceLaw, B: Driven<L> + ?Sized>(
    world: &mut World<L>,
    drv: &mut B,
    cfg: &CyclicConfig,
) -> Result<TestResult> {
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
    let name = drv.dyn_ref().name();
    let mut run = Runner::new(
        world,
        drv.dyn_mut(),
        cfg.cell_pressure,
        &cfg.drainage,
        cfg.records,
        cfg.quasi_static,
        name,
    )?;
    let q_amp = 2.0 * cfg.csr * run.p0;
    run.axial_servo = true;
    let mut progress = if cfg.progress {
        Progress::new(name, cfg.max_cycles, "cycles", Duration::from_secs(2))
    } else {
        Progress::silent()
    };
    // Start from the consolidated stress of the top platen, the one the axial servo
    // controls (AxialControl::Stress), so the first step does not jump. The bottom platen
    // may differ from it (on the membrane by the membrane's share of the axial load and the
    // wall friction); the recorded `q` is the mean of both platens.
    let s_a0 = drv.dyn_ref().state().axial_stress_top;
    let mut clamped_axial = 0u64;
    let mut window = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    let mut cycle_index = 0u64;
    run.record(world, &*drv, 0.0)?;
    let mut steps = 0u64;
    let mut since = 0u64;
    let stop = loop {
        let time = world.time() - run.t0;
        let cycle = time / cfg.period;
        let s = drv.dyn_ref().state();
        let k = cycle.floor() as u64;
        if k > cycle_index {
            cycle_index = k;
            window = [window[1], (f64::INFINITY, f64::NEG_INFINITY)];
        }
        let w = &mut window[1];
        w.0 = w.0.min(s.axial_strain);
        w.1 = w.1.max(s.axial_strain);
        let da = window
            .iter()
            .map(|(lo, hi)| if hi >= lo { hi - lo } else { 0.0 })
            .fold(0.0, f64::max);
        let stop = if run.u / run.p0 >= cfg.max_pore_pressure_ratio {
            Some(StopReason::PorePressureRatio)
        } else if da >= cfg.max_double_amplitude {
            Some(StopReason::DoubleAmplitude)
        } else if cycle >= cfg.max_cycles {
            Some(StopReason::Cycles)
        } else if steps >= cfg.max_steps {
            Some(StopReason::StepBudget)
        } else {
            None
        };
        if let Some(stop) = stop {
            if since > 0 {
                run.record(world, &*drv, cycle)?;
            }
            break stop;
        }
        let q = q_amp * (2.0 * std::f64::consts::PI * cycle).sin();
        // Effective axial target: total sigma_c + q minus u; the consolidated offset
        // (s_a0 - sigma_c, zero after a perfect consolidation) is kept so q starts at 0.
        let mut t = run.axial_target(drv.dyn_ref(), s_a0 + q)?;
        if t < 0.0 {
            t = 0.0;
            clamped_axial += 1;
        }
        drv.dyn_mut()
            .set_axial_control(AxialControl::Stress { target: t })?;
        run.lateral(drv.dyn_mut())?;
        drv.dyn_mut().step(world)?;
        run.after_step(world, drv.dyn_ref())?;
        steps += 1;
        since += 1;
        if since >= cfg.records.interval {
            since = 0;
            let c = (world.time() - run.t0) / cfg.period;
            run.record(world, &*drv, c)?;
            progress.update(c);
        }
    };
    let mut result = run.finish(stop);
    if clamped_axial > 0 {
        result.warnings.push(format!(
            "axial effective target clamped to 0 on {clamped_axial} steps (extension beyond liquefaction)"
        ));
    }
    Ok(result)
}
