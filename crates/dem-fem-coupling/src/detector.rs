//! Broad phase, narrow phase with de-duplication, and patch tracking in one
//! object: what the membrane binding calls once per step.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::broad_phase::{BroadPhaseConfig, GridBroadPhase};
use crate::error::CouplingError;
use crate::mesh_contacts::{
    contacts_all, ContactPatch, MeshContact, PatchConfig, PatchTracker, PatchUpdate,
};

/// Configuration of a [`MeshContactDetector`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DetectorConfig {
    /// Broad phase (skin, cell size).
    pub broad_phase: BroadPhaseConfig,
    /// Patch grouping (normal angle).
    pub patch: PatchConfig,
}

/// Sphere–mesh contacts kept from step to step, each with a history `H`
/// (e.g. the shear spring of the contact law).
///
/// Serde: configuration, broad phase (with its lists, so the rebuild schedule
/// continues unchanged) and patch tracker (with the histories).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MeshContactDetector<H> {
    config: DetectorConfig,
    broad: GridBroadPhase,
    tracker: PatchTracker<H>,
}

impl<H: Clone + Default + Send + Sync> MeshContactDetector<H> {
    /// A detector with no contacts yet.
    ///
    /// # Errors
    /// [`CouplingError::InvalidConfig`] for a bad skin, cell size or angle.
    pub fn new(config: DetectorConfig) -> Result<Self, CouplingError> {
        let broad = GridBroadPhase::new(config.broad_phase)?;
        config.patch.validate()?;
        Ok(Self {
            config,
            broad,
            tracker: PatchTracker::new(),
        })
    }

    /// Resumes from saved patches (e.g. a checkpoint of [`Self::tracker`]); the
    /// broad phase is rebuilt at the next [`detect`](Self::detect), which gives
    /// the same contacts as if it had been kept.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    pub fn with_tracker(
        config: DetectorConfig,
        tracker: PatchTracker<H>,
    ) -> Result<Self, CouplingError> {
        let mut d = Self::new(config)?;
        d.tracker = tracker;
        Ok(d)
    }

    /// The configuration.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Updates the broad phase (rebuilding if needed), finds the contacts at the
    /// current positions (m) and carries the histories over. Afterwards
    /// [`patches`](Self::patches) holds the current contacts sorted by
    /// (sphere, feature).
    ///
    /// # Errors
    /// Those of [`GridBroadPhase::update`], [`crate::mesh_contacts::mesh_contacts_all`] and
    /// [`PatchTracker::update`]; on error the patches are unchanged.
    pub fn detect(
        &mut self,
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        triangles: &[[u32; 3]],
    ) -> Result<PatchUpdate, CouplingError> {
        let found = self.find(centres, radii, nodes, triangles)?;
        self.tracker.update(triangles, &found)
    }

    /// [`detect`](Self::detect) for a contact law that keeps no history: the same
    /// patches in the same order, each with a default history, without matching
    /// them to the previous step's ([`PatchTracker::replace`]).
    ///
    /// # Errors
    /// As [`detect`](Self::detect).
    pub fn detect_without_history(
        &mut self,
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        triangles: &[[u32; 3]],
    ) -> Result<(), CouplingError> {
        let found = self.find(centres, radii, nodes, triangles)?;
        self.tracker.replace(triangles, &found)
    }

    /// The broad phase brought up to date, then the narrow phase's contacts.
    fn find(
        &mut self,
        centres: &[Vector3<f64>],
        radii: &[f64],
        nodes: &[Vector3<f64>],
        triangles: &[[u32; 3]],
    ) -> Result<Vec<(u32, MeshContact)>, CouplingError> {
        self.broad.update(centres, radii, nodes, triangles)?;
        // The lists were just brought up to date: no need to re-check them.
        contacts_all(
            centres,
            radii,
            nodes,
            triangles,
            &self.broad,
            &self.config.patch,
            false,
        )
    }

    /// Current patches, sorted by (sphere, feature key).
    pub fn patches(&self) -> &[ContactPatch<H>] {
        self.tracker.patches()
    }

    /// Current patches, to update their histories after the contact law.
    pub fn patches_mut(&mut self) -> &mut [ContactPatch<H>] {
        self.tracker.patches_mut()
    }

    /// The patch tracker (serialise it to checkpoint the contact state).
    pub fn tracker(&self) -> &PatchTracker<H> {
        &self.tracker
    }

    /// The broad phase (rebuild count, pair count, cell size).
    pub fn broad_phase(&self) -> &GridBroadPhase {
        &self.broad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rolling_along_a_strip_rebuilds_rarely_and_keeps_one_history() {
        // 40 x 2 strip of 5 mm squares; a 3 mm sphere 0.1 mm deep rolls along it.
        let (nx, h) = (40u32, 0.005);
        let mut nodes = Vec::new();
        for j in 0..=2u32 {
            for i in 0..=nx {
                nodes.push(Vector3::new(i as f64 * h, j as f64 * h, 0.0));
            }
        }
        let mut tris = Vec::new();
        for j in 0..2 {
            for i in 0..nx {
                let a = j * (nx + 1) + i;
                tris.push([a, a + 1, a + nx + 2]);
                tris.push([a, a + nx + 2, a + nx + 1]);
            }
        }
        let config = DetectorConfig {
            broad_phase: BroadPhaseConfig {
                skin: 1e-3,
                cell_size: None,
            },
            ..Default::default()
        };
        let mut det: MeshContactDetector<u32> = MeshContactDetector::new(config).unwrap();
        let steps = 3000;
        for k in 0..=steps {
            let x = 0.01 + 0.17 * k as f64 / steps as f64;
            let c = [Vector3::new(x, 0.0051, 0.0029)];
            let u = det.detect(&c, &[0.003], &nodes, &tris).unwrap();
            assert_eq!(det.patches().len(), 1, "step {k}");
            assert!((det.patches()[0].contact.contact.overlap - 1e-4).abs() < 1e-15);
            if k == 0 {
                assert_eq!(u.created, 1);
                det.patches_mut()[0].history = 7;
            } else {
                assert_eq!((u.created, u.broken), (0, 0), "step {k}");
            }
            // Stand-in for the contact law's update of its spring.
            det.patches_mut()[0].history += 1;
        }
        assert_eq!(det.patches()[0].history, 7 + steps + 1);
        // 0.17 m of travel with a 1 mm skin: a rebuild every 0.5 mm or so.
        let builds = det.broad_phase().builds();
        assert!((300..=400).contains(&builds), "builds {builds}");
    }

    #[test]
    fn bad_config_is_rejected_up_front() {
        let cfg = DetectorConfig {
            patch: PatchConfig {
                max_normal_angle: -1.0,
            },
            ..Default::default()
        };
        assert!(matches!(
            MeshContactDetector::<()>::new(cfg),
            Err(CouplingError::InvalidConfig {
                name: "PatchConfig::max_normal_angle",
                ..
            })
        ));
    }
}
