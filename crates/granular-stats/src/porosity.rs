//! Porosity and void ratio inside a measurement sphere, from exact
//! sphere–sphere intersection volumes (design §8, paper Section 3.1).
//!
//! The solid volume inside the measurement sphere is the sum over particles of
//! the exact volume of each particle's intersection with it (the lens formula
//! of [`sphere_intersection_volume`]), so particles cut by the sphere's surface
//! count with the part inside, not as points. Overlaps between particles (DEM
//! contact overlaps) are counted twice, as in every particle-sum estimate; with
//! overlaps of ~1e-3 of a radius this underestimates porosity by well under
//! 1e-3.
//!
//! The paper centres the sphere in the cylindrical specimen with a diameter of
//! 95 % of the sample diameter ([`MeasurementSphere::paper`]); the caller passes
//! the centre and the sample diameter, or any centre and radius.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_positive, check_vectors, Result, StatsError};
use crate::types::chunked_sum2;

/// Fraction of the sample diameter used as the measurement-sphere diameter in
/// the paper (Section 3.1): 0.95.
pub const PAPER_MEASUREMENT_DIAMETER_FRACTION: f64 = 0.95;

/// Volume of a sphere of radius `r` (m), m^3.
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Exact volume (m^3) of the intersection of two spheres of radii `r1`, `r2` (m)
/// whose centres are `d` (m) apart:
/// - 0 when `d >= r1 + r2`,
/// - the smaller sphere's volume when `d <= |r1 - r2|`,
/// - otherwise the lens
///   `pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d)`.
///
/// # Errors
/// [`StatsError::NonPositive`] for a radius <= 0, [`StatsError::NonFinite`]
/// for a NaN, and [`StatsError::NonPositive`] for `d < 0`.
pub fn sphere_intersection_volume(r1: f64, r2: f64, d: f64) -> Result<f64> {
    check_positive("sphere radius r1", r1)?;
    check_positive("sphere radius r2", r2)?;
    check_finite("centre distance", d)?;
    if d < 0.0 {
        return Err(StatsError::NonPositive {
            quantity: "centre distance (must be >= 0)",
            value: d,
        });
    }
    Ok(lens(r1, r2, d))
}

/// Unchecked lens volume (inputs validated by the callers).
fn lens(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        0.0
    } else if d <= (r1 - r2).abs() {
        sphere_volume(r1.min(r2))
    } else {
        let s = r1 + r2 - d;
        let dr = r1 - r2;
        std::f64::consts::PI * s * s * (d * d + 2.0 * d * (r1 + r2) - 3.0 * dr * dr) / (12.0 * d)
    }
}

/// A spherical measurement region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasurementSphere {
    /// Centre, m.
    pub centre: Vector3<f64>,
    /// Radius, m.
    pub radius: f64,
}

impl MeasurementSphere {
    /// The paper's measurement sphere: centred at `centre` (the specimen's
    /// centre, m) with diameter 0.95 × `sample_diameter` (m).
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad diameter.
    pub fn paper(centre: Vector3<f64>, sample_diameter: f64) -> Result<Self> {
        check_positive("sample diameter", sample_diameter)?;
        check_vectors("measurement-sphere centre", &[centre])?;
        Ok(Self {
            centre,
            radius: 0.5 * PAPER_MEASUREMENT_DIAMETER_FRACTION * sample_diameter,
        })
    }
}

/// Result of [`porosity_in_sphere`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PorosityMeasurement {
    /// Porosity n = 1 - V_solid / V_sphere, dimensionless, in (0, 1).
    pub porosity: f64,
    /// Void ratio e = n / (1 - n), dimensionless.
    pub void_ratio: f64,
    /// Solid volume inside the sphere, m^3.
    pub solid_volume: f64,
    /// Volume of the measurement sphere, m^3.
    pub sphere_volume: f64,
    /// Number of particles intersecting the sphere (entirely or partly).
    pub n_intersecting: usize,
}

