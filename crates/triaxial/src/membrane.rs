//! Every setting triaxial uses for the FlexibleMembrane boundary (design §4, §4.8), in one
//! serialisable struct, and the one place where they become a
//! [`boundary_conditions::FlexibleMembraneConfig`].
//!
//! The defaults are boundary-conditions' quasi-static membrane recipe, the one its own
//! tests validate (`tests/flexible_membrane.rs` bounds the Love–Weber lateral stress of the
//! grains against the cell pressure and the platen stresses after consolidation; measured
//! figures: docs/performance.md, "Membrane knobs" and "Figures moved from the API docs
//! (issue 18)"): latex of
//! the default material, mass scale and mass-proportional damping derived from the grains
//! by [`FlexibleMembrane::quasi_static_membrane`] with damping ratio 0.025, the contact
//! patch angle of [`FlexibleMembraneConfig::new`] (0.1 rad), frictionless grain–membrane
//! contact; the mesh is set in grain diameters (see `edge_diameters`, `row_diameters`).
//! Everything that depends on these numbers goes through
//! [`MembraneSettings::boundary_config`].
//!
//! # Membrane penetration
//! The default latex (E = 1.4 MPa, t = 0.3 mm) on grains of a few millimetres is far more
//! compliant relative to the grain size than a laboratory membrane on Toyoura sand
//! (boundary-conditions' module docs: `p s / (E t)` about 1.4 for 6 mm grains at 100 kPa,
//! about 0.05 in the laboratory), so the membrane creeps into the surface voids and the
//! volume from Eq. 8 includes that creep. Scale `membrane.material.thickness` with the
//! grain size to compare with a laboratory test.

use crate::error::{check, Result};
use boundary_conditions::{FlexibleMembrane, FlexibleMembraneConfig, NodeMassScaling, ServoConfig};
use cst_membrane::MembraneConfig;
use dem_core::{ContactLaw, World};
use serde::{Deserialize, Serialize};

/// The membrane element edge at which the mesh was measured to let a grain through
/// (`edge_diameters`, mean grain diameters) \[-\]: on the 400-grain `drained_compare` sample
/// a grain passed through a mesh of edge 1.0 d at 8.5 % axial strain, where 0.5 d held to
/// 10 % (docs/user-guide.md, "The flexible membrane (paper set-up)"). Settings must stay
/// below it.
pub const MAX_EDGE_DIAMETERS: f64 = 1.0;

/// The membrane penetration number ([`MembraneSettings::penetration_number`]) above which
/// the default latex was seen to fold through itself in a drained test at the paper's
/// I = 1e-4 \[-\]: the 2,000-grain sample of the paper's specimen (19.0) folded at 6.8 %
/// axial strain, the 7,500-grain one (12.2) ran to 15 % and the 560-grain default scene
/// (14.5) to 5 % (docs/speed-accuracy.md, "The membrane's edge"). The edge depends on the
/// scene, so a sample above it is warned about ([`penetration_warning`]), not refused.
pub const FOLD_PENETRATION_NUMBER: f64 = 15.0;

/// The warning for a membrane sample of penetration number `pi` \[-\] above
/// [`FOLD_PENETRATION_NUMBER`], or `None`.
///
/// ```
/// use triaxial::membrane::penetration_warning;
/// assert!(penetration_warning(12.2).is_none());
/// assert!(penetration_warning(19.0).unwrap().contains("19.0"));
/// ```
pub fn penetration_warning(pi: f64) -> Option<String> {
    (pi > FOLD_PENETRATION_NUMBER).then(|| {
        format!(
            "warning: membrane penetration number {pi:.1} is above 15, where the default latex \
             folded through itself in a drained test at I = 1e-4 (19.0 folded at 6.8 % axial \
             strain; 12.2 ran to 15 %): expect BoundaryError::MembraneCollapsed at large \
             strains; a thicker membrane (membrane.membrane.material.thickness) or more, \
             smaller grains lower it"
        )
    })
}

