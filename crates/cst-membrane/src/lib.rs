//! # cst-membrane
//!
//! **Not implemented yet.** It will hold the constant-strain-triangle membrane FEM of SPEC §4.3.
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: a leaf crate that knows nothing of particles; `dem-fem-coupling` couples it to `dem-core`.
