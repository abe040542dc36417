//! Errors of the membrane crate.
//!
//! Every variant names the offending value (node, element, parameter) and its doc says how
//! to fix the input. No function of this crate panics on user input.

use thiserror::Error;

/// Everything that can go wrong when building or running a membrane.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MembraneError {
    /// A scalar parameter is out of its physical range (negative modulus, Poisson ratio
    /// outside (-1, 0.5), non-finite value, zero divisions...).
    /// Fix: pass a value inside the range given in `reason`.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter (field name in the config struct).
        name: &'static str,
        /// The rejected value (converted to f64 for counts).
        value: f64,
        /// The accepted range.
        reason: &'static str,
    },

    /// The mesh has no node or no triangle. Fix: give at least one triangle.
    #[error("mesh is empty: {nodes} nodes, {triangles} triangles")]
    EmptyMesh {
        /// Number of nodes given.
        nodes: usize,
        /// Number of triangles given.
        triangles: usize,
    },

    /// A node coordinate (or an imposed position/velocity/force) is NaN or infinite.
    /// Fix: give finite values.
    #[error("non-finite value in `{what}` at node {node}")]
    NonFinite {
        /// Which input carried the value (e.g. "positions", "external_forces").
        what: &'static str,
        /// Index of the node.
        node: usize,
    },

    /// A triangle refers to a node index that does not exist. Fix the connectivity.
    #[error("triangle {element} refers to node {node} but the mesh has {n_nodes} nodes")]
    NodeIndexOutOfRange {
        /// Index of the triangle.
        element: usize,
        /// The bad node index.
        node: usize,
        /// Number of nodes of the mesh.
        n_nodes: usize,
    },

    /// A triangle lists the same node twice. Fix the connectivity.
    #[error("triangle {element} uses node {node} twice")]
    RepeatedNodeInElement {
        /// Index of the triangle.
        element: usize,
        /// The repeated node.
        node: usize,
    },

    /// A triangle has (nearly) zero area relative to its longest edge:
    /// `2 A / l_max^2 < 1e-8`. Fix: remove the sliver or remesh.
    #[error(
        "triangle {element} is degenerate: area {area} m^2 with longest edge {longest_edge} m"
    )]
    DegenerateElement {
        /// Index of the triangle.
        element: usize,
        /// Its area \[m^2\].
        area: f64,
        /// Its longest edge \[m\].
        longest_edge: f64,
    },

    /// Two triangles share an edge traversed in the same direction, i.e. one of them is
    /// inverted with respect to the other (its normal points to the other side).
    /// Fix: reverse the node order of `element` (or of `neighbour`).
    #[error("triangle {element} is inverted relative to its neighbour {neighbour} (shared edge {edge:?} has the same direction in both)")]
    InvertedElement {
        /// The triangle found second while scanning (the one reported as inverted).
        element: usize,
        /// The neighbour it disagrees with.
        neighbour: usize,
        /// The shared edge (node indices).
        edge: [usize; 2],
    },

    /// More than two triangles share one edge. A membrane surface must be a 2-manifold.
    /// Fix: split the mesh or remove the extra triangle.
    #[error("edge {edge:?} is shared by more than two triangles (third one: {element})")]
    NonManifoldEdge {
        /// The edge (node indices).
        edge: [usize; 2],
        /// The third triangle found on the edge.
        element: usize,
    },

    /// Two triangles have the same three nodes. Fix: remove `element`.
    #[error("triangle {element} duplicates triangle {duplicate_of}")]
    DuplicateElement {
        /// The later triangle.
        element: usize,
        /// The earlier identical triangle.
        duplicate_of: usize,
    },

    /// A node is not used by any triangle (it would have zero mass).
    /// Fix: remove it from the node list and renumber.
    #[error("node {node} is not used by any triangle")]
    UnusedNode {
        /// The unused node.
        node: usize,
    },

    /// Two nodes coincide (distance below 1e-9 of the mesh bounding-box diagonal), which
    /// usually means an unmerged seam. Fix: merge them and renumber the triangles.
    #[error("node {node} coincides with node {duplicate_of} (distance {distance} m)")]
    DuplicateNode {
        /// The later node.
        node: usize,
        /// The earlier node at the same place.
        duplicate_of: usize,
        /// Their distance \[m\].
        distance: f64,
    },

    /// A slice has the wrong length. Fix: pass one entry per node (or an empty slice
    /// where that is allowed).
    #[error("`{what}` has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },

    /// A node list passed as a pressure cap is not a closed boundary loop of the mesh traversed
    /// in the direction of the triangles. Fix: use `Mesh::boundary_loops()` or the rings of
    /// the cylinder generator.
    #[error("cap loop {cap}: {reason} (at position {position} of the loop)")]
    InvalidCap {
        /// Index of the cap in the given list.
        cap: usize,
        /// Position in the loop where the problem was found.
        position: usize,
        /// What is wrong.
        reason: &'static str,
    },

    /// The requested time step exceeds the stable estimate of the explicit scheme.
    /// Fix: use a smaller step, raise the mass scaling, or call `step_forced` if you know
    /// the estimate is too conservative for your case.
    #[error(
        "time step {dt} s exceeds the critical step {critical} s (limited by triangle {element})"
    )]
    TimeStepTooLarge {
        /// Requested step \[s\].
        dt: f64,
        /// Estimated critical step \[s\].
        critical: f64,
        /// Triangle that limits it.
        element: usize,
    },

    /// The explicit integration blew up: a node got a non-finite state or a speed above
    /// the divergence bound. The state is left at the last good step. Fix: the membrane is
    /// too soft for its load or the step too large: a stiffer or thicker membrane (larger
    /// `E t`), more damping, or a smaller step; check the loads.
    #[error("integration diverged at step {step}: node {node} has speed {speed} m/s (bound {bound} m/s); the membrane is too soft for its load or the step too large: use a stiffer or thicker membrane (larger E t), more damping or a smaller time step")]
    Diverged {
        /// Step counter at which it happened.
        step: u64,
        /// The first offending node.
        node: usize,
        /// Its speed \[m/s\] (NaN if non-finite).
        speed: f64,
        /// The speed bound \[m/s\].
        bound: f64,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, MembraneError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MembraneError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}
