//! Every setting triaxial uses for the FlexibleMembrane boundary (SPEC §4.3, §4.8), in one
//! serialisable struct, and the one place where they become a
//! [`boundary_conditions::FlexibleMembraneConfig`].
//!
//! The defaults are the recipe that consolidates a few hundred grains under the membrane
//! in boundary-conditions' own tests (`tests/flexible_membrane.rs`): latex of the default
//! material, mass scaled by 1e4, mass-proportional damping 2e5 1/s, frictionless
//! grain–membrane contact; the mesh is finer around than there (see `edge_diameters`).
//! The membrane model is still being improved in boundary-conditions, so these numbers
//! are expected to change; everything that depends on them goes through
//! [`MembraneSettings::boundary_config`].
//!
//! # Known defects of the membrane with these settings (measured, not fixed here)
//! * The Love–Weber lateral stress of the grains is about 20 % below the cell pressure
//!   after consolidation (boundary-conditions' test).
//! * While shearing, the mass-proportional damping acts as an extra viscous confinement:
//!   its force per membrane area is `alpha rho t mass_scale v_r` = 2e5 x 950 x 3e-4 x 1e4
//!   = 5.7e8 Pa s/m times the radial node speed `v_r`; at the paper's rate (I = 1e-4) on a
//!   10 cm sample `v_r` is about 1.6e-3 m/s, i.e. about 900 kPa on top of a 400 kPa cell
//!   pressure. Measured on a 250-grain sample at 100 kPa, 3 % axial strain, I = 2e-4:
//!   `q/p0` = 5.4 with these settings, 2.3 with damping 2e4 1/s plus local damping 0.7,
//!   0.59 in the periodic cell (damping 2e3 1/s plus local 0.7 did not consolidate).
//!   Deviators on the membrane are therefore far too high until boundary-conditions damps
//!   the membrane relative to the grains (or without mass scaling).

use crate::error::{check, Result};
use boundary_conditions::{FlexibleMembraneConfig, ServoConfig};
use cst_membrane::MembraneConfig;
use serde::{Deserialize, Serialize};

/// Membrane settings of a sample on the FlexibleMembrane boundary (serde; part of
/// [`crate::SampleSpec`]). Lengths are given relative to the mean grain diameter `d_mean`
/// so that one setting serves every scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MembraneSettings {
    /// Membrane material, damping and mass scaling (cst-membrane). Default: latex
    /// (cst-membrane's default material), `damping` 2e5 1/s, `mass_scale` 1e4.
    /// Why: with mass scaling 1e4 the node–contact time-step limit is about the grains'
    /// (dem-fem-coupling's binding docs); 2e5 1/s is about a fifth of critical for a node on
    /// one grain contact, and with 1e3 1/s the nodes ring against the grains and the
    /// consolidation does not converge (measured in boundary-conditions' tests).
    pub membrane: MembraneConfig,
    /// Local non-viscous damping of the membrane nodes in \[0, 1) (default 0, off; see
    /// [`FlexibleMembraneConfig::membrane_local_damping`], not validated there yet).
    pub local_damping: f64,
    /// Element edge around the circumference in mean grain diameters \[-\], > 0 (default
    /// 0.5, about the smallest grain of the scaled Toyoura grading). Why not 1.0 (the
    /// coarsest mesh boundary-conditions tested at rest): on the 400-grain
    /// `drained_compare` sample a grain passed through that mesh at 8.5 % axial strain
    /// (measured); with 0.5 the run reached 10 %.
    pub edge_diameters: f64,
    /// Height of one row of elements along the axis in mean grain diameters \[-\], > 0
    /// (default 0.5). The first row of triangles hands about half of its pressure to the
    /// clamped ring (the platen), so a lateral stress fraction of about row height / H
    /// never reaches the grains (15 % with square cells of one grain diameter on a 4.5 cm
    /// sample, measured in boundary-conditions); 0.5 d on the 10–15 cm samples of the
    /// examples is about 3–6 % of H. Finer rows cost time: the grain–membrane contact
    /// search dominates the step (dem-fem-coupling bench).
    pub row_diameters: f64,
    /// Sliding friction grain–membrane \[-\], >= 0 (default 0: with 0.3 the consolidation
    /// under the membrane ended with the bottom platen 40–45 % below the top one,
    /// measured in boundary-conditions).
    pub membrane_friction: f64,
    /// Sliding friction grain–platen while shearing \[-\], >= 0; `None` (default): the
    /// shearing friction `shear_law.mu` of the sample (rough platens, as in the paper's
    /// laboratory set-up). During the rigid-cylinder compaction the platens have the
    /// preparation friction.
    pub platen_friction: Option<f64>,
    /// Relative tolerance on the platen stresses at the end of the consolidation under the
    /// membrane \[-\], > 0 (default 0.1). The lateral stress is the cell pressure exactly;
    /// the platens carry the grains' load, which the membrane's pull on the clamped rings
    /// keeps a few percent from it (measured 94 vs 100 kPa in boundary-conditions' test).
    pub stress_tolerance: f64,
    /// Step budget of the consolidation under the membrane (default 200 000).
    pub max_steps: u64,
}

