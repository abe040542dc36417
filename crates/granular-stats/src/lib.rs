//! # granular-stats
//!
//! **Not implemented yet.** It will hold the measurements of SPEC §4.5–4.7 on plain slices: coordination number, fabric and anisotropy, Love–Weber stress, best-fit strain, porosity in a measurement sphere, PSD.
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: a leaf crate with no dependency on `dem-core`, so anyone's DEM data can use it.
