//! The periodic cell of dem-core, deformed homogeneously by a servo on its lengths.

use crate::boundary::{Boundary, BoundaryKind, BoundaryState};
use crate::common::{
    apply_time_step, check_axial, check_particle_count, sample_scales, servo_speed,
};
use crate::control::{AxialControl, LateralControl, ServoConfig, TimeStepPolicy};
use crate::error::{BoundaryError, Result};
use dem_core::ContactLaw;
use dem_core::{BodyEnergy, Domain, Mat3, Vec3, World};
use granular_stats::Contact;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;

/// Settings of a [`PeriodicBoundary`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicConfig {
    /// Servo settings (speeds are those of the cell faces, `W_a |L_aa|` \[m/s\]).
    pub servo: ServoConfig,
    /// Time-step policy (the cell adds no stiffness; this follows the world's own limit).
    pub time_step: TimeStepPolicy,
    /// Steps between two affine velocity corrections, >= 1. Default 20. The cell's `L` is
    /// updated every step; the particles receive the accumulated change `dL (x - x_c)`
    /// every `affine_interval` steps (in between they follow through their contacts).
    /// Why not every step: dem-core can only change velocities through
    /// `World::particles_mut`, which forces a neighbour rebuild (about ten force
    /// computations' worth on a few hundred grains). 1 = exact homogeneous kinematics.
    pub affine_interval: u32,
}

impl Default for PeriodicConfig {
    fn default() -> Self {
        Self {
            servo: ServoConfig::default(),
            time_step: TimeStepPolicy::Auto,
            affine_interval: 20,
        }
    }
}

/// A homogeneously deformed periodic cell (design §9): dem-core's orthorhombic
/// [`dem_core::PeriodicCell`] with a diagonal velocity gradient `L` \[1/s\] set every step by
/// the controls. The lateral lengths are servo-controlled so that the Love–Weber stress of
/// the contacts equals the target; the axial length follows a strain rate, a stress servo
/// or stays fixed; constant-volume mode scales the lateral lengths so that
/// `det H` stays at its value when the mode was set.
///
/// # Velocity convention
/// dem-core stores *total* velocities (affine part included). When this boundary changes
/// `L` by `dL`, it adds the affine velocity `dL (x - x_c)` to every particle (`x_c` the cell
/// centre) so that the grains follow the new homogeneous deformation at once instead of
/// waiting for a wave from the periodic faces, as periodic DEM codes do. The change is
/// applied before the force computation of the next step.
///
/// Energy: [`Boundary::energy`] reports `work_input = -sum_steps V sigma : L dt` (the
/// macroscopic work of the cell deformation, compression positive stress), no stored or
/// dissipated part (the cell has no contacts of its own). The kinetic energy added by
/// the affine velocity corrections is not booked separately, and dem-core's ledger does
/// not see the work done through the periodic images, so the world's own balance drifts by
/// about this work; it is not tested to close.
///
/// "Top" and "bottom" platen stresses are both the `zz` component of the Love–Weber stress
/// (a periodic cell has no platens).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct PeriodicBoundary<L> {
    #[serde(skip)]
    _law: PhantomData<fn() -> L>,
    cfg: PeriodicConfig,
    n: usize,
    lateral: LateralControl,
    axial: AxialControl,
    /// Reference lengths \[m\].
    ref_size: [f64; 3],
    /// Constant-volume reference: volume \[m^3\] and lateral lengths \[m\].
    cv: Option<(f64, [f64; 2])>,
    /// Current lengths \[m\].
    size: [f64; 3],
    /// Love–Weber stress of the last step \[Pa\], compression positive.
    stress: Mat3,
    /// Affine stiffness per direction \[Pa\].
    k_eq: [f64; 3],
    /// Affine stiffness matrix `K_ab` \[Pa\].
    k_mat: Mat3,
    /// Velocity gradient applied in the world \[1/s\] (diagonal).
    applied: [f64; 3],
    /// Velocity gradient to apply at the next step \[1/s\].
    pending: [f64; 3],
    /// Velocity gradient the particle velocities were last made consistent with \[1/s\].
    affine: [f64; 3],
    /// Steps since the last affine correction.
    since_affine: u32,
    energy: BodyEnergy,
    d_mean: f64,
    rho: f64,
    saturated: bool,
    measured: bool,
    last_rebuild: u64,
    last_step: u64,
    last_pairs: usize,
}

fn diag(l: [f64; 3]) -> Mat3 {
    Mat3::from_diagonal(&Vec3::new(l[0], l[1], l[2]))
}

