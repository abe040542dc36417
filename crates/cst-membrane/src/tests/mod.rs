//! Unit and physics tests of the crate (inside the crate so that the proptest strategies,
//! gated by `cfg(test)`, are visible).

mod cylinder_pressure;
mod dynamics;
mod element_props;
mod mesh_checks;
mod sphere;
mod statics;
mod volume;

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Rotation by `angle` \[rad\] about `axis`.
pub(crate) fn rotation(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).matrix()
}

/// Largest vector norm in a slice.
pub(crate) fn max_norm(v: &[Vector3<f64>]) -> f64 {
    v.iter().map(|f| f.norm()).fold(0.0, f64::max)
}