/// Porosity and void ratio of spheres (`positions` in m, `radii` in m) inside
/// `sphere`, with exact intersection volumes.
///
/// Deterministic: bitwise the same result for any number of rayon threads.
///
/// # Errors
/// [`StatsError::LengthMismatch`], [`StatsError::NonFinite`],
/// [`StatsError::NonPositiveRadius`] for bad particle data,
/// [`StatsError::NonPositive`] for a bad sphere radius,
/// [`StatsError::EmptyMeasurementSphere`] when no particle reaches the sphere,
/// [`StatsError::SolidExceedsVolume`] when the solid fills it completely.
///
/// # Example
/// ```
/// use granular_stats::{porosity_in_sphere, MeasurementSphere};
/// use nalgebra::Vector3;
/// // One sphere of radius 1 centred in a measurement sphere of radius 2.
/// let m = porosity_in_sphere(&[Vector3::zeros()], &[1.0],
///     &MeasurementSphere { centre: Vector3::zeros(), radius: 2.0 })?;
/// assert!((m.porosity - 7.0 / 8.0).abs() < 1e-15);
/// assert!((m.void_ratio - 7.0).abs() < 1e-12);
/// # Ok::<(), granular_stats::StatsError>(())
/// ```
pub fn porosity_in_sphere(
    positions: &[Vector3<f64>],
    radii: &[f64],
    sphere: &MeasurementSphere,
) -> Result<PorosityMeasurement> {
    check_positive("measurement-sphere radius", sphere.radius)?;
    check_vectors("measurement-sphere centre", &[sphere.centre])?;
    if positions.len() != radii.len() {
        return Err(StatsError::LengthMismatch {
            what: "positions vs radii",
            left: positions.len(),
            right: radii.len(),
        });
    }
    check_vectors("positions", positions)?;
    check_radii(radii)?;

    let big_r = sphere.radius;
    let c = sphere.centre;
    let (solid, count) = chunked_sum2(positions, radii, Acc(0.0, 0), |xs, rs| {
        let mut acc = Acc(0.0, 0);
        for (x, &r) in xs.iter().zip(rs) {
            let v = lens(r, big_r, (x - c).norm());
            if v > 0.0 {
                acc.0 += v;
                acc.1 += 1;
            }
        }
        acc
    })
    .into();
    let vol = sphere_volume(big_r);
    if count == 0 {
        return Err(StatsError::EmptyMeasurementSphere { radius: big_r });
    }
    if solid >= vol {
        return Err(StatsError::SolidExceedsVolume { solid, volume: vol });
    }
    let porosity = 1.0 - solid / vol;
    Ok(PorosityMeasurement {
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        solid_volume: solid,
        sphere_volume: vol,
        n_intersecting: count,
    })
}

/// Partial sum (solid volume, count) for [`chunked_sum2`].
#[derive(Clone, Copy)]
struct Acc(f64, usize);

impl std::ops::Add for Acc {
    type Output = Acc;
    fn add(self, o: Acc) -> Acc {
        Acc(self.0 + o.0, self.1 + o.1)
    }
}

impl From<Acc> for (f64, usize) {
    fn from(a: Acc) -> Self {
        (a.0, a.1)
    }
}

pub(crate) fn check_radii(radii: &[f64]) -> Result<()> {
    for (index, &r) in radii.iter().enumerate() {
        if !r.is_finite() {
            return Err(StatsError::NonFinite {
                quantity: "radii",
                index,
                value: r,
            });
        }
        if r <= 0.0 {
            return Err(StatsError::NonPositiveRadius { index, value: r });
        }
    }
    Ok(())
}

/// Void ratio e = n / (1 - n) of a porosity n (dimensionless).
///
/// # Errors
/// [`StatsError::NonFinite`] for NaN, [`StatsError::NonPositive`] when n is
/// outside (0, 1) (the message names the value).
pub fn void_ratio_from_porosity(n: f64) -> Result<f64> {
    check_finite("porosity", n)?;
    if n <= 0.0 || n >= 1.0 {
        return Err(StatsError::NonPositive {
            quantity: "porosity in (0, 1) (n and 1 - n)",
            value: n,
        });
    }
    Ok(n / (1.0 - n))
}

