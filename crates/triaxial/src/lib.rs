//! # triaxial
//!
//! **Not implemented yet.** It will hold sample preparation, the drained/undrained monotonic and cyclic protocols, records (CSV, VTK) and progress reporting (SPEC §4.9, §6).
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: the thin top of the workspace; it uses every other crate.
