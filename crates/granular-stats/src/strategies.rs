//! proptest strategies for random inputs, reusable by other crates' tests
//! (enable this crate's `proptest` feature).
//!
//! All lengths are in m, velocities in m/s, rates in s^-1.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

/// Uniformly distributed unit vectors on the sphere (Archimedes: `z` uniform in
/// [-1, 1], azimuth uniform), dimensionless.
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0f64..=1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    })
}

/// Vectors with components in `[-half_extent, half_extent]`.
pub fn vector_in_box(half_extent: f64) -> impl Strategy<Value = Vector3<f64>> {
    let h = half_extent;
    (-h..=h, -h..=h, -h..=h).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// Smallest over largest eigenvalue of the centred scatter matrix of `points`
/// (1 for an isotropic cloud, 0 for a flat one).
pub fn scatter_eigen_ratio(points: &[Vector3<f64>]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let m = points.iter().fold(Matrix3::zeros(), |acc, p| {
        acc + (p - mean) * (p - mean).transpose()
    });
    let e = m.symmetric_eigen().eigenvalues;
    if e.max() > 0.0 {
        e.min() / e.max()
    } else {
        0.0
    }
}

/// Clouds of `n` points (n drawn from `sizes`) in a cube of half-width
/// `half_extent` whose centre is anywhere within `offset` of the origin, kept
/// only when genuinely three-dimensional (scatter eigenvalue ratio >= 1e-3), so
/// that a best-fit velocity gradient is well defined.
pub fn point_cloud(
    sizes: std::ops::Range<usize>,
    half_extent: f64,
    offset: f64,
) -> impl Strategy<Value = Vec<Vector3<f64>>> {
    (
        vector_in_box(offset),
        prop::collection::vec(vector_in_box(half_extent), sizes),
    )
        .prop_map(|(c, pts)| pts.into_iter().map(|p| p + c).collect::<Vec<_>>())
        .prop_filter("point cloud must be three-dimensional", |pts| {
            pts.len() >= 4 && scatter_eigen_ratio(pts) >= 1e-3
        })
}

/// An affine velocity field `v(x) = translation + gradient * x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineVelocityField {
    /// Velocity gradient `L_ab = d v_a / d x_b`, s^-1.
    pub gradient: Matrix3<f64>,
    /// Velocity at the origin, m/s.
    pub translation: Vector3<f64>,
}

impl AffineVelocityField {
    /// Velocity at `x` (m), m/s.
    pub fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.translation + self.gradient * x
    }
}

/// Affine velocity fields with gradient components in `[-max_rate, max_rate]`
/// (s^-1) and translation components in `[-max_speed, max_speed]` (m/s).
pub fn affine_velocity_field(
    max_rate: f64,
    max_speed: f64,
) -> impl Strategy<Value = AffineVelocityField> {
    (
        prop::array::uniform9(-max_rate..=max_rate),
        vector_in_box(max_speed),
    )
        .prop_map(|(g, t)| AffineVelocityField {
            gradient: Matrix3::from_row_slice(&g),
            translation: t,
        })
}

/// `n` radii (n from `sizes`) uniform in `[r_min, r_max]` (m, `0 < r_min < r_max`).
pub fn radii(
    sizes: std::ops::Range<usize>,
    r_min: f64,
    r_max: f64,
) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(r_min..=r_max, sizes)
}

/// A set of spheres that do not overlap, as plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct SpherePacking {
    /// Centres, m.
    pub positions: Vec<Vector3<f64>>,
    /// Radii, m.
    pub radii: Vec<f64>,
}

/// Loose random packings: `n` spheres (n from `sizes`) with radii uniform in
/// `[r_min, r_max]` (m), centres placed by random sequential addition inside
/// the cube `[-half_extent, half_extent]^3` (m, spheres entirely inside) with no
/// overlap. Generated from a proptest-drawn seed with `ChaCha8Rng`; draws
/// where the cube is too small to place every sphere within 1,000 attempts
/// each are rejected, so keep the solid fraction below about 0.2.
pub fn sphere_packing(
    sizes: std::ops::Range<usize>,
    half_extent: f64,
    r_min: f64,
    r_max: f64,
) -> impl Strategy<Value = SpherePacking> {
    (sizes, any::<u64>()).prop_filter_map(
        "cube too small for random sequential addition",
        move |(n, seed)| {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut positions: Vec<Vector3<f64>> = Vec::with_capacity(n);
            let mut radii: Vec<f64> = Vec::with_capacity(n);
            for _ in 0..n {
                let r = if r_max > r_min {
                    rng.gen_range(r_min..=r_max)
                } else {
                    r_min
                };
                let room = half_extent - r;
                if room <= 0.0 {
                    return None;
                }
                let mut placed = false;
                for _ in 0..1_000 {
                    let x = Vector3::new(
                        rng.gen_range(-room..=room),
                        rng.gen_range(-room..=room),
                        rng.gen_range(-room..=room),
                    );
                    let free = positions
                        .iter()
                        .zip(&radii)
                        .all(|(p, &q)| (p - x).norm() >= r + q);
                    if free {
                        positions.push(x);
                        radii.push(r);
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    return None;
                }
            }
            Some(SpherePacking { positions, radii })
        },
    )
}
