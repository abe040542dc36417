//! The seeded contact-free cloud a preparation starts from.

use super::preparation::bounding_region;
use super::{SampleSpec, SpecimenShape};
use crate::error::{check, Result, TriaxialError};
use boundary_conditions::{place_spheres, BoundaryError, BoundaryKind, CloudRegion};
use dem_core::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A contact-free cloud: positions \[m\] and radii \[m\], plus the region `[lo, hi]` it fills.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cloud {
    /// Sphere centres \[m\].
    pub positions: Vec<Vec3>,
    /// Radii \[m\].
    pub radii: Vec<f64>,
    /// Lower corner of the region \[m\].
    pub lo: Vec3,
    /// Upper corner of the region \[m\].
    pub hi: Vec3,
    /// True for a periodic region (no overlap across faces, minimum image).
    pub periodic: bool,
}

/// Generates the seeded contact-free cloud of `spec` (random sequential addition, largest
/// grains first: [`boundary_conditions::place_spheres`]). The region is
/// the specimen shape scaled to `cloud_solid_fraction`; a box lies in `[0, W] x [0, W] x [0, H]`,
/// a cylinder is centred on the Z axis with its base at z = 0.
///
/// Bitwise reproducible for a given spec (ChaCha8 generator seeded from `spec.seed`).
///
/// Errors: as [`SampleSpec::grading`]; [`TriaxialError::CloudTooDense`] when a sphere finds
/// no free place in 20,000 tries; invalid numbers in the spec.
pub fn generate_cloud(spec: &SampleSpec) -> Result<Cloud> {
    spec.shape.validate()?;
    check(
        "cloud_solid_fraction",
        spec.cloud_solid_fraction,
        spec.cloud_solid_fraction > 0.0 && spec.cloud_solid_fraction <= 0.35,
        "must be in (0, 0.35]",
    )?;
    let (psd, n) = spec.grading()?;
    let mut radii = psd.generate_radii(n, spec.seed)?;
    radii.sort_by(|a, b| b.total_cmp(a));
    let f = (spec.expected_solid_fraction / spec.cloud_solid_fraction).cbrt();
    let shape = spec.shape.scaled(f);
    let periodic = spec.boundary == BoundaryKind::PeriodicCell;
    let (lo, hi) = bounding_region(spec)?;
    let r_max = radii[0];
    let size = hi - lo;
    for a in 0..3 {
        let room = if periodic {
            size[a]
        } else {
            size[a] - 2.0 * r_max
        };
        check(
            "cloud region (size minus largest diameter)",
            room,
            room > 0.0,
            "grains too large for the specimen",
        )?;
    }
    let region = match shape {
        SpecimenShape::Cylinder { diameter, height } => CloudRegion::Cylinder { diameter, height },
        SpecimenShape::Box { .. } => CloudRegion::Box { lo, hi, periodic },
    };
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0x5EED_C10D_0000_0001);
    const TRIES: usize = 20_000;
    let pos = place_spheres(&radii, &region, TRIES, &mut rng).map_err(|e| match e {
        BoundaryError::CloudTooDense {
            index,
            radius,
            tries,
        } => TriaxialError::CloudTooDense {
            index,
            radius,
            tries,
            solid_fraction: spec.cloud_solid_fraction,
        },
        other => other.into(),
    })?;
    Ok(Cloud {
        positions: pos,
        radii,
        lo,
        hi,
        periodic,
    })
}
