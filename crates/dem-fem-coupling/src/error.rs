//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in this crate. Each variant names the offending
/// value and says how to fix the input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CouplingError {
    /// An input number is NaN or infinite.
    /// Fix: check the upstream state (a diverged step, an uninitialised value).
    #[error("{what} is not finite: {value}")]
    NonFinite {
        /// Which input (e.g. "contact force x").
        what: &'static str,
        /// The value received.
        value: f64,
    },
    /// The triangle has (near) zero area: twice its area is at most
    /// [`crate::DEGENERACY_TOLERANCE`] times its longest edge squared, so its
    /// normal and barycentric coordinates are undefined.
    /// Fix: remesh, or remove the collapsed element from the contact mesh.
    #[error(
        "degenerate triangle: twice its area {doubled_area:e} m^2 is at most \
         {tolerance:e} x longest edge^2 ({longest_edge:e} m)^2"
    )]
    DegenerateTriangle {
        /// Twice the triangle's area, m².
        doubled_area: f64,
        /// Its longest edge, m.
        longest_edge: f64,
        /// Relative tolerance applied, dimensionless.
        tolerance: f64,
    },
    /// The contact point lies outside the triangle: its smallest barycentric
    /// coordinate is below `-tolerance`.
    /// Fix: pass the closest point on the triangle (see
    /// [`crate::sphere_triangle::closest_point_on_triangle`]), or the right triangle.
    #[error(
        "contact point outside the triangle: barycentric coordinate {barycentric:e} \
         of node {node} is below -{tolerance:e}"
    )]
    ContactPointOutside {
        /// Local node index (0, 1, 2) whose coordinate is negative.
        node: usize,
        /// That barycentric coordinate, dimensionless.
        barycentric: f64,
        /// Tolerance applied, dimensionless.
        tolerance: f64,
    },
    /// The contact point is off the triangle's plane by more than
    /// `tolerance` × longest edge.
    /// Fix: pass the closest point on the triangle, not the sphere centre.
    #[error("contact point is {distance:e} m off the triangle plane, more than {tolerance:e} m")]
    ContactPointOffPlane {
        /// Signed distance from the plane along the right-hand normal, m.
        distance: f64,
        /// Absolute tolerance applied (relative tolerance × longest edge), m.
        tolerance: f64,
    },
    /// Barycentric coordinates that do not sum to one.
    /// Fix: normalise them, or compute them with this crate's functions.
    #[error("barycentric coordinates sum to {sum}, not 1 (tolerance {tolerance:e})")]
    BarycentricSum {
        /// The sum received.
        sum: f64,
        /// Tolerance applied.
        tolerance: f64,
    },
    /// A sphere radius that is not strictly positive.
    /// Fix: radii are in m and must be > 0.
    #[error("sphere {sphere} has radius {radius} m; it must be > 0")]
    InvalidRadius {
        /// Sphere index (0 for a single-sphere call).
        sphere: usize,
        /// The radius received, m.
        radius: f64,
    },
    /// A configuration value out of range.
    /// Fix: see the documentation of the named field.
    #[error("configuration value {name} = {value} is invalid: {reason}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Value received.
        value: f64,
        /// The allowed range.
        reason: &'static str,
    },
    /// A triangle refers to a node that does not exist.
    /// Fix: triangles index into the node array (0-based).
    #[error("triangle {triangle} refers to node {node}, but there are only {node_count} nodes")]
    NodeIndexOutOfRange {
        /// Triangle index.
        triangle: usize,
        /// The bad node index.
        node: u32,
        /// Number of nodes supplied.
        node_count: usize,
    },
    /// A triangle index (e.g. in a candidate list) that does not exist.
    /// Fix: candidate lists index into the triangle array (0-based).
    #[error("triangle index {triangle} out of range: there are {triangle_count} triangles")]
    TriangleIndexOutOfRange {
        /// The bad triangle index.
        triangle: u32,
        /// Number of triangles supplied.
        triangle_count: usize,
    },
    /// The broad-phase lists are out of date: a sphere or node moved
    /// `displacement` m since they were built, more than half the skin, so they
    /// may miss contacts.
    /// Fix: call `GridBroadPhase::update` with the current positions first.
    #[error(
        "broad phase is stale: something moved {displacement:e} m since its build, \
         more than half the skin ({limit:e} m)"
    )]
    StaleBroadPhase {
        /// Largest sphere or node displacement since the build, m.
        displacement: f64,
        /// Half the skin, m.
        limit: f64,
    },
    /// A grain passed through the membrane: its centre is on the wrong side of
    /// the triangle it touches (the side the grains must not reach, see
    /// [`crate::binding::GrainSide`]), `depth` m beyond the triangle's plane, with an
    /// overlap of at least half its radius (a shallower wrong-side contact is a fold or
    /// a turned-over triangle, not a crossing: see the binding module's docs).
    /// Fix: a smaller time step, a finer mesh (element edge at most the grain
    /// diameter), a stiffer or heavier membrane, or a lower cell pressure.
    #[error(
        "grain {sphere} passed through the membrane at triangle {triangle}: its centre is \
         {depth:e} m on the wrong side"
    )]
    GrainPassedThrough {
        /// Sphere (particle) index.
        sphere: u32,
        /// Triangle it touches.
        triangle: u32,
        /// Distance of the centre beyond the triangle's plane, m (> 0).
        depth: f64,
    },
    /// The law given for the sphere–membrane contact has rolling resistance;
    /// the paper's membrane contact has none (Section 3.1).
    /// Fix: pass the surface version of the law (rolling coefficient 0).
    #[error("membrane contact law has rolling stiffness {rolling} N m/rad; it must be 0")]
    RollingResistanceNotAllowed {
        /// Rolling stiffness the law reports for a grain against a shell, N·m/rad.
        rolling: f64,
    },
    /// dem-core refused a force (index out of range, non-finite force).
    /// Fix: see the message; usually a diverged state upstream.
    #[error("engine refused a force: {0}")]
    Engine(String),
    /// Two parallel input slices have different lengths.
    /// Fix: pass one entry per sphere (or node) in each slice.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length received.
        got: usize,
    },
}

/// Returns `Err(NonFinite)` if any component of `v` is NaN or infinite.
pub(crate) fn check_finite_vec(
    what: &'static str,
    v: &nalgebra::Vector3<f64>,
) -> Result<(), CouplingError> {
    for &value in v.iter() {
        if !value.is_finite() {
            return Err(CouplingError::NonFinite { what, value });
        }
    }
    Ok(())
}
