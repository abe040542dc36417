#![doc = include_str!("../README.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]

pub mod checkpoint;
#[cfg(feature = "examples")]
#[cfg_attr(docsrs, doc(cfg(feature = "examples")))]
pub mod config;
mod error;
mod files;
pub use files::check_writable_dir;
pub mod measure;
pub mod membrane;
#[cfg(feature = "plots")]
pub mod plot;
pub use membrane::{MembraneInertia, MembraneSettings};
pub mod preset;
pub use preset::{Preset, PresetTarget, PresetValues};
pub mod progress;
pub mod record;
pub mod vtk;

pub use error::{error_chain, Result, TriaxialError};
pub use progress::Progress;
pub use record::{
    at_axial_strain, csv_header, csv_row, read_csv, read_csv_file, thin_by_axial_strain, to_csv,
    write_csv_file, Comparison, Record, Summary, COLUMNS,
};
pub mod sample;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;
pub use sample::{
    generate_cloud, porosity_in_measurement_sphere, preparation_speed_cap, prepare,
    prepare_one_pass, prepare_one_pass_reporting, prepare_to_void_ratio,
    prepare_to_void_ratio_reporting, specimen_measurement_sphere, Cloud, FrictionTrial,
    OnePassConfig, PorosityMeasure, PreparationReport, PreparedSample, PsdChoice, SampleBoundary,
    SampleSpec, Sizing, SpecimenShape, VoidRatioSearch, VoidRatioTarget,
};
pub mod protocol;
pub use protocol::{
    run_cyclic, run_monotonic, CyclicConfig, Drainage, Fluid, InertiaPolicy, MonotonicConfig,
    QuasiStatic, RecordConfig, StopReason, TestResult, VolumeSource, VtkSnapshot,
    MAX_TEST_SAFETY_FACTOR,
};
