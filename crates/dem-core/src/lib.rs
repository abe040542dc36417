//! # dem-core
//!
//! **Not implemented yet.** It will hold the particle store, contact laws, neighbour search and integrator of SPEC §4.1–4.2.
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: the leaf every DEM crate stands on.
