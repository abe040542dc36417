//! Sample generation shared by this crate's tests and by `triaxial`: seeded contact-free
//! clouds, box sizes for a solid fraction, and the compact-then-switch-friction recipe.
//!
//! Everything is deterministic for a given seed (ChaCha8 generator).

use crate::boundary::Boundary;
use crate::cloud::{place_spheres, CloudRegion};
use crate::driver::{compact_isotropic, CompactionConfig, CompactionReport};
use crate::error::{check_param, Result};
use dem_core::{ContactLaw, Domain, Particles, Vec3, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A contact-free cloud of spheres with radii uniform in `[r_min, r_max]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CloudSpec {
    /// Number of spheres.
    pub n: usize,
    /// Smallest radius \[m\], > 0.
    pub r_min: f64,
    /// Largest radius \[m\], >= `r_min`.
    pub r_max: f64,
    /// Lower corner of the region \[m\].
    pub lo: Vec3,
    /// Upper corner \[m\].
    pub hi: Vec3,
    /// Grain density \[kg/m^3\], > 0.
    pub density: f64,
    /// Seed of the generator.
    pub seed: u64,
    /// Periodic region: no overlap across the faces (minimum image) and centres anywhere;
    /// otherwise every sphere lies fully inside the box.
    pub periodic: bool,
}

impl CloudSpec {
    /// A cubic-section region (`W x W x aspect W`, lower corner at the origin) sized so that
    /// the expected solid fraction of `n` spheres with radii uniform in `[r_min, r_max]` is
    /// `solid_fraction` (e.g. 0.25 for a loose cloud that random addition fills quickly).
    pub fn for_solid_fraction(
        n: usize,
        r_min: f64,
        r_max: f64,
        solid_fraction: f64,
        aspect: f64,
        seed: u64,
        periodic: bool,
    ) -> Self {
        let v_solid = n as f64 * 4.0 / 3.0 * std::f64::consts::PI * mean_cube(r_min, r_max);
        let v = v_solid / solid_fraction;
        let w = (v / aspect).cbrt();
        Self {
            n,
            r_min,
            r_max,
            lo: Vec3::zeros(),
            hi: Vec3::new(w, w, aspect * w),
            density: 2650.0,
            seed,
            periodic,
        }
    }
}

/// `E\[r^3\]` for `r` uniform in `[a, b]` \[m^3\].
fn mean_cube(a: f64, b: f64) -> f64 {
    if b > a {
        let (b2, a2) = (b * b, a * a);
        (b2 * b2 - a2 * a2) / (4.0 * (b - a))
    } else {
        a * a * a
    }
}

/// `spec.n` radii uniform in `[r_min, r_max]`, then [`place_spheres`] in the spec's box,
/// largest first, up to 10 000 tries per sphere, all from one ChaCha8 generator seeded
/// with `spec.seed`.
///
/// Errors: [`crate::BoundaryError::InvalidParameter`] for bad radii or density; those of
/// [`place_spheres`] ([`crate::BoundaryError::ZeroSize`] for a region too small for the largest
/// sphere, [`crate::BoundaryError::CloudTooDense`] when a sphere finds no free place: lower the
/// solid fraction).
pub fn random_cloud(spec: &CloudSpec) -> Result<Particles> {
    check_param("r_min", spec.r_min, spec.r_min > 0.0, "must be > 0 [m]")?;
    check_param(
        "r_max",
        spec.r_max,
        spec.r_max >= spec.r_min,
        "must be >= r_min [m]",
    )?;
    check_param("density", spec.density, spec.density > 0.0, "must be > 0")?;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut radii: Vec<f64> = (0..spec.n)
        .map(|_| {
            if spec.r_max > spec.r_min {
                rng.gen_range(spec.r_min..spec.r_max)
            } else {
                spec.r_min
            }
        })
        .collect();
    // Largest first: the big ones find room while the region is empty.
    radii.sort_by(|a, b| b.total_cmp(a));
    let region = CloudRegion::Box {
        lo: spec.lo,
        hi: spec.hi,
        periodic: spec.periodic,
    };
    let pos = place_spheres(&radii, &region, 10_000, &mut rng)?;
    Ok(Particles::new(pos, radii, spec.density)?)
}

/// A new world with the same particles, domain and config but another law (e.g. the
/// shearing friction after a low-friction compaction). dem-core has no way to change the
/// law of a world in place, so contact histories (shear springs) restart from zero; normal
/// forces come from the geometry and are unchanged.
pub fn with_law<L: ContactLaw>(world: &World<L>, law: L) -> Result<World<L>> {
    let mut p: Particles = world.particles().clone();
    // The new world starts from mid-step velocities as they are.
    for i in 0..p.len() {
        p.force[i] = Vec3::zeros();
        p.torque[i] = Vec3::zeros();
    }
    Ok(World::new(
        p,
        world.domain().clone(),
        law,
        world.config().clone(),
    )?)
}

/// The periodic domain of a cloud spec (`lo`..`hi`).
pub fn periodic_domain(spec: &CloudSpec) -> Result<Domain> {
    Ok(Domain::Periodic(dem_core::PeriodicCell::orthorhombic(
        spec.lo, spec.hi,
    )?))
}

/// Compacts with the world's current law to `target` \[Pa\], then switches to `shear_law`
/// and consolidates again at the same target (same tolerances). Returns the new world and
/// both reports.
pub fn compact_then_switch<L: ContactLaw>(
    boundary: &mut dyn Boundary<L>,
    world: World<L>,
    shear_law: L,
    cfg: &CompactionConfig,
) -> Result<(World<L>, CompactionReport, CompactionReport)> {
    let mut world = world;
    let first = compact_isotropic(boundary, &mut world, cfg)?;
    let mut world = with_law(&world, shear_law)?;
    let second = compact_isotropic(boundary, &mut world, cfg)?;
    Ok((world, first, second))
}

/// Uniform random number in `[0, 1)` from a seed and a counter (for reproducible test data
/// without carrying a generator around).
pub fn seeded_unit(seed: u64, k: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.gen::<f64>()
}
