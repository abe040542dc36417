//! Velocity of the contact point on a moving triangle, and the sphere–shell
//! relative velocity that the contact law integrates into the shear
//! displacement (design §5: "the relative velocity uses the contact point's
//! velocity interpolated from the nodes").
//!
//! A CST element's displacement field is linear, so the velocity of its material
//! point with barycentric coordinates λ is exactly Σ λ_i **v**_i; in particular a
//! rigid motion of the nodes (**v**_i = **V** + **Ω** × **x**_i) gives
//! **V** + **Ω** × **c**.

use nalgebra::Vector3;

use crate::geometry::combine;

/// Velocity, m/s, of the triangle's material point with barycentric coordinates
/// `barycentric` (dimensionless, summing to 1), from its node velocities
/// `node_velocities` (m/s, same node order).
pub fn interpolate_velocity(
    barycentric: &[f64; 3],
    node_velocities: &[Vector3<f64>; 3],
) -> Vector3<f64> {
    combine(barycentric, node_velocities)
}

/// Velocity, m/s, of the sphere's material point at the contact point minus that
/// of the triangle there: `v + ω × (c − x) − Σ λ_i v_i`.
///
/// * `sphere_velocity` (m/s), `sphere_angular_velocity` (rad/s) and
///   `sphere_centre` (m) describe the sphere;
/// * `contact_point` (m) is the contact point **c** on the triangle (the shell has
///   no thickness, R2 = 0, so the sphere's surface point is taken at **c**: the
///   lever arm is **c** − **x**, of length radius − overlap, as in a
///   sphere–wall contact);
/// * `barycentric` and `node_velocities` (m/s) give the triangle's velocity there.
///
/// Sign: this is the sphere's velocity relative to the shell; its component
/// along the contact normal (from the shell to the sphere) is negative while the
/// sphere approaches.
pub fn relative_velocity(
    sphere_velocity: &Vector3<f64>,
    sphere_angular_velocity: &Vector3<f64>,
    sphere_centre: &Vector3<f64>,
    contact_point: &Vector3<f64>,
    barycentric: &[f64; 3],
    node_velocities: &[Vector3<f64>; 3],
) -> Vector3<f64> {
    sphere_velocity + sphere_angular_velocity.cross(&(contact_point - sphere_centre))
        - interpolate_velocity(barycentric, node_velocities)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strategies::{barycentric, triangle, vector};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn rigid_motion_of_the_nodes_interpolates_exactly(
            x in triangle(0.01, 0.1, 0.05),
            l in barycentric(),
            v in vector(1.0),
            w in vector(10.0),
        ) {
            let nv = [v + w.cross(&x[0]), v + w.cross(&x[1]), v + w.cross(&x[2])];
            let c = x[0] * l[0] + x[1] * l[1] + x[2] * l[2];
            let got = interpolate_velocity(&l, &nv);
            let want = v + w.cross(&c);
            prop_assert!((got - want).norm() <= 1e-14 * (v.norm() + w.norm()));
        }

        #[test]
        fn a_sphere_moving_rigidly_with_the_triangle_has_no_relative_velocity(
            x in triangle(0.01, 0.1, 0.05),
            l in barycentric(),
            v in vector(1.0),
            w in vector(10.0),
            offset in 0.001..0.01f64,
        ) {
            let n = (x[1] - x[0]).cross(&(x[2] - x[0])).normalize();
            let c = x[0] * l[0] + x[1] * l[1] + x[2] * l[2];
            let centre = c + n * offset;
            let nv = [v + w.cross(&x[0]), v + w.cross(&x[1]), v + w.cross(&x[2])];
            let rel = relative_velocity(&(v + w.cross(&centre)), &w, &centre, &c, &l, &nv);
            prop_assert!(rel.norm() <= 1e-14 * (v.norm() + w.norm()));
        }
    }

    #[test]
    fn sliding_and_approach_signs() {
        let l = [1.0 / 3.0; 3];
        let still = [Vector3::zeros(); 3];
        let centre = Vector3::new(0.0, 0.0, 0.01);
        let c = Vector3::zeros();
        // Approaching the shell along -n (n = +z): negative normal component.
        let rel = relative_velocity(
            &Vector3::new(0.0, 0.0, -0.5),
            &Vector3::zeros(),
            &centre,
            &c,
            &l,
            &still,
        );
        assert_eq!(rel, Vector3::new(0.0, 0.0, -0.5));
        // Rolling without slip on a fixed shell: v = -ω × (c - x) cancels.
        let w = Vector3::new(0.0, 2.0, 0.0);
        let v = -w.cross(&(c - centre));
        let rel = relative_velocity(&v, &w, &centre, &c, &l, &still);
        assert!(rel.norm() < 1e-16);
        // Shell moving under a still sphere: relative velocity is minus its velocity.
        let moving = [Vector3::new(0.3, 0.0, 0.0); 3];
        let rel = relative_velocity(
            &Vector3::zeros(),
            &Vector3::zeros(),
            &centre,
            &c,
            &l,
            &moving,
        );
        assert!((rel - Vector3::new(-0.3, 0.0, 0.0)).norm() < 1e-16);
    }
}
