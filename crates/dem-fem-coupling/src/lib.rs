//! # dem-fem-coupling
//!
//! **Not implemented yet.** It will hold the sphere–triangle contact between `dem-core` particles and a `cst-membrane` mesh (face, edge and vertex, one contact per sphere and surface patch, shear history on deforming triangles) and the analytic reduction of the contact force and moment to three nodal forces (paper Section 2.2).
//!
//! This crate is an empty member of the workspace so the layout of `SPEC.md` §2
//! exists from the start; it exports nothing and nothing in it pretends to work.
//! Its place in the workspace: it uses `dem-core` and `cst-membrane`, and `boundary-conditions` uses it for the flexible membrane.
