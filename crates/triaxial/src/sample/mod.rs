//! Sample preparation (design §10, paper Section 3.1): a seeded contact-free cloud with a
//! scaled grading, isotropic compaction with a preparation friction, then the shearing
//! contact law; a target void ratio in one pass (the preparation friction steered down
//! during one compaction, [`prepare_one_pass`]) or by a search on the preparation friction
//! ([`prepare_to_void_ratio`]); save and reload (serde JSON).
//!
//! Split by job into private files: `spec` ([`SampleSpec`] and its choices), `cloud` (the
//! seeded cloud), `preparation` (the two stages), `search` (a target void ratio: the one
//! pass and the friction search); the sample itself, its boundary and its file are here.
//! The runners that shear a prepared sample are beside the protocols
//! ([`crate::protocol`]).

mod cloud;
mod preparation;
mod search;
mod spec;

pub use cloud::{generate_cloud, Cloud};
pub use preparation::{preparation_speed_cap, prepare};
pub use search::{
    prepare_one_pass, prepare_one_pass_reporting, prepare_to_void_ratio,
    prepare_to_void_ratio_reporting, FrictionTrial, OnePassConfig, VoidRatioSearch,
    VoidRatioTarget,
};
pub use spec::{PorosityMeasure, PsdChoice, SampleSpec, Sizing, SpecimenShape};

use crate::error::{io_err, Result, TriaxialError};
pub use crate::measure::{
    boundary_porosity, porosity_in_measurement_sphere, specimen_measurement_sphere,
};
use boundary_conditions::{AnyBoundary, BoundaryKind};
use dem_core::{ContactLawModel, World};
use granular_stats::{PorosityMeasurement, Psd};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The contact law of the prepared samples: any of the workspace's laws, named in the
/// spec's `shear_law` ([`ContactLawModel`]; default the paper's, Appendix A, with Table 1's
/// parameters).
pub type Law = ContactLawModel;

/// The boundary of a prepared sample: [`AnyBoundary`] over the triaxial crate's [`Law`]
/// (the same variants, saved under the same `kind` tags).
pub type SampleBoundary = AnyBoundary<Law>;

/// What preparation reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreparationReport {
    /// Number of grains.
    pub n_particles: usize,
    /// Smallest and largest diameter \[m\].
    pub diameter_range: [f64; 2],
    /// Steps of the compaction with the preparation friction.
    pub compaction_steps: u64,
    /// Steps of the re-consolidation with the shearing law.
    pub consolidation_steps: u64,
    /// Boundary stresses at the end \[Pa\]: lateral x, lateral y, top, bottom.
    pub stresses: [f64; 4],
    /// Largest relative deviation of those from the target \[-\].
    pub stress_error: f64,
    /// Unbalanced force ratio at the end \[-\].
    pub unbalanced: f64,
    /// Porosity of the sample \[-\] as chosen by [`SampleSpec::porosity_measure`]: by
    /// default rigid box and periodic cell from the boundary volume and the grain volume,
    /// membrane from the 95 % measurement sphere (design §8, see `measurement_sphere`).
    /// This is what [`prepare_to_void_ratio`] aims at.
    pub porosity: f64,
    /// Void ratio `porosity / (1 - porosity)` \[-\].
    pub void_ratio: f64,
    /// Porosity from the boundary volume (membrane: Eq. 8) and the grain volume \[-\].
    #[serde(default)]
    pub boundary_porosity: f64,
    /// Porosity in the 95 % measurement sphere at the specimen's centre (exact
    /// sphere–sphere intersection volumes, granular-stats; see
    /// [`porosity_in_measurement_sphere`]), for every boundary. `None` only in files written
    /// before it was measured for all boundaries.
    #[serde(default)]
    pub measurement_sphere: Option<PorosityMeasurement>,
}

/// A consolidated sample ready for shearing: the world (shearing law), its boundary (strain
/// reference reset at the end of consolidation, controls holding the confining stress), the
/// spec it came from and what preparation reached. Serde: save it once, shear it many times.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PreparedSample {
    /// The spec.
    pub spec: SampleSpec,
    /// The engine state.
    pub world: World<Law>,
    /// The boundary state.
    pub boundary: SampleBoundary,
    /// What preparation reached.
    pub report: PreparationReport,
}

/// The world and boundary of a file (sample or checkpoint) checked before use.
pub(crate) fn validate_state(world: &World<Law>, boundary: &SampleBoundary) -> Result<()> {
    world.validate()?;
    let n = world.particles().len();
    if let Some(c) = boundary
        .as_dyn()
        .boundary_contacts()
        .iter()
        .find(|c| c.i >= n)
    {
        return Err(TriaxialError::InvalidParameter {
            name: "boundary contact grain index",
            value: c.i as f64,
            reason: "must name one of the world's grains (the file is inconsistent)",
        });
    }
    Ok(())
}

impl PreparedSample {
    /// Saves as JSON (exact floats: serde_json's `float_roundtrip` is enabled in the
    /// workspace), for every boundary: a test on the reloaded sample gives the same bits as
    /// on this one. Errors: [`TriaxialError::Io`], [`TriaxialError::Parse`].
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string(self).map_err(|e| TriaxialError::Parse {
            line: 0,
            reason: e.to_string(),
        })?;
        crate::files::write_atomic(path, text.as_bytes())
    }

    /// Loads a sample saved by [`PreparedSample::save`] and checks it
    /// ([`PreparedSample::validate`]). Errors: [`TriaxialError::Io`],
    /// [`TriaxialError::Parse`] (with serde's line), the errors of
    /// [`PreparedSample::validate`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        let s: Self = serde_json::from_str(&text).map_err(|e| TriaxialError::Parse {
            line: e.line(),
            reason: e.to_string(),
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Checks the consistency of a sample read from a file: the world
    /// ([`dem_core::World::validate`]: array lengths, pair indices, finite state), the
    /// spec, and the boundary's contacts naming existing grains.
    ///
    /// Errors: [`TriaxialError::Engine`] for the world, [`TriaxialError::InvalidParameter`]
    /// for the spec or a boundary contact's grain index.
    pub fn validate(&self) -> Result<()> {
        self.spec.validate()?;
        validate_state(&self.world, &self.boundary)
    }
}

impl PreparedSample {
    /// The membrane penetration number `p d50 / (E t)` \[-\] of a FlexibleMembrane sample
    /// ([`crate::MembraneSettings::penetration_number`]) with the spec's confining stress
    /// and the grains' mass-median diameter; `None` on the other boundaries. 16 on the
    /// 400-grain `drained_compare` sample in the default latex, 0.19 in the laboratory.
    ///
    /// Errors: [`TriaxialError::Stats`] if the grading of the grains cannot be formed.
    pub fn membrane_penetration_number(&self) -> Result<Option<f64>> {
        if self.spec.boundary != BoundaryKind::FlexibleMembrane {
            return Ok(None);
        }
        let d50 = Psd::from_radii(&self.world.particles().radius)?.diameter_at_percent(50.0)?;
        Ok(Some(
            self.spec
                .membrane
                .penetration_number(self.spec.cell_pressure, d50),
        ))
    }
}
