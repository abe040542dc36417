//! proptest strategies reusable by other crates' tests (feature `proptest`).

use crate::Vec3;
use proptest::prelude::*;

/// A random unit vector: a point of the cube `[-1, 1]^3` outside a small ball, normalised
/// (not exactly uniform on the sphere; enough for property tests).
pub fn unit_vector() -> impl Strategy<Value = Vec3> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("not too short", |(x, y, z)| x * x + y * y + z * z > 0.01)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize())
}

/// A random vector with components in `[-a, a]`.
pub fn vector(a: f64) -> impl Strategy<Value = Vec3> {
    (-a..a, -a..a, -a..a).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Two overlapping spheres: `(x1, r1, x2, r2)` \[m\], radii in [1, 10] mm, overlap between
/// 0.01 % and 5 % of the smaller radius.
pub fn overlapping_pair() -> impl Strategy<Value = (Vec3, f64, Vec3, f64)> {
    (
        vector(0.05),
        1e-3f64..1e-2,
        1e-3f64..1e-2,
        unit_vector(),
        1e-4f64..0.05,
    )
        .prop_map(|(x1, r1, r2, n, frac)| {
            let d = r1 + r2 - frac * r1.min(r2);
            (x1, r1, x1 + d * n, r2)
        })
}

/// A random dense cluster: `n` spheres with radii in `[r_min, 2 r_min]` placed on a jittered
/// cubic lattice of spacing `2 r_min` inside a cube (so many pairs overlap). Returns
/// `(positions, radii)` \[m\].
pub fn dense_cluster(n: usize, r_min: f64) -> impl Strategy<Value = (Vec<Vec3>, Vec<f64>)> {
    let side = (n as f64).cbrt().ceil() as usize;
    (
        proptest::collection::vec(vector(0.4 * r_min), n),
        proptest::collection::vec(r_min..2.0 * r_min, n),
    )
        .prop_map(move |(jit, radii)| {
            let pos = (0..n)
                .map(|k| {
                    let (x, y, z) = (k % side, (k / side) % side, k / (side * side));
                    Vec3::new(x as f64, y as f64, z as f64) * (2.0 * r_min) + jit[k]
                })
                .collect();
            (pos, radii)
        })
}