/// Relative density `Dr = (e_max - e) / (e_max - e_min)` (dimensionless,
/// 1 = densest), for limit void ratios such as Toyoura's
/// [`crate::psd::TOYOURA_E_MAX`] / [`crate::psd::TOYOURA_E_MIN`]. Values outside
/// [0, 1] are returned as they are (a state denser or looser than the limits).
///
/// # Errors
/// [`StatsError::NonFinite`] for a NaN, [`StatsError::InvalidVoidRatioLimits`]
/// for `e_max <= e_min`.
pub fn relative_density(e: f64, e_max: f64, e_min: f64) -> Result<f64> {
    check_finite("void ratio", e)?;
    check_finite("e_max", e_max)?;
    check_finite("e_min", e_min)?;
    if e_max <= e_min {
        return Err(StatsError::InvalidVoidRatioLimits { e_max, e_min });
    }
    Ok((e_max - e) / (e_max - e_min))
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // tolerances only, not results
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Monte Carlo over random configurations: sample uniformly in the
    /// bounding cube of the smaller sphere; the estimate has binomial standard
    /// deviation sqrt(p (1 - p) / N) times the cube volume; require 4 sigma.
    #[test]
    fn lens_volume_matches_monte_carlo_on_random_configurations() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let samples = 200_000usize;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let r1: f64 = rng.gen_range(0.2..2.0);
            let r2: f64 = rng.gen_range(0.2..2.0);
            let d: f64 = rng.gen_range(0.0..(r1 + r2) * 1.05);
            let exact = sphere_intersection_volume(r1, r2, d).unwrap();
            // sphere 1 at origin, sphere 2 at (d, 0, 0); sample the cube around the smaller
            let (rs, cs) = if r1 <= r2 { (r1, 0.0) } else { (r2, d) };
            let mut hits = 0usize;
            for _ in 0..samples {
                let p = Vector3::new(
                    cs + rng.gen_range(-rs..rs),
                    rng.gen_range(-rs..rs),
                    rng.gen_range(-rs..rs),
                );
                if p.norm_squared() <= r1 * r1
                    && (p - Vector3::new(d, 0.0, 0.0)).norm_squared() <= r2 * r2
                {
                    hits += 1;
                }
            }
            let cube = (2.0 * rs).powi(3);
            let p = hits as f64 / samples as f64;
            let mc = p * cube;
            let sigma = (p * (1.0 - p) / samples as f64).sqrt() * cube;
            worst = f64::max(worst, (mc - exact).abs() / sigma.max(1e-300));
            assert!(
                (mc - exact).abs() <= 4.0 * sigma + 1e-12,
                "r1 {r1} r2 {r2} d {d}: exact {exact}, MC {mc} ± {sigma}"
            );
        }
        println!("worst |MC - exact| / sigma = {worst:.2}");
    }

    proptest! {
        #[test]
        fn lens_volume_is_symmetric_bounded_and_decreasing_in_distance(
            r1 in 0.01f64..10.0, r2 in 0.01f64..10.0, t in 0.0f64..1.2, dt in 0.0f64..0.1
        ) {
            let d = t * (r1 + r2);
            let v = sphere_intersection_volume(r1, r2, d).unwrap();
            let w = sphere_intersection_volume(r2, r1, d).unwrap();
            prop_assert!((v - w).abs() <= 1e-12 * sphere_volume(r1.min(r2)));
            prop_assert!(v >= 0.0);
            prop_assert!(v <= sphere_volume(r1.min(r2)) * (1.0 + 1e-12));
            let v2 = sphere_intersection_volume(r1, r2, d + dt * (r1 + r2)).unwrap();
            prop_assert!(v2 <= v * (1.0 + 1e-12) + 1e-300);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A measurement sphere enclosing a whole non-overlapping packing sees
        /// exactly the sum of the sphere volumes; and the solid seen by any
        /// sphere never exceeds that sum.
        #[test]
        fn enclosing_sphere_counts_every_grain_whole(
            p in crate::strategies::sphere_packing(1..60, 0.05, 2e-3, 8e-3),
            c in crate::strategies::vector_in_box(0.02),
            r in 0.005f64..0.05,
        ) {
            let total: f64 = p.radii.iter().map(|&r| sphere_volume(r)).sum();
            let big = MeasurementSphere { centre: Vector3::zeros(), radius: 0.05 * 3f64.sqrt() + 1e-9 };
            let m = porosity_in_sphere(&p.positions, &p.radii, &big).unwrap();
            prop_assert!((m.solid_volume - total).abs() <= 1e-12 * total);
            prop_assert_eq!(m.n_intersecting, p.radii.len());
            if let Ok(part) = porosity_in_sphere(&p.positions, &p.radii, &MeasurementSphere { centre: c, radius: r }) {
                prop_assert!(part.solid_volume <= total * (1.0 + 1e-12));
                prop_assert!(part.porosity > 0.0 && part.porosity < 1.0);
            }
        }
    }

    #[test]
    fn lens_volume_is_continuous_at_tangency_and_containment() {
        let (r1, r2) = (1.0, 0.6);
        let eps = 1e-9;
        let inside = sphere_intersection_volume(r1, r2, 0.4 + eps).unwrap();
        assert_relative_eq!(inside, sphere_volume(0.6), max_relative = 1e-8);
        let touching = sphere_intersection_volume(r1, r2, 1.6 - eps).unwrap();
        assert!(touching < 1e-16);
        // equal spheres at d = r: lens = 5 pi r^3 / 12
        assert_relative_eq!(
            sphere_intersection_volume(1.0, 1.0, 1.0).unwrap(),
            5.0 * std::f64::consts::PI / 12.0,
            max_relative = 1e-14
        );
    }

    /// Simple cubic packing of touching spheres (radius a, spacing 2a) has
    /// solid fraction pi/6. Inside a measurement sphere of radius R the error
    /// comes only from the lattice's mismatch with the sphere surface; it
    /// shrinks as R grows.
    #[test]
    fn simple_cubic_lattice_porosity_tends_to_one_minus_pi_over_six() {
        let a = 1e-3;
        let target = 1.0 - std::f64::consts::PI / 6.0;
        let mut errors = vec![];
        for big in [4.3f64, 10.3, 25.3] {
            let big_r = big * 2.0 * a;
            let m = (big + 2.0).ceil() as i64;
            let mut pos = vec![];
            for i in -m..=m {
                for j in -m..=m {
                    for k in -m..=m {
                        pos.push(Vector3::new(i as f64, j as f64, k as f64) * 2.0 * a);
                    }
                }
            }
            let radii = vec![a; pos.len()];
            // off-centre so the sphere is not aligned with the lattice
            let sphere = MeasurementSphere {
                centre: Vector3::new(0.31, 0.17, 0.05) * a,
                radius: big_r,
            };
            let p = porosity_in_sphere(&pos, &radii, &sphere).unwrap();
            errors.push((p.porosity - target).abs());
        }
        println!("|n - (1 - pi/6)| for R/(2a) = 4.3, 10.3, 25.3: {errors:?}");
        // measured: 6.7e-4, 2.2e-4, 2.8e-5
        assert!(errors[0] < 2e-3 && errors[2] < 1e-4, "errors {errors:?}");
        assert!(
            errors[2] < errors[1] && errors[1] < errors[0],
            "errors {errors:?}"
        );
    }

    #[test]
    fn paper_sphere_and_void_ratio_helpers() {
        let s = MeasurementSphere::paper(Vector3::zeros(), 0.2).unwrap();
        assert_relative_eq!(s.radius, 0.095, max_relative = 1e-15);
        assert_relative_eq!(void_ratio_from_porosity(0.4).unwrap(), 0.4 / 0.6);
        assert!(void_ratio_from_porosity(1.0).is_err());
        // toyoura.md: e0 = 0.668 is Dr of about 81 % with the 1996 limits
        let dr = relative_density(0.668, 0.977, 0.597).unwrap();
        assert!((dr - 0.813).abs() < 1e-3, "Dr = {dr}");
        assert!(relative_density(0.7, 0.5, 0.6).is_err());
    }

    #[test]
    fn porosity_errors_name_bad_input() {
        let sph = MeasurementSphere {
            centre: Vector3::zeros(),
            radius: 1.0,
        };
        assert!(matches!(
            porosity_in_sphere(&[Vector3::zeros()], &[-1.0], &sph),
            Err(StatsError::NonPositiveRadius { index: 0, .. })
        ));
        assert!(matches!(
            porosity_in_sphere(&[Vector3::new(5.0, 0.0, 0.0)], &[1.0], &sph),
            Err(StatsError::EmptyMeasurementSphere { .. })
        ));
        assert!(matches!(
            porosity_in_sphere(&[Vector3::zeros()], &[2.0], &sph),
            Err(StatsError::SolidExceedsVolume { .. })
        ));
        assert!(matches!(
            porosity_in_sphere(&[Vector3::zeros()], &[], &sph),
            Err(StatsError::LengthMismatch { .. })
        ));
    }
}
