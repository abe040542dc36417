//! # triaxial
//!
//! The thin top of the `dem-triaxial` workspace (SPEC §4.9, §6): it composes the engine
//! (`dem-core`), the boundaries (`boundary-conditions`), the measurements
//! (`granular-stats`) and the pore-pressure model (`undrained-biot`) into the tests a
//! researcher runs, and writes what they measure.
//!
//! - [`sample`]: a [`SampleSpec`] (serde, one JSON file) → seeded contact-free cloud with
//!   the Toyoura (or any) grading scaled to the specimen → isotropic compaction with a
//!   preparation friction → shearing law → [`PreparedSample`] (save/load as JSON);
//!   [`prepare_one_pass`] reaches a target void ratio in one compaction whose preparation
//!   friction is steered down ([`prepare_to_void_ratio`]: a regula falsi, each trial a
//!   full preparation).
//! - [`protocol`]: [`run_monotonic`] (drained, undrained with undrained-biot, constant
//!   volume) and [`run_cyclic`] (stress-controlled deviator cycles with CSR, cycle /
//!   double-amplitude / r_u stops), each checking the inertia number ([`QuasiStatic`]).
//! - [`record`]: [`Record`] rows with every SPEC §6 field and a CSV form with units that
//!   reads back bitwise; [`vtk`]: legacy VTK particles and triangle meshes for ParaView;
//!   [`progress`]: a rate-limited progress line.
//!
//! - [`config`]: the examples' configurations (serde, TOML files in `examples/configs/`)
//!   and their one command-line parser ([`config::from_args`]).
//! - `plot` (feature `plots`): SVG line charts of records (q, eps_v, u against eps_a, the
//!   stress path, the two platens' deviators).
//! - [`membrane`]: [`MembraneSettings`], every setting of the FlexibleMembrane boundary in
//!   one serialisable struct (mesh density relative to the grain size, damping, mass
//!   scaling, frictions, consolidation tolerance).
//!
//! Boundaries: RigidBox, PeriodicCell (box shapes) and FlexibleMembrane (cylinder shape):
//! the membrane sample is compacted in a rigid cylinder, the membrane is installed at the
//! compacted geometry and the sample consolidated under the cell pressure; its porosity is
//! measured in the 95 % measurement sphere. Not on the membrane: the constant-volume test
//! ([`TriaxialError::Unsupported`]: use a stiff Biot fluid). Every prepared sample, the
//! membrane's included, saves to JSON and reloads to the same bits.
//!
//! # Conventions
//! SI units (m, s, kg, N, Pa, J). **Compression positive** for every public stress and
//! strain (SPEC §3): `eps_a = -dH/H0`, `eps_v = -dV/V0` (contraction > 0), `u > 0` when the
//! sample tends to contract, `p' = (s_a + 2 s_r)/3`, `q = s_a - s_r`, where `s_a`, `s_r` are
//! the effective stresses the boundary measures and the cell pressure is total. Z is axial.
//! Runs are bitwise identical with 1 or N rayon threads (tested).
//!
//! # Example
//! A 60-grain sample in a rigid box, consolidated to 100 kPa and sheared drained to 0.2 %
//! axial strain (a fast, dynamic rate: the inertia-number warning is expected):
//! ```
//! use boundary_conditions::BoundaryKind;
//! use triaxial::{prepare, MonotonicConfig, SampleSpec, SpecimenShape};
//!
//! let shape = SpecimenShape::Box { width_x: 0.03, width_y: 0.03, height: 0.045 };
//! let mut spec = SampleSpec::new(BoundaryKind::RigidBox, shape, 60, 100e3);
//! spec.preparation_friction = 0.3;
//! spec.shear_law.mu_r = 0.0;
//! let sample = prepare(&spec)?;
//! assert!((sample.report.stresses[0] / 100e3 - 1.0).abs() < 0.01);
//!
//! let result = sample.run_monotonic(&MonotonicConfig::drained(100e3, 1.0, 0.002))?;
//! let last = result.records.last().unwrap();
//! assert!(last.eps_a >= 0.002 && last.q > 0.0, "compression positive: q = {}", last.q);
//! assert!(!result.warnings.is_empty(), "I > 1e-4 is reported");
//! println!("{}", triaxial::to_csv(&result.records, &[]));
//! # Ok::<(), triaxial::TriaxialError>(())
//! ```

pub mod checkpoint;
pub mod config;
mod error;
mod files;
pub use files::check_writable_dir;
pub mod measure;
pub mod membrane;
#[cfg(feature = "plots")]
pub mod plot;
pub use membrane::{MembraneInertia, MembraneSettings};
pub mod progress;
pub mod record;
pub mod vtk;

pub use error::{error_chain, Result, TriaxialError};
pub use progress::Progress;
pub use record::{
    csv_header, csv_row, read_csv, read_csv_file, to_csv, write_csv_file, Record, COLUMNS,
};
pub mod sample;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;
pub use sample::{
    generate_cloud, porosity_in_measurement_sphere, preparation_speed_cap, prepare,
    prepare_one_pass, prepare_one_pass_reporting, prepare_to_void_ratio,
    prepare_to_void_ratio_reporting, specimen_measurement_sphere, Cloud, FrictionTrial,
    OnePassConfig, PorosityMeasure, PreparationReport, PreparedSample, PsdChoice, SampleBoundary,
    SampleSpec, Sizing, SpecimenShape, VoidRatioSearch,
};
pub mod protocol;
pub use protocol::{
    run_cyclic, run_monotonic, CyclicConfig, Drainage, Fluid, InertiaPolicy, MonotonicConfig,
    QuasiStatic, RecordConfig, StopReason, TestResult, VolumeSource, VtkSnapshot,
};