/// The ratio of the boundary volume's contraction to the axial strain, over
/// [`VOLUME_RUNAWAY_WINDOW`] of axial strain, above which a drained test's volume is not the
/// sample's \[-\]. At constant cell pressure a sample shortened by `d eps_a` changes its
/// volume by a fraction of that (every shipped drained run that did not fold: at most 2.9
/// times, in the membrane's seating over the first 0.5 %); a membrane folding into the
/// surface voids makes its Eq. 8 volume contract 34 to 183 times faster than the axial
/// strain while the grains' own measures do not move (the shipped folds of the 0.3 mm
/// latex: docs/speed-accuracy.md, "Membrane element size" and "The membrane's edge").
pub const VOLUME_RUNAWAY_RATIO: f64 = 10.0;

/// The axial-strain window of [`volume_runaway`] \[-\] (0.5 %).
pub const VOLUME_RUNAWAY_WINDOW: f64 = 0.005;

/// Where a drained monotonic test's boundary volume ran away from the sample's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeRunaway {
    /// Axial strain at the start of the first window over the limit \[-\].
    pub from_axial_strain: f64,
    /// Axial strain at its end \[-\].
    pub to_axial_strain: f64,
    /// Volumetric strain at its start and end \[-\] (contraction positive).
    pub volumetric_strain: [f64; 2],
    /// `d eps_v / d eps_a` over the window \[-\].
    pub ratio: f64,
}

/// The first window of at least [`VOLUME_RUNAWAY_WINDOW`] of axial strain over which the
/// volumetric strain `eps_v` grew more than [`VOLUME_RUNAWAY_RATIO`] times the axial strain
/// `eps_a` (both \[-\], compression positive, records in test order of a monotonic test),
/// or `None`. Windows with a non-finite value are skipped; the shorter slice sets the
/// length.
///
/// ```
/// use triaxial::membrane::volume_runaway;
/// let eps_a: Vec<f64> = (0..=50).map(|k| k as f64 * 1e-3).collect();
/// // A dilating sample: no runaway.
/// let eps_v: Vec<f64> = eps_a.iter().map(|e| 0.2 * e - 8.0 * e * e).collect();
/// assert!(volume_runaway(&eps_a, &eps_v).is_none());
/// // Its volume folding in from 3 %: 20 times the axial strain.
/// let folded: Vec<f64> = eps_a
///     .iter()
///     .zip(&eps_v)
///     .map(|(e, v)| v + 20.0 * (e - 0.03).max(0.0))
///     .collect();
/// let r = volume_runaway(&eps_a, &folded).unwrap();
/// assert!(r.from_axial_strain > 0.025 && r.from_axial_strain < 0.03);
/// ```
pub fn volume_runaway(eps_a: &[f64], eps_v: &[f64]) -> Option<VolumeRunaway> {
    let n = eps_a.len().min(eps_v.len());
    let mut j = 0;
    for i in 0..n {
        j = j.max(i + 1);
        while j < n && eps_a[j] - eps_a[i] < VOLUME_RUNAWAY_WINDOW {
            j += 1;
        }
        if j >= n {
            return None;
        }
        let (da, dv) = (eps_a[j] - eps_a[i], eps_v[j] - eps_v[i]);
        let ratio = dv / da;
        if ratio.is_finite() && ratio > VOLUME_RUNAWAY_RATIO {
            return Some(VolumeRunaway {
                from_axial_strain: eps_a[i],
                to_axial_strain: eps_a[j],
                volumetric_strain: [eps_v[i], eps_v[j]],
                ratio,
            });
        }
    }
    None
}

/// The warning for a drained monotonic test whose boundary volume ran away
/// ([`volume_runaway`]), or `None`: on the membrane the Eq. 8 volume, which then measures the
/// latex folding into the surface voids and no longer the sample.
pub fn volume_runaway_warning(eps_a: &[f64], eps_v: &[f64]) -> Option<String> {
    volume_runaway(eps_a, eps_v).map(|r| {
        format!(
            "the boundary volume contracted {:.0} times faster than the axial strain between \
             eps_a = {:.2} % and {:.2} % (eps_v {:+.2} % to {:+.2} %): at constant cell pressure \
             that is not the sample's volume but the membrane folding into the surface voids; \
             from there on read the grains' own volume measures (eps_v_fit, eps_v_hull), not \
             eps_v (docs/speed-accuracy.md, \"Membrane element size\")",
            r.ratio,
            100.0 * r.from_axial_strain,
            100.0 * r.to_axial_strain,
            100.0 * r.volumetric_strain[0],
            100.0 * r.volumetric_strain[1]
        )
    })
}

