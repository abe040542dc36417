//! proptest strategies for random triangles, contact points and loads, for this
//! crate's tests and for other crates' (enable the `proptest` feature).

use nalgebra::Vector3;
use proptest::prelude::*;

/// A vector with components uniform in `[-scale, scale]`.
pub fn vector(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// Twice the area over the longest edge squared: 0 for a degenerate triangle,
/// √3/2 for an equilateral one.
pub fn shape_quality(x: &[Vector3<f64>; 3]) -> f64 {
    let a2 = (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
    let l = (x[1] - x[0])
        .norm()
        .max((x[2] - x[1]).norm())
        .max((x[0] - x[2]).norm());
    a2 / (l * l)
}

/// A triangle with nodes in a cube of half-side `scale` (m) around a random
/// centre within `offset` (m) of the origin, arbitrarily oriented, with shape
/// quality (see [`shape_quality`]) at least `min_quality`.
pub fn triangle(
    scale: f64,
    offset: f64,
    min_quality: f64,
) -> impl Strategy<Value = [Vector3<f64>; 3]> {
    (vector(offset), vector(scale), vector(scale), vector(scale))
        .prop_map(|(o, a, b, c)| [o + a, o + b, o + c])
        .prop_filter("well-shaped triangle", move |x| {
            shape_quality(x) >= min_quality
        })
}

/// Barycentric coordinates of a point inside or on a triangle, with a fair share
/// of points on edges (one coordinate exactly 0) and at vertices.
pub fn barycentric() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        6 => (0.0..1.0f64, 0.0..1.0f64).prop_map(|(u, v)| {
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            [1.0 - u - v, u, v]
        }),
        2 => (0usize..3, 0.0..1.0f64).prop_map(|(k, t)| {
            let mut l = [0.0; 3];
            l[k] = 1.0 - t;
            l[(k + 1) % 3] = t;
            l
        }),
        1 => (0usize..3).prop_map(|k| {
            let mut l = [0.0; 3];
            l[k] = 1.0;
            l
        }),
    ]
}