impl Default for MembraneSettings {
    fn default() -> Self {
        Self {
            membrane: MembraneConfig {
                damping: 2e5,
                mass_scale: 1e4,
                ..Default::default()
            },
            local_damping: 0.0,
            edge_diameters: 0.5,
            row_diameters: 0.5,
            membrane_friction: 0.0,
            platen_friction: None,
            stress_tolerance: 0.1,
            max_steps: 200_000,
        }
    }
}

impl MembraneSettings {
    /// Checks every number. Errors: [`crate::TriaxialError::InvalidParameter`] naming the
    /// field (the membrane material is checked by boundary-conditions when the membrane is
    /// built, its error names the field).
    pub fn validate(&self) -> Result<()> {
        check(
            "membrane.local_damping",
            self.local_damping,
            (0.0..1.0).contains(&self.local_damping),
            "must be in [0, 1)",
        )?;
        check(
            "membrane.edge_diameters",
            self.edge_diameters,
            self.edge_diameters > 0.0,
            "must be > 0 [mean grain diameters]",
        )?;
        check(
            "membrane.row_diameters",
            self.row_diameters,
            self.row_diameters > 0.0,
            "must be > 0 [mean grain diameters]",
        )?;
        check(
            "membrane.membrane_friction",
            self.membrane_friction,
            self.membrane_friction >= 0.0,
            "must be >= 0",
        )?;
        if let Some(mu) = self.platen_friction {
            check(
                "membrane.platen_friction",
                mu,
                mu >= 0.0,
                "must be >= 0 (or absent: the shearing friction)",
            )?;
        }
        check(
            "membrane.stress_tolerance",
            self.stress_tolerance,
            self.stress_tolerance > 0.0,
            "must be > 0",
        )?;
        Ok(())
    }

    /// Elements around (`n_circ`, >= 3) and along (`n_axial`, >= 1) for a membrane of
    /// radius `radius` and height `height` around grains of mean diameter `d_mean` \[m\].
    pub fn mesh(&self, radius: f64, height: f64, d_mean: f64) -> (usize, usize) {
        let n_circ = (2.0 * std::f64::consts::PI * radius / (self.edge_diameters * d_mean))
            .round()
            .max(3.0) as usize;
        let n_axial = (height / (self.row_diameters * d_mean)).ceil().max(1.0) as usize;
        (n_circ, n_axial)
    }

    /// The boundary's configuration for a specimen of radius `radius` between `z_bottom` and
    /// `z_top` \[m\] around grains of mean diameter `d_mean` \[m\], with grain–platen friction
    /// `platen_friction` and the servo `servo`: `FlexibleMembraneConfig::new` and then this
    /// struct's fields (fields the boundary adds later keep its defaults).
    pub fn boundary_config(
        &self,
        radius: f64,
        z_bottom: f64,
        z_top: f64,
        d_mean: f64,
        platen_friction: f64,
        servo: ServoConfig,
    ) -> FlexibleMembraneConfig {
        let (n_circ, n_axial) = self.mesh(radius, z_top - z_bottom, d_mean);
        let mut c = FlexibleMembraneConfig::new(radius, z_bottom, z_top, n_circ);
        c.n_axial = Some(n_axial);
        c.membrane = self.membrane;
        c.membrane_local_damping = self.local_damping;
        c.membrane_friction = self.membrane_friction;
        c.platen_friction = platen_friction;
        c.servo = servo;
        c
    }
}
