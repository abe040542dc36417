//! Umbrella package of the DEM–FEM triaxial workspace.
//!
//! It re-exports the member crates so the root `examples/`, `benches/` and `tests/`
//! can use them under one name; it adds no code of its own. Research code should
//! depend on the member crates directly (`cargo add dem-core`, ...).
//!
//! ```
//! // Member crates are reachable as modules of the umbrella:
//! use dem_triaxial::{dem_core, granular_stats};
//! ```

pub use boundary_conditions;
pub use cst_membrane;
pub use dem_core;
pub use dem_fem_coupling;
pub use granular_stats;
pub use triaxial;
pub use undrained_biot;
