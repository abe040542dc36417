//! The paper's contact law (Appendix A): linear springs with Coulomb friction and rolling
//! resistance.

use super::{
    check, objective_history, rolling_radius, rolling_spring, spring_with_cap, ContactGeometry,
    ContactHistory, ContactLaw, ContactOutput, Stiffness,
};
use crate::{Error, Vec3};
use serde::{Deserialize, Serialize};

/// How the contact radius `r` of Eq. A2 is chosen in [`RollingResistanceLinear`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactRadius {
    /// `r = R1 + R2` particle–particle, `r = R1` particle–wall/shell: Eq. A2 as printed
    /// (then `K_n = E_mod pi (R1 + R2)` for a pair).
    #[default]
    SumOfRadii,
    /// `r = min(R1, R2)` (PFC's linear-contact deformability convention), `r = R1` against a wall.
    MinRadius,
}

/// The rolling-resistance linear law of the paper's Appendix A (design §2).
///
/// - Normal: `f_n = K_n d`, `K_n = E_mod pi r^2 / (R1 + R2)` (Eq. A1–A2), no tension.
/// - Shear: incremental `f_s = f_s0 + K_s dd_s` (Eq. A3), `K_s = K_n / kn_ks`, the stored
///   `f_s0` carried onto the current tangent plane every step (spin about the normal
///   removed, projected, magnitude kept: objective), Coulomb cap `|f_s| <= mu f_n` (A4).
/// - Rolling: `K_r = K_s R_m^2` (A5), `1/R_m = 1/R1 + 1/R2` (A6, `R_m = R1` for a wall),
///   `dM_r = K_r dtheta_b` with the bend increment only (A8), cap `|M_r| <= mu_r f_n R_m` (A7).
///   With `mu_r == 0` the rolling code is skipped by one branch before any rolling arithmetic.
///
/// As computed each step, with `n` the unit normal from body 1 to body 2, `delta` the
/// overlap, `v_t` the tangential part of body 1's velocity relative to body 2 at the
/// contact point, `Delta theta = (omega_1 - omega_2) dt` the relative rotation increment,
/// and the stored `f_s0`, `M_r0` already carried onto the current tangent plane (the force
/// and moment act on body 1):
///
/// $$ K_n = \frac{E_{mod} \pi r^2}{R_1 + R_2}, \qquad f_n = K_n \delta \ge 0,
/// \qquad \mathbf{F_1} = \mathbf{f_s} - f_n \mathbf{n} $$
///
/// $$ \mathbf{f_s} = \min\left(1, \frac{\mu f_n}{\lvert \mathbf{f_s^{tr}} \rvert}\right)
/// \mathbf{f_s^{tr}}, \qquad \mathbf{f_s^{tr}} = \mathbf{f_{s0}} - K_s \Delta t \mathbf{v_t},
/// \qquad K_s = \frac{K_n}{k_n / k_s} $$
///
/// $$ \mathbf{M_r} = \min\left(1, \frac{\mu_r f_n R_m}{\lvert \mathbf{M_r^{tr}} \rvert}\right)
/// \mathbf{M_r^{tr}}, \qquad \mathbf{M_r^{tr}} = \mathbf{M_{r0}} - K_r \Delta\boldsymbol{\theta_b},
/// \qquad K_r = K_s R_m^2 $$
///
/// $$ \Delta\boldsymbol{\theta_b} = \Delta\boldsymbol{\theta} -
/// (\Delta\boldsymbol{\theta} \cdot \mathbf{n}) \mathbf{n}, \qquad
/// \frac{1}{R_m} = \frac{1}{R_1} + \frac{1}{R_2} $$
///
/// No viscous damping (the paper relies on local damping, design §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollingResistanceLinear {
    /// Normalised modulus E_mod \[Pa\] (paper Table 1: 450 MPa). > 0.
    pub e_mod: f64,
    /// Ratio K_n / K_s \[-\]. ASSUMPTION: the printed Table 1 lost this value; 1.5 is chosen
    /// within the 1–2 range of published Toyoura-sand calibrations. > 0.
    pub kn_ks: f64,
    /// Sliding friction coefficient mu \[-\] (Table 1: 0.6). >= 0.
    pub mu: f64,
    /// Rolling friction coefficient mu_r \[-\] (Table 1: 0.38). >= 0; 0 disables rolling.
    pub mu_r: f64,
    /// Choice of `r` in Eq. A2.
    pub contact_radius: ContactRadius,
}

impl Default for RollingResistanceLinear {
    fn default() -> Self {
        Self {
            e_mod: 450e6,
            kn_ks: 1.5,
            mu: 0.6,
            mu_r: 0.38,
            contact_radius: ContactRadius::SumOfRadii,
        }
    }
}

impl RollingResistanceLinear {
    /// Normal stiffness K_n \[N/m\] of Eq. A2 for radii `r1`, `r2` (`r2 = 0`: wall).
    #[inline(always)]
    pub fn normal_stiffness(&self, r1: f64, r2: f64) -> f64 {
        let r = if r2 > 0.0 {
            match self.contact_radius {
                ContactRadius::SumOfRadii => r1 + r2,
                ContactRadius::MinRadius => r1.min(r2),
            }
        } else {
            r1
        };
        self.e_mod * std::f64::consts::PI * r * r / (r1 + r2)
    }
}

impl ContactLaw for RollingResistanceLinear {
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
        let kn = self.normal_stiffness(g.r1, g.r2);
        let ks = kn / self.kn_ks;
        let fn_mag = kn * g.overlap;
        let n = g.normal;
        let vt = g.rel_velocity - g.rel_velocity.dot(&n) * n;
        let (fs, fdiss, _) = spring_with_cap(
            h.shear_force,
            h.shear_force - ks * g.dt * vt,
            ks,
            self.mu * fn_mag,
        );
        h.shear_force = fs;
        let mut out = ContactOutput {
            force: fs - fn_mag * n,
            moment: Vec3::zeros(),
            normal_force: fn_mag,
            friction_dissipation: fdiss,
            rolling_dissipation: 0.0,
            viscous_dissipation: 0.0,
        };
        if rolling {
            let (m, rdiss) = rolling_spring(h, g, ks, self.mu_r, fn_mag);
            out.moment = m;
            out.rolling_dissipation = rdiss;
        }
        out
    }

    fn stiffness(&self, r1: f64, r2: f64) -> Stiffness {
        let kn = self.normal_stiffness(r1, r2);
        let ks = kn / self.kn_ks;
        let rm = rolling_radius(r1, r2);
        Stiffness {
            normal: kn,
            tangential: ks,
            rolling: if self.mu_r > 0.0 { ks * rm * rm } else { 0.0 },
        }
    }

    fn validate(&self) -> Result<(), Error> {
        check("e_mod", self.e_mod, true)?;
        check("kn_ks", self.kn_ks, true)?;
        check("mu", self.mu, false)?;
        check("mu_r", self.mu_r, false)
    }
}
