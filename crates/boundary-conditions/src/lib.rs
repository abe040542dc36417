//! # boundary-conditions
//!
//! **Not implemented yet.** It will hold the one trait through which a triaxial test drives a specimen boundary, and its implementations `RigidBox`, `PeriodicCell` and `FlexibleMembrane` (SPEC §4.8).
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: it uses `dem-core`, `cst-membrane`, `dem-fem-coupling` and `granular-stats`; `triaxial` uses it.
