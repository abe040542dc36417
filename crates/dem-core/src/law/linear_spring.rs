//! A linear spring-dashpot law with LIGGGHTS' parameters, to compare with that code.

use super::{
    check, objective_history, rolling_radius, rolling_spring, spring_with_cap, ContactGeometry,
    ContactHistory, ContactLaw, ContactOutput, Stiffness,
};
use crate::{Error, Vec3};
use serde::{Deserialize, Serialize};

/// Linear spring with constant stiffnesses (LIGGGHTS `hooke/stiffness` with tangential
/// history), for comparing with LIGGGHTS/LAMMPS on the same parameters.
///
/// - Normal: `f_n = k_n d + gamma_n m_eff v_n` (v_n = approach speed), clamped at >= 0 (no tension).
/// - Shear: incremental spring `k_t` rotated objectively as in [`RollingResistanceLinear`](super::RollingResistanceLinear),
///   capped at `mu f_n`; viscous part `-gamma_t m_eff v_t` added while sticking (dropped
///   while sliding, so the total never exceeds the Coulomb limit).
/// - Rolling: the same bend-only elastic-plastic spring as [`RollingResistanceLinear`](super::RollingResistanceLinear), with
///   `k_r = k_t R_m^2` and cap `mu_r f_n R_m`. This is the stiffness and cap of LIGGGHTS 3.8's
///   `rolling_friction epsd2` (which has no rolling damping either); the accumulation of the
///   rolling rotation (bend increment only, objectively rotated) may differ in detail.
/// - `gamma_n`, `gamma_t` are damping rates per unit effective mass \[1/s\] as in LIGGGHTS
///   `hooke/stiffness` with `viscoelasticity off`: `F_damp = -gamma m_eff v`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSpring {
    /// Normal stiffness \[N/m\], > 0.
    pub k_n: f64,
    /// Tangential stiffness \[N/m\], > 0.
    pub k_t: f64,
    /// Sliding friction coefficient \[-\], >= 0.
    pub mu: f64,
    /// Rolling friction coefficient \[-\], >= 0 (0 disables rolling).
    pub mu_r: f64,
    /// Normal viscous damping rate \[1/s\], >= 0.
    pub gamma_n: f64,
    /// Tangential viscous damping rate \[1/s\], >= 0.
    pub gamma_t: f64,
}

impl LinearSpring {
    /// Parameters of the dense7500 LIGGGHTS benchmark: k_n = 1e6 N/m, k_t = 2.857e5 N/m,
    /// mu = 0.5, mu_r = 0.1, gamma_n = 2e4 1/s, gamma_t = 1e4 1/s.
    pub fn liggghts_benchmark() -> Self {
        Self {
            k_n: 1e6,
            k_t: 2.857e5,
            mu: 0.5,
            mu_r: 0.1,
            gamma_n: 2e4,
            gamma_t: 1e4,
        }
    }
}

impl ContactLaw for LinearSpring {
    fn carries_history(&self) -> bool {
        self.mu != 0.0 || self.mu_r != 0.0
    }

    fn surface_law(&self, mu: f64) -> Self {
        Self {
            mu,
            mu_r: 0.0,
            ..*self
        }
    }

    #[inline(always)]
    fn contact(&self, g: &ContactGeometry, h: &mut ContactHistory) -> ContactOutput {
        self.carry_history(g, h);
        self.contact_carried(g, h)
    }

    #[inline(always)]
    fn carry_history(&self, g: &ContactGeometry, h: &mut ContactHistory) {
        objective_history(h, g, self.mu_r > 0.0);
    }

    #[inline(always)]
    fn contact_carried(&self, g: &ContactGeometry, h: &mut ContactHistory) -> ContactOutput {
        let rolling = self.mu_r > 0.0;
        let n = g.normal;
        let vn = g.rel_velocity.dot(&n);
        let f_el = self.k_n * g.overlap;
        let fn_mag = (f_el + self.gamma_n * g.m_eff * vn).max(0.0);
        let visc_n = (fn_mag - f_el) * vn * g.dt;
        let vt = g.rel_velocity - vn * n;
        let (fs, fdiss, sliding) = spring_with_cap(
            h.shear_force,
            h.shear_force - self.k_t * g.dt * vt,
            self.k_t,
            self.mu * fn_mag,
        );
        h.shear_force = fs;
        let (ft_visc, visc_t) = if sliding || self.gamma_t == 0.0 {
            (Vec3::zeros(), 0.0)
        } else {
            let c = self.gamma_t * g.m_eff;
            (-c * vt, c * vt.norm_squared() * g.dt)
        };
        let mut out = ContactOutput {
            force: fs + ft_visc - fn_mag * n,
            moment: Vec3::zeros(),
            normal_force: fn_mag,
            friction_dissipation: fdiss,
            rolling_dissipation: 0.0,
            viscous_dissipation: visc_n + visc_t,
        };
        if rolling {
            let (m, rdiss) = rolling_spring(h, g, self.k_t, self.mu_r, fn_mag);
            out.moment = m;
            out.rolling_dissipation = rdiss;
        }
        out
    }

    fn stiffness(&self, r1: f64, r2: f64) -> Stiffness {
        let rm = rolling_radius(r1, r2);
        Stiffness {
            normal: self.k_n,
            tangential: self.k_t,
            rolling: if self.mu_r > 0.0 {
                self.k_t * rm * rm
            } else {
                0.0
            },
        }
    }

    fn validate(&self) -> Result<(), Error> {
        check("k_n", self.k_n, true)?;
        check("k_t", self.k_t, true)?;
        check("mu", self.mu, false)?;
        check("mu_r", self.mu_r, false)?;
        check("gamma_n", self.gamma_n, false)?;
        check("gamma_t", self.gamma_t, false)
    }
}
