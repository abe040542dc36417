//! Volume of the convex hull of a point set (grain centres).
//!
//! A volume measure of a granular sample that depends on the grains only: on a
//! membrane sample the Eq. 8 volume also moves with the membrane's sag into the
//! surface voids, which grows as the skeleton dilates and opens those voids, while
//! the hull of the grain centres follows the skeleton's outline. Being convex, it
//! spans the concave parts of a sample's outline (a kinked shear band, a waist), so
//! read it as a skeleton measure, not as the volume of the sample.

use crate::error::{check_vectors, Result, StatsError};
use nalgebra::Vector3;
use parry3d_f64::na::Point3;
use parry3d_f64::transformation::try_convex_hull;

/// Volume \[m^3\] of the convex hull of `points` \[m\] (quickhull, parry3d), from the
/// hull's triangles by the divergence theorem, `|sum a . (b x c)| / 6`.
///
/// # Errors
/// [`StatsError::TooFew`] for fewer than 4 points, [`StatsError::NonFinite`] for a
/// NaN or infinite coordinate, [`StatsError::DegenerateHull`] for points that span no
/// volume.
///
/// ```
/// use granular_stats::convex_hull_volume;
/// use nalgebra::Vector3;
/// let cube: Vec<Vector3<f64>> = (0..8)
///     .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
///     .collect();
/// assert!((convex_hull_volume(&cube).unwrap() - 1.0).abs() < 1e-12);
/// ```
pub fn convex_hull_volume(points: &[Vector3<f64>]) -> Result<f64> {
    if points.len() < 4 {
        return Err(StatsError::TooFew {
            what: "convex hull points",
            min: 4,
            got: points.len(),
        });
    }
    check_vectors("convex hull point", points)?;
    // Centred first: the hull and the volume sum then work on coordinates of the
    // sample's size, not of its distance from the origin.
    let c = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let pts: Vec<Point3<f64>> = points.iter().map(|x| Point3::from(x - c)).collect();
    let (vertices, triangles) = try_convex_hull(&pts).map_err(|e| StatsError::DegenerateHull {
        points: points.len(),
        reason: format!("{e:?}"),
    })?;
    let six_v: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize].coords);
            a.dot(&b.cross(&c))
        })
        .sum();
    let volume = six_v.abs() / 6.0;
    let extent = points.iter().map(|x| (x - c).norm()).fold(0.0, f64::max);
    // Coplanar input can come back as a flat, closed hull of zero volume.
    if volume <= 1e-12 * (extent * extent * extent) {
        return Err(StatsError::DegenerateHull {
            points: points.len(),
            reason: format!("volume {volume:e} m^3 for an extent of {extent:e} m"),
        });
    }
    Ok(volume)
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // tolerances only, not results
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn points_on_a_sphere_give_the_sphere_volume_at_second_order() {
        // Fibonacci points: the inscribed polyhedron's volume deficit falls as 1/n.
        let sphere = |n: usize| -> Vec<Vector3<f64>> {
            let g = PI * (3.0 - 5f64.sqrt());
            (0..n)
                .map(|k| {
                    let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                    let r = (1.0 - z * z).sqrt();
                    let t = g * k as f64;
                    Vector3::new(r * t.cos(), r * t.sin(), z) * 0.02
                })
                .collect()
        };
        let exact = 4.0 / 3.0 * PI * 0.02f64.powi(3);
        let d1 = 1.0 - convex_hull_volume(&sphere(500)).unwrap() / exact;
        let d2 = 1.0 - convex_hull_volume(&sphere(2000)).unwrap() / exact;
        assert!(d1 > 0.0 && d2 > 0.0, "inscribed: {d1} {d2}");
        assert!(d2 < 4e-3, "{d2}");
        assert!((d1 / d2 - 4.0).abs() < 0.4, "ratio {}", d1 / d2);
    }

    #[test]
    fn interior_points_do_not_change_the_hull_and_bad_input_is_an_error() {
        let mut pts: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                Vector3::new(
                    (k & 1) as f64 * 0.1,
                    ((k >> 1) & 1) as f64 * 0.2,
                    ((k >> 2) & 1) as f64 * 0.3,
                )
            })
            .collect();
        let box_volume = convex_hull_volume(&pts).unwrap();
        assert!((box_volume - 0.006).abs() < 1e-15);
        pts.extend((1..50).map(|k| Vector3::new(0.05, 0.1, 0.3 * k as f64 / 50.0)));
        assert!((convex_hull_volume(&pts).unwrap() - box_volume).abs() < 1e-15);
        let flat: Vec<_> = pts.iter().map(|x| Vector3::new(x.x, x.y, 0.0)).collect();
        assert!(matches!(
            convex_hull_volume(&flat),
            Err(StatsError::DegenerateHull { .. })
        ));
        assert!(matches!(
            convex_hull_volume(&pts[..3]),
            Err(StatsError::TooFew { got: 3, .. })
        ));
        pts[5].y = f64::NAN;
        assert!(matches!(
            convex_hull_volume(&pts),
            Err(StatsError::NonFinite { index: 5, .. })
        ));
    }

    proptest! {
        #[test]
        fn hull_volume_is_invariant_under_rigid_motion_and_scales_as_the_cube(
            seed in 0u64..1000,
            angle in 0.0f64..6.2,
            shift in prop::array::uniform3(-10.0f64..10.0),
            scale in 0.1f64..10.0,
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let pts: Vec<Vector3<f64>> = (0..60)
                .map(|_| Vector3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * 0.05)
                .collect();
            let v = convex_hull_volume(&pts).unwrap();
            // Inside the unit-cube box it spans, and above the largest of a few tetrahedra.
            prop_assert!(v <= 0.05f64.powi(3) * (1.0 + 1e-12));
            let tet = ((pts[1] - pts[0]).dot(&(pts[2] - pts[0]).cross(&(pts[3] - pts[0])))).abs() / 6.0;
            prop_assert!(v >= tet * (1.0 - 1e-12));
            let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), angle)
                * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.5 * angle);
            let s = Vector3::from(shift);
            let moved: Vec<_> = pts.iter().map(|x| rot * x * scale + s).collect();
            let vm = convex_hull_volume(&moved).unwrap();
            prop_assert!((vm / (v * scale.powi(3)) - 1.0).abs() < 1e-9, "{} vs {}", vm, v * scale.powi(3));
        }
    }
}