/// The quasi-static membrane's damping ratio (`MembraneInertia::QuasiStatic`'s
/// `damping_ratio`) from which the examples warn \[-\]. On the 2,000-grain sample of the
/// paper's specimen in a 6 mm latex (fast preset, each setting its own preparation), against
/// the validated 0.025: 0.05 made the sample contract 0.6 % more at 10 % axial strain (eps_v,
/// absolute), lowered q_peak 3 % and left the bottom platen's stress 5 % above the cell
/// pressure after the preparation; 0.1 made it contract 1.3–1.5 % more with the platen 7.7 %
/// above: a membrane damped that hard carries part of the pressure in its damping force;
/// 0.005 stayed within 0.3 % (docs/speed-accuracy.md, "Membrane damping ratio"). The edge
/// depends on the strain rate, so a setting at or above it is warned about, not refused.
pub const LAG_DAMPING_RATIO: f64 = 0.05;

/// The warning for a quasi-static membrane damped at or above [`LAG_DAMPING_RATIO`], or `None`
/// (also for [`MembraneInertia::AsGiven`], whose damping is the user's own).
///
/// ```
/// use triaxial::membrane::{damping_warning, MembraneInertia};
/// assert!(damping_warning(&MembraneInertia::QuasiStatic { damping_ratio: 0.025 }).is_none());
/// assert!(damping_warning(&MembraneInertia::QuasiStatic { damping_ratio: 0.05 }).is_some());
/// assert!(damping_warning(&MembraneInertia::QuasiStatic { damping_ratio: 0.1 })
///     .unwrap()
///     .contains("0.1"));
/// ```
pub fn damping_warning(inertia: &MembraneInertia) -> Option<String> {
    match *inertia {
        MembraneInertia::QuasiStatic { damping_ratio } if damping_ratio >= LAG_DAMPING_RATIO => {
            Some(format!(
                "warning: membrane damping ratio {damping_ratio} is at or above \
                 {LAG_DAMPING_RATIO}: 0.05 made a drained sample contract 0.6 % more and 0.1 \
                 1.3-1.5 % more than the validated 0.025 (the damping carries part of the cell \
                 pressure); expect the volume and the lateral stress to lag"
            ))
        }
        _ => None,
    }
}

