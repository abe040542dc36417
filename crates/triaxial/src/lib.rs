//! # triaxial
//!
//! The thin top of the `dem-triaxial` workspace (SPEC §4.9, §6): records and output for
//! now; sample preparation and the protocols follow.
//!
//! # Conventions
//! SI units; compression positive for every public stress and strain (SPEC §3); Z axial.

mod error;
pub mod progress;
pub mod record;
pub mod vtk;

pub use error::{Result, TriaxialError};
pub use progress::Progress;
pub use record::{csv_header, read_csv, read_csv_file, to_csv, write_csv_file, Record, COLUMNS};
pub mod sample;
pub use sample::{
    generate_cloud, prepare, prepare_to_void_ratio, Cloud, PreparationReport, PreparedSample,
    PsdChoice, SampleBoundary, SampleSpec, Sizing, SpecimenShape, VoidRatioSearch,
};
pub mod protocol;
pub use protocol::{
    run_cyclic, run_monotonic, CyclicConfig, Drainage, Fluid, InertiaPolicy, MonotonicConfig,
    QuasiStatic, RecordConfig, StopReason, TestResult, VolumeSource, VtkSnapshot,
};
