//! # undrained-biot
//!
//! **Not implemented yet.** It will hold the excess pore pressure update du = (K_f/n) alpha d(eps_v) with K_f models behind a trait (SPEC §4.6).
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: a leaf crate; `triaxial` uses it for undrained tests.