/// Membrane settings of a sample on the FlexibleMembrane boundary (serde; part of
/// [`crate::SampleSpec`]). Lengths are given relative to the mean grain diameter `d_mean`
/// so that one setting serves every scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MembraneSettings {
    /// Membrane material, wrinkling, damping and mass scaling (cst-membrane). Default:
    /// cst-membrane's default (latex). With [`Self::inertia`] quasi-static (the default),
    /// its `mass_scale` and `damping` are replaced by the values derived from the grains;
    /// with [`MembraneInertia::AsGiven`] they are used as given.
    pub membrane: MembraneConfig,
    /// How the membrane's mass scale and damping are set (default
    /// [`MembraneInertia::QuasiStatic`] with damping ratio 0.025).
    pub inertia: MembraneInertia,
    /// Local non-viscous damping of the membrane nodes in \[0, 1) (default 0, off; see
    /// [`FlexibleMembraneConfig::membrane_local_damping`], not validated there yet).
    pub local_damping: f64,
    /// Element edge around the circumference in mean grain diameters \[-\], > 0 (default
    /// 0.5, about the smallest grain of the scaled Toyoura grading). Why not 1.0 (the
    /// coarsest mesh boundary-conditions tested at rest): under shear a grain can pass
    /// through a mesh that coarse, and 0.5 held where 1.0 did not (measured:
    /// docs/user-guide.md, "The flexible membrane (paper set-up)", `edge_diameters`, and
    /// docs/performance.md, "Figures moved from the API docs (issue 18)").
    pub edge_diameters: f64,
    /// Height of one row of elements along the axis in mean grain diameters \[-\], > 0
    /// (default 0.5). The first row of triangles hands about half of its pressure to the
    /// clamped ring (the platen), so a lateral stress fraction of about row height / H
    /// never reaches the grains (measured with rows of one grain diameter:
    /// docs/performance.md, "Figures moved from the API docs (issue 18)"); 0.5 d on the
    /// 10–15 cm samples of the examples is about 3–6 % of H. Finer rows cost time: the
    /// grain–membrane contact search dominates the step (docs/performance.md,
    /// "dem-fem-coupling / FlexibleMembrane").
    pub row_diameters: f64,
    /// Sliding friction grain–membrane \[-\], >= 0 (default 0: with friction the
    /// consolidation under the membrane ends with the two platens far apart, the bottom one
    /// well below the top one; measured: docs/user-guide.md, "The flexible membrane (paper
    /// set-up)", `membrane_friction`).
    pub membrane_friction: f64,
    /// Sliding friction grain–platen while shearing \[-\], >= 0; `None` (default): the
    /// shearing friction `shear_law.mu` of the sample (rough platens, as in the paper's
    /// laboratory set-up). During the rigid-cylinder compaction the platens have the
    /// preparation friction.
    pub platen_friction: Option<f64>,
    /// Relative tolerance on the platen stresses at the end of the consolidation under the
    /// membrane \[-\], > 0 (default 0.1). The lateral stress is the cell pressure exactly;
    /// the platens carry the grains' load, which the membrane's pull on the clamped rings
    /// keeps a few percent from it (measured: docs/performance.md, "Figures moved from the
    /// API docs (issue 18)").
    pub stress_tolerance: f64,
    /// Step budget of the consolidation under the membrane (default 200 000).
    pub max_steps: u64,
    /// Bound on the relative change of the Eq. 8 volume over 1000 steps at the end of the
    /// consolidation under the membrane \[-\], or `None` (default: the stress and
    /// unbalanced-force criteria alone, checked every 100 steps). The stresses settle within
    /// a few thousand steps, but the soft membrane keeps sinking into the surface voids for
    /// tens of thousands more, while the void ratio in the measurement sphere does not
    /// move; in a drained test that creep shows as a volumetric "contraction" at the start
    /// of shearing. `Some(1e-4)` waits for most of it (several times more consolidation
    /// steps) **but is not the default**: with the default latex, runs with it failed, one
    /// while shearing and one during the consolidation, where a fold of the membrane grew
    /// above the top platen and away from the axis until the enclosed volume collapsed (a
    /// run now stops there with `BoundaryError::MembraneCollapsed`). A membrane ten times
    /// thicker (penetration number ten times smaller, see
    /// [`MembraneSettings::penetration_number`]) consolidates with `Some(1e-4)`. Read
    /// `eps_v` of membrane tests with the creep in mind and compare with the records'
    /// `void_ratio_sphere`. (Measured creep, the failed runs and the thick
    /// membrane's run: docs/user-guide.md, "The flexible membrane (paper set-up)",
    /// `volume_tolerance`, and docs/performance.md, "Figures moved from the API docs
    /// (issue 18)".)
    #[serde(default)]
    pub volume_tolerance: Option<f64>,
    /// How the membrane nodes' masses meet the step (default
    /// [`NodeMassScaling::ToGrainStep`]: a node pressed by grains is given the mass that
    /// keeps its contact limit at the grains' step, so the membrane does not lower the
    /// step; [`NodeMassScaling::Fixed`] keeps the lumped masses and lets the node limit
    /// bind, as before this setting existed). See
    /// [`FlexibleMembraneConfig::node_mass_scaling`].
    pub node_mass_scaling: NodeMassScaling,
}