impl<L: ContactLaw> PeriodicBoundary<L> {
    /// Builds the boundary on the periodic cell of `world`. Controls start as `Fixed` and
    /// the cell's velocity gradient is taken as the current one (it must be diagonal).
    ///
    /// Errors: [`BoundaryError::DomainMismatch`] for an open domain or a non-orthorhombic
    /// cell (off-diagonal `H` or `L`), [`BoundaryError::InvalidParameter`] for a bad servo
    /// setting.
    pub fn new(world: &World<L>, cfg: PeriodicConfig) -> Result<Self> {
        cfg.servo.validate()?;
        if cfg.affine_interval == 0 {
            return Err(BoundaryError::InvalidParameter {
                name: "affine_interval",
                value: 0.0,
                reason: "must be >= 1 step",
            });
        }
        let cell = match world.domain() {
            Domain::Periodic(c) => c,
            Domain::Open => {
                return Err(BoundaryError::DomainMismatch(
                    "PeriodicBoundary needs a periodic domain",
                ))
            }
        };
        let h = cell.h();
        let l = cell.velocity_gradient();
        for a in 0..3 {
            for b in 0..3 {
                if a != b && (h[(a, b)] != 0.0 || l[(a, b)] != 0.0) {
                    return Err(BoundaryError::DomainMismatch(
                        "PeriodicBoundary needs an orthorhombic cell (diagonal H and L)",
                    ));
                }
            }
        }
        let size = [h[(0, 0)], h[(1, 1)], h[(2, 2)]];
        for (a, &w) in size.iter().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(BoundaryError::ZeroSize { axis: a, value: w });
            }
        }
        let (d_mean, rho) = sample_scales(world.particles());
        let applied = [l[(0, 0)], l[(1, 1)], l[(2, 2)]];
        Ok(Self {
            _law: PhantomData,
            cfg,
            n: world.particles().len(),
            lateral: LateralControl::Fixed,
            axial: AxialControl::Fixed,
            ref_size: size,
            cv: None,
            size,
            stress: Mat3::zeros(),
            k_eq: [0.0; 3],
            k_mat: Mat3::zeros(),
            applied,
            pending: applied,
            affine: applied,
            since_affine: 0,
            energy: BodyEnergy::default(),
            d_mean,
            rho,
            saturated: false,
            measured: false,
            last_rebuild: u64::MAX,
            last_step: 0,
            last_pairs: usize::MAX,
        })
    }

    /// Love–Weber stress tensor of the last step \[Pa\], compression positive (force index
    /// first, branch second; symmetric in equilibrium).
    pub fn stress_tensor(&self) -> Mat3 {
        self.stress
    }

    /// Affine equivalent stiffness per direction `(1/V) sum_c K_n (n_a l_a)^2` \[Pa\] (the
    /// diagonal of [`Self::stiffness_matrix`]).
    pub fn equivalent_stiffness(&self) -> [f64; 3] {
        self.k_eq
    }

    /// Affine stiffness matrix `K_ab = (1/V) sum_c K_n (n_a l_a)(n_b l_b)` \[Pa\]: the change
    /// of the normal stresses per unit strain rate of the cell lengths
    /// (`d sigma_aa = -sum_b K_ab L_bb dt`, compression positive), normal springs only.
    pub fn stiffness_matrix(&self) -> Mat3 {
        self.k_mat
    }

    /// Velocity gradient diagonal applied during the last step \[1/s\] (extension positive,
    /// a kinematic rate).
    pub fn velocity_gradient(&self) -> [f64; 3] {
        self.applied
    }

    /// Settings.
    pub fn config(&self) -> &PeriodicConfig {
        &self.cfg
    }

    fn p_ref(&self) -> f64 {
        match self.lateral {
            LateralControl::Stress { target } => target,
            _ => {
                if self.measured {
                    self.stress.trace() / 3.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Applies the pending velocity gradient to the cell, and every `affine_interval`
    /// steps the accumulated affine velocity change to the particles.
    fn apply_pending(&mut self, world: &mut World<L>) -> Result<()> {
        let cell = match world.domain() {
            Domain::Periodic(c) => c.clone(),
            Domain::Open => {
                return Err(BoundaryError::DomainMismatch(
                    "PeriodicBoundary needs a periodic domain",
                ))
            }
        };
        if self.pending != self.applied {
            if let Some(c) = world.periodic_cell_mut() {
                c.set_velocity_gradient(diag(self.pending))?;
            }
            self.applied = self.pending;
        }
        self.since_affine += 1;
        if self.applied == self.affine || self.since_affine < self.cfg.affine_interval {
            return Ok(());
        }
        self.since_affine = 0;
        let dl = Vec3::new(
            self.applied[0] - self.affine[0],
            self.applied[1] - self.affine[1],
            self.applied[2] - self.affine[2],
        );
        let centre = cell.origin() + 0.5 * cell.h() * Vec3::new(1.0, 1.0, 1.0);
        let p = world.particles_mut();
        for i in 0..p.len() {
            if p.fixed[i] || p.prescribed_velocity[i].is_some() {
                continue;
            }
            let d = p.position[i] - centre;
            p.velocity[i] += dl.component_mul(&d);
        }
        self.affine = self.applied;
        Ok(())
    }

    fn measure(&mut self, world: &World<L>) {
        let v = self.size[0] * self.size[1] * self.size[2];
        let law = world.law();
        let p = world.particles();
        let mut s = Mat3::zeros();
        let mut k = Mat3::zeros();
        for c in world.contacts() {
            // Force of i on j is minus the force on i.
            let f = -c.force;
            s += f * c.branch.transpose();
            let kn = law.stiffness(p.radius[c.i], p.radius[c.j]).normal;
            let nl = c.normal.component_mul(&c.branch);
            k += kn * nl * nl.transpose();
        }
        self.stress = s / v;
        self.k_mat = k / v;
        self.k_eq = [k[(0, 0)] / v, k[(1, 1)] / v, k[(2, 2)] / v];
        self.measured = true;
    }

    /// New velocity gradient from this step's stress (measured at the step's start).
    ///
    /// The stress-controlled directions are solved together with the affine stiffness
    /// matrix `K_ab = (1/V) sum_c K_n (n_a l_a)(n_b l_b)` \[Pa\], so that the coupling
    /// between directions (compressing X also loads Y and Z) and the strain rate imposed on
    /// the other directions are accounted for: `sum_b K_ab L_b = alpha (sigma_a -
    /// target_a) / dt` for each servo direction `a`. Without contacts (or a singular `K`)
    /// each direction falls back to the single-face law (moving at the cap when there is
    /// no stiffness at all).
    fn servo(&mut self, dt: f64) {
        let servo = self.cfg.servo;
        let caps = [
            servo.max_lateral_speed / self.size[0],
            servo.max_lateral_speed / self.size[1],
            servo.max_platen_speed / self.size[2],
        ];
        let mut saturated = false;
        let mut l = [0.0; 3];
        let mut targets: [Option<f64>; 3] = [None; 3];
        match self.axial {
            AxialControl::Fixed => {}
            AxialControl::StrainRate { rate, .. } => {
                l[2] = -rate * self.ref_size[2] / self.size[2];
            }
            AxialControl::TrueStrainRate { rate, .. } => l[2] = -rate,
            AxialControl::Stress { target } => targets[2] = Some(target),
        }
        if let LateralControl::Stress { target } = self.lateral {
            targets[0] = Some(target);
            targets[1] = Some(target);
        }
        if targets.iter().any(|t| t.is_some()) {
            let coupled = self.lateral != LateralControl::ConstantVolume;
            let solved = if coupled {
                self.coupled_rates(&targets, &l, dt, servo.alpha)
            } else {
                None
            };
            for a in 0..3 {
                let Some(t) = targets[a] else { continue };
                let v = match solved {
                    Some(x) => x[a],
                    None => {
                        servo_speed(
                            self.stress[(a, a)],
                            t,
                            1.0,
                            self.k_eq[a],
                            dt,
                            servo.alpha,
                            caps[a],
                        )
                        .0
                    }
                };
                if v.abs() > caps[a] {
                    saturated = true;
                    l[a] = caps[a] * v.signum();
                } else {
                    l[a] = v;
                }
            }
        }
        if self.lateral == LateralControl::ConstantVolume {
            let (v0, w0) = self.cv.unwrap_or((
                self.size[0] * self.size[1] * self.size[2],
                [self.size[0], self.size[1]],
            ));
            let h_new = self.size[2] * (1.0 + l[2] * dt);
            let s = (v0 / (w0[0] * w0[1] * h_new)).sqrt();
            for a in 0..2 {
                // Exact target length after the step: W_new = (1 + L dt) W.
                l[a] = (w0[a] * s / self.size[a] - 1.0) / dt;
                if (l[a] * self.size[a]).abs() > servo.max_lateral_speed {
                    saturated = true;
                }
            }
        }
        self.pending = l;
        self.saturated = saturated;
    }

    /// Solves the coupled servo system; `None` when a servo direction has no stiffness or
    /// the system is singular.
    fn coupled_rates(
        &self,
        targets: &[Option<f64>; 3],
        known: &[f64; 3],
        dt: f64,
        alpha: f64,
    ) -> Option<[f64; 3]> {
        let mut m = Mat3::identity();
        let mut rhs = Vec3::new(known[0], known[1], known[2]);
        for a in 0..3 {
            if let Some(t) = targets[a] {
                if self.k_eq[a].is_nan() || self.k_eq[a] <= 0.0 {
                    return None;
                }
                for b in 0..3 {
                    m[(a, b)] = self.k_mat[(a, b)];
                }
                rhs[a] = alpha * (self.stress[(a, a)] - t) / dt;
            }
        }
        let x = m.try_inverse()? * rhs;
        if x.iter().all(|v| v.is_finite()) {
            Some([x[0], x[1], x[2]])
        } else {
            None
        }
    }
}

impl<L: ContactLaw> Boundary<L> for PeriodicBoundary<L> {
    fn kind(&self) -> BoundaryKind {
        BoundaryKind::PeriodicCell
    }

    fn name(&self) -> &'static str {
        "PeriodicCell"
    }

    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()> {
        control.validate()?;
        if control == LateralControl::ConstantVolume {
            if self.lateral != LateralControl::ConstantVolume || self.cv.is_none() {
                let s = self.size;
                self.cv = Some((s[0] * s[1] * s[2], [s[0], s[1]]));
            }
        } else {
            self.cv = None;
        }
        self.lateral = control;
        Ok(())
    }

    fn set_axial_control(&mut self, control: AxialControl) -> Result<()> {
        check_axial(
            &control,
            &self.cfg.servo,
            self.ref_size[2],
            self.d_mean,
            self.rho,
            self.p_ref(),
        )?;
        self.axial = control;
        Ok(())
    }

    fn lateral_control(&self) -> LateralControl {
        self.lateral
    }

    fn axial_control(&self) -> AxialControl {
        self.axial
    }

    fn step(&mut self, world: &mut World<L>) -> Result<()> {
        check_particle_count(self.n, world)?;
        self.apply_pending(world)?;
        let event = world.rebuild_count() != self.last_rebuild
            || world.step_count() < self.last_step
            || world.pairs().len() != self.last_pairs;
        if event || self.cfg.time_step == TimeStepPolicy::Check {
            let limit = world.stable_time_step();
            apply_time_step(world, self.cfg.time_step, limit, event)?;
            self.last_rebuild = world.rebuild_count();
            self.last_pairs = world.pairs().len();
        }
        self.last_step = world.step_count();
        world.compute_forces()?;
        self.measure(world);
        world.integrate()?;
        let dt = world.time_step();
        let v = self.size[0] * self.size[1] * self.size[2];
        // Work of the cell deformation on the specimen (compression positive stress,
        // extension positive L): -V sigma : D dt.
        self.energy.work_input -= v
            * (0..3)
                .map(|a| self.stress[(a, a)] * self.applied[a])
                .sum::<f64>()
            * dt;
        if let Domain::Periodic(c) = world.domain() {
            let h = c.h();
            self.size = [h[(0, 0)], h[(1, 1)], h[(2, 2)]];
        }
        self.servo(dt);
        Ok(())
    }

    fn state(&self) -> BoundaryState {
        let s = self.size;
        let r = self.ref_size;
        let v = s[0] * s[1] * s[2];
        let v0 = r[0] * r[1] * r[2];
        BoundaryState {
            kind: BoundaryKind::PeriodicCell,
            volume: v,
            height: s[2],
            lateral_size: [s[0], s[1]],
            axial_strain: -(s[2] - r[2]) / r[2],
            lateral_strain: [-(s[0] - r[0]) / r[0], -(s[1] - r[1]) / r[1]],
            volumetric_strain: -(v - v0) / v0,
            axial_stress_top: self.stress[(2, 2)],
            axial_stress_bottom: self.stress[(2, 2)],
            lateral_stress: [self.stress[(0, 0)], self.stress[(1, 1)]],
            saturated: self.saturated,
        }
    }

    fn reset_reference(&mut self) {
        self.ref_size = self.size;
    }

    fn stable_time_step(&self, world: &World<L>) -> f64 {
        world.stable_time_step()
    }

    fn boundary_contacts(&self) -> Vec<Contact> {
        Vec::new()
    }

    fn energy(&self) -> BodyEnergy {
        self.energy
    }

    fn specimen_extent(&self, world: &World<L>) -> Option<(Vec3, f64)> {
        match world.domain() {
            Domain::Periodic(c) => Some((c.origin() + 0.5 * c.h().column_sum(), c.widths().min())),
            Domain::Open => None,
        }
    }

    /// The cell's servo strains the whole packing: per axis `V / k_a`, with `k_a` the sum of
    /// the contact normal stiffnesses projected twice on the axis (`k n_a^2 l_a^2`).
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        let p = world.particles();
        let law = world.law();
        let v = self.state().volume;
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
