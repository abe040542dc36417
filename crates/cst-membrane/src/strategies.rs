//! proptest strategies for membrane inputs, reusable by other crates' tests
//! (enable the `proptest` feature).

use nalgebra::Vector3;
use proptest::prelude::*;

use crate::mesh::{cylinder, CylinderSpec, Mesh};

/// A point with coordinates in `[-scale, scale]` \[m\].
pub fn point(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A non-degenerate triangle in 3-D, coordinates in `[-scale, scale]` \[m\]: every angle
/// is above about 5 degrees (`2 A / l_max^2 > 0.05`), so shape-dependent constants stay
/// bounded.
pub fn triangle(scale: f64) -> impl Strategy<Value = [Vector3<f64>; 3]> {
    [point(scale), point(scale), point(scale)].prop_filter("well-shaped triangle", move |t| {
        let twice = (t[1] - t[0]).cross(&(t[2] - t[0])).norm();
        let l = (t[1] - t[0])
            .norm()
            .max((t[2] - t[1]).norm())
            .max((t[0] - t[2]).norm());
        l > 1e-3 * scale && twice > 0.05 * l * l
    })
}

/// Nodal displacements of size up to `amplitude` \[m\] for `n` nodes.
pub fn displacements(n: usize, amplitude: f64) -> impl Strategy<Value = Vec<Vector3<f64>>> {
    proptest::collection::vec(point(amplitude), n)
}

/// A small valid cylinder mesh (3..=8 around, 1..=4 along) with radius and height in
/// [0.05, 0.5] m, randomly translated. Valid for [`Mesh::new`] by construction.
pub fn small_cylinder_mesh() -> impl Strategy<Value = Mesh> {
    (
        3usize..=8,
        1usize..=4,
        0.05f64..0.5,
        0.05f64..0.5,
        -1.0f64..1.0,
    )
        .prop_map(|(nc, na, r, h, z0)| {
            cylinder(&CylinderSpec {
                radius: r,
                height: h,
                z0,
                n_circ: nc,
                n_axial: na,
            })
            .map(|c| c.mesh)
            .expect("generator parameters are in range")
        })
}