/// How the membrane's nodal mass scale and mass-proportional damping are chosen: the
/// speed/accuracy knob of design §3 for the membrane (serde, externally tagged: in TOML
/// `inertia = { QuasiStatic = { damping_ratio = 0.025 } }` or `inertia = "AsGiven"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MembraneInertia {
    /// [`FlexibleMembrane::quasi_static_membrane`]: the mass scale that makes the
    /// membrane's node–contact time-step limit equal to the grains' (no step is lost, no
    /// extra inertia), and mass-proportional damping `2 zeta omega` of the node–contact
    /// frequency with `zeta = damping_ratio` \[-\] in \[0, 1\]. 0.025 is the value
    /// boundary-conditions' tests validate (measured Love–Weber lateral stress against the
    /// cell pressure: docs/performance.md, "Membrane knobs").
    QuasiStatic {
        /// Damping ratio `zeta` \[-\], in \[0, 1\].
        damping_ratio: f64,
    },
    /// `membrane.mass_scale` and `membrane.damping` as given. A heavier membrane lets the
    /// damping carry part of the cell pressure, so the grains' lateral stress falls below
    /// it (measured with the old heavy-membrane recipe: docs/user-guide.md, "The flexible
    /// membrane (paper set-up)", `inertia`, and docs/performance.md, "Membrane knobs").
    AsGiven,
}

impl Default for MembraneSettings {
    fn default() -> Self {
        Self {
            membrane: MembraneConfig::default(),
            inertia: MembraneInertia::QuasiStatic {
                damping_ratio: 0.025,
            },
            local_damping: 0.0,
            edge_diameters: 0.5,
            row_diameters: 0.5,
            membrane_friction: 0.0,
            platen_friction: None,
            node_mass_scaling: NodeMassScaling::ToGrainStep,
            stress_tolerance: 0.1,
            max_steps: 200_000,
            volume_tolerance: None,
        }
    }
}

impl MembraneSettings {
    /// Membrane penetration number `p d50 / (E t)` \[-\] of this membrane under the
    /// effective cell pressure `p` \[Pa\] on grains of mass-median diameter `d50` \[m\]: the
    /// cell pressure's load on one surface void over the membrane's tensile stiffness. The
    /// deflection into a void of span s is of order `s (p s / (E t))^(1/3)`, so samples with
    /// the same number see the same relative membrane penetration. A laboratory test on
    /// Toyoura sand (d50 0.201 mm) in 0.3 mm latex (E 1.4 MPa) at 400 kPa has 0.19; the
    /// same latex on the 400-grain `drained_compare` membrane sample (d50 17 mm) has 16.
    /// Scaling `membrane.material.thickness` with the grains (25 mm there) restores the
    /// laboratory number, at the price of a stiffer hoop (docs/user-guide.md, "Membrane
    /// penetration", has the measured effect of both on one sample).
    ///
    /// ```
    /// use triaxial::MembraneSettings;
    /// let lab = MembraneSettings::default().penetration_number(400e3, 0.201e-3);
    /// assert!((lab - 0.191).abs() < 1e-3);
    /// ```
    pub fn penetration_number(&self, effective_pressure: f64, d50: f64) -> f64 {
        let m = &self.membrane.material;
        effective_pressure * d50 / (m.young_modulus * m.thickness)
    }

    /// Checks every number. Errors: [`crate::TriaxialError::InvalidParameter`] naming the
    /// field (the membrane material is checked by boundary-conditions when the membrane is
    /// built, its error names the field).
    pub fn validate(&self) -> Result<()> {
        if let MembraneInertia::QuasiStatic { damping_ratio: z } = self.inertia {
            check(
                "membrane.damping_ratio",
                z,
                (0.0..=1.0).contains(&z),
                "must be in [0, 1]",
            )?;
        }
        check(
            "membrane.local_damping",
            self.local_damping,
            (0.0..1.0).contains(&self.local_damping),
            "must be in [0, 1)",
        )?;
        check(
            "membrane.edge_diameters",
            self.edge_diameters,
            self.edge_diameters > 0.0 && self.edge_diameters < MAX_EDGE_DIAMETERS,
            "must be in (0, 1) [mean grain diameters] (default 0.5): at 1.0 a grain passed through the membrane at 8.5 % axial strain (docs/user-guide.md, \"The flexible membrane\")",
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
        if let Some(v) = self.volume_tolerance {
            check(
                "membrane.volume_tolerance",
                v,
                v > 0.0,
                "must be > 0, or absent",
            )?;
        }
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
    /// `z_top` \[m\] around the grains of `world` (mean diameter `d_mean` \[m\]), with
    /// grain–platen friction `platen_friction` and the servo `servo`:
    /// `FlexibleMembraneConfig::new`, then this struct's fields (fields the boundary adds
    /// later keep its defaults), then the quasi-static mass scale and damping for `world`'s
    /// grains if [`Self::inertia`] is quasi-static.
    ///
    /// Errors: those of [`FlexibleMembrane::quasi_static_membrane`] (a bad mesh or
    /// setting), as [`crate::TriaxialError::Boundary`].
    #[allow(clippy::too_many_arguments)]
    pub fn boundary_config<L: ContactLaw>(
        &self,
        world: &World<L>,
        radius: f64,
        z_bottom: f64,
        z_top: f64,
        d_mean: f64,
        platen_friction: f64,
        servo: ServoConfig,
    ) -> Result<FlexibleMembraneConfig> {
        let (n_circ, n_axial) = self.mesh(radius, z_top - z_bottom, d_mean);
        let mut c = FlexibleMembraneConfig::new(radius, z_bottom, z_top, n_circ);
        c.n_axial = Some(n_axial);
        c.membrane = self.membrane;
        c.membrane_local_damping = self.local_damping;
        c.membrane_friction = self.membrane_friction;
        c.platen_friction = platen_friction;
        c.servo = servo;
        c.node_mass_scaling = self.node_mass_scaling;
        if let MembraneInertia::QuasiStatic { damping_ratio } = self.inertia {
            c.membrane = FlexibleMembrane::quasi_static_membrane(world, &c, damping_ratio)?;
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::RollingResistanceLinear as Law;
    use dem_core::{Domain, Particles, Vec3, WorldConfig};

    fn world() -> World<Law> {
        let p = Particles::new(
            vec![Vec3::new(0.0, 0.0, 0.01), Vec3::new(0.0, 0.0, 0.02)],
            vec![2e-3, 3e-3],
            2650.0,
        )
        .unwrap();
        World::new(p, Domain::Open, Law::default(), WorldConfig::default()).unwrap()
    }

    fn config(set: &MembraneSettings, w: &World<Law>) -> Result<FlexibleMembraneConfig> {
        set.boundary_config(w, 0.01, 0.0, 0.03, 4e-3, 0.5, ServoConfig::default())
    }

    #[test]
    fn quasi_static_inertia_is_the_boundary_recipe_and_as_given_keeps_the_numbers() {
        let w = world();
        let set = MembraneSettings::default();
        let c = config(&set, &w).unwrap();
        let expected = FlexibleMembrane::quasi_static_membrane(&w, &c, 0.025).unwrap();
        assert_eq!(c.membrane, expected);
        assert!(c.membrane.mass_scale >= 1.0 && c.membrane.damping > 0.0);
        let given = MembraneSettings {
            membrane: MembraneConfig {
                mass_scale: 1e4,
                damping: 2e5,
                ..Default::default()
            },
            inertia: MembraneInertia::AsGiven,
            ..set
        };
        let c = config(&given, &w).unwrap();
        assert_eq!((c.membrane.mass_scale, c.membrane.damping), (1e4, 2e5));
    }

    #[test]
    fn a_damping_ratio_outside_zero_one_is_refused_naming_it() {
        for z in [-0.1, 1.5, f64::NAN] {
            let set = MembraneSettings {
                inertia: MembraneInertia::QuasiStatic { damping_ratio: z },
                ..Default::default()
            };
            let e = set.validate().unwrap_err();
            assert!(e.to_string().contains("membrane.damping_ratio"), "{e}");
        }
    }
}
