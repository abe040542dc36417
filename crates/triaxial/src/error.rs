//! The crate's error type.

/// Everything that can go wrong when preparing a sample, running a protocol or reading and
/// writing output. Each variant names the bad value and says how to fix it; nothing in this
/// crate panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TriaxialError {
    /// A configuration number is outside its admissible range (or NaN).
    /// Fix: see the field's documentation for its range and unit.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Field name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Admissible range.
        reason: &'static str,
    },
    /// The combination asked for does not exist for this boundary (e.g. a constant-volume
    /// test on the flexible membrane).
    /// Fix: use the alternative the message names.
    #[error("{what} is not supported: {alternative}")]
    Unsupported {
        /// What was asked for.
        what: &'static str,
        /// What to use instead.
        alternative: &'static str,
    },
    /// The random cloud could not place a sphere without overlap.
    /// Fix: lower `cloud_solid_fraction` in the sample spec, or use fewer/smaller grains.
    #[error("cloud too dense: no free place for sphere {index} of radius {radius} m after {tries} tries (solid fraction {solid_fraction})")]
    CloudTooDense {
        /// Index (in the largest-first order) of the sphere that found no place.
        index: usize,
        /// Its radius \[m\].
        radius: f64,
        /// Tries made.
        tries: usize,
        /// Solid fraction of the cloud region \[-\].
        solid_fraction: f64,
    },
    /// A quasi-static check failed: the inertia number exceeded the cap while the policy
    /// was [`crate::InertiaPolicy::Error`].
    /// Fix: lower the strain rate (or lengthen the cyclic period), raise the cap, or choose
    /// [`crate::InertiaPolicy::Warn`].
    #[error(
        "inertia number {inertia_number:e} > cap {cap:e} at step {step} (eps_a = {axial_strain})"
    )]
    NotQuasiStatic {
        /// Measured inertia number \[-\].
        inertia_number: f64,
        /// The cap \[-\].
        cap: f64,
        /// World step.
        step: u64,
        /// Axial strain reached \[-\].
        axial_strain: f64,
    },
    /// The target void ratio lies outside what the preparation friction can reach.
    /// Fix: widen the friction bracket, change the grading, or pick a reachable target
    /// (the message gives the void ratios at both ends of the bracket).
    #[error("target void ratio {target} outside the reachable range [{e_low}, {e_high}] for preparation friction in [{mu_low}, {mu_high}]")]
    VoidRatioUnreachable {
        /// Target \[-\].
        target: f64,
        /// Void ratio at the lowest friction \[-\].
        e_low: f64,
        /// Void ratio at the highest friction \[-\].
        e_high: f64,
        /// Lowest friction tried \[-\].
        mu_low: f64,
        /// Highest friction tried \[-\].
        mu_high: f64,
    },
    /// The preparation ended outside the tolerance of a target that lies between void
    /// ratios it reached on the way: on a sample of a few hundred grains the void ratio can
    /// jump across the band between two nearby frictions, and the consolidation after the
    /// compaction (with the shearing law; for the membrane, its installation) can move it by
    /// about the tolerance.
    /// Fix: accept the closest sample (`--nearest` in the examples), widen the tolerance,
    /// change the seed, or use more grains.
    #[error("preparation reached void ratio {reached}, not within {tolerance} of the target {target} (the void ratios on the way spanned [{e_low}, {e_high}])")]
    VoidRatioNotReached {
        /// Target \[-\].
        target: f64,
        /// Void ratio of the closest sample \[-\].
        reached: f64,
        /// Accepted `|e - target|` \[-\].
        tolerance: f64,
        /// Lowest void ratio reached on the way \[-\].
        e_low: f64,
        /// Highest void ratio reached on the way \[-\].
        e_high: f64,
    },
    /// The one-pass preparation used its step or level budget before the void ratio
    /// settled within the tolerance of the target.
    /// Fix: raise the spec's `max_steps` or `OnePassConfig::max_levels`, or widen the
    /// tolerance (the message gives the last void ratio).
    #[error("preparation budget used up after {steps} steps and {levels} friction levels: void ratio {void_ratio}, target {target}")]
    PreparationBudget {
        /// Steps of the first stage run.
        steps: u64,
        /// Friction levels run.
        levels: usize,
        /// Last void ratio measured \[-\].
        void_ratio: f64,
        /// Target \[-\].
        target: f64,
    },
    /// A protocol used its step budget without reaching its end criterion.
    /// Fix: raise `max_steps`, raise the rate, or lower the target.
    #[error("step budget {max_steps} used up at eps_a = {axial_strain} (target not reached)")]
    StepBudget {
        /// The budget.
        max_steps: u64,
        /// Axial strain reached \[-\].
        axial_strain: f64,
    },
    /// The test's cell pressure is not the stress the sample was consolidated to, and the
    /// test did not ask for that (a sample consolidated at 400 kPa and sheared at 200 kPa
    /// is over-consolidated, not the test its spec describes).
    /// Fix: set the test's `cell_pressure` to the sample's `cell_pressure`, or set the
    /// test's `other_cell_pressure = true` if the change is meant.
    #[error("cell pressure {test} Pa differs from the sample's consolidation stress {consolidation} Pa; set other_cell_pressure = true if that is meant")]
    CellPressureMismatch {
        /// The test's cell pressure \[Pa\].
        test: f64,
        /// The sample's consolidation stress \[Pa\].
        consolidation: f64,
    },
    /// A file could not be read or written.
    /// Fix: check the path and permissions (the source is the OS error).
    #[error("i/o error on {path}")]
    Io {
        /// The path.
        path: String,
        /// The kind of the OS error (`Other` for an error that did not come from the OS),
        /// so that a caller can tell e.g. `NotFound` from `PermissionDenied`.
        kind: std::io::ErrorKind,
        /// The error itself: a [`std::io::Error`] for the OS's (downcast it with
        /// [`dem_core::SharedError::downcast_ref`]), or the plotting library's message.
        #[source]
        source: dem_core::SharedError,
    },
    /// A CSV, VTK or JSON text could not be parsed.
    /// Fix: the file was not written by this crate or is truncated; the message says where.
    #[error("parse error at line {line}: {reason}")]
    Parse {
        /// 1-based line number (0 when not known).
        line: usize,
        /// What was wrong.
        reason: String,
    },
    /// A command-line option of an example is unknown, lacks its value or cannot be parsed.
    /// Fix: see `--help` of the example (it lists every key with its default).
    #[error("option {option}: {reason}")]
    Cli {
        /// The option as given.
        option: String,
        /// What was wrong.
        reason: String,
    },
    /// An error of the boundary.
    /// Fix: see its message.
    #[error(transparent)]
    Boundary(#[from] boundary_conditions::BoundaryError),
    /// An error of the DEM engine.
    /// Fix: see its message.
    #[error(transparent)]
    Engine(#[from] dem_core::Error),
    /// An error of a measurement.
    /// Fix: see its message (usually no contacts yet, or a non-finite state).
    #[error(transparent)]
    Stats(#[from] granular_stats::StatsError),
    /// An error of the pore-pressure model.
    /// Fix: see its message.
    #[error(transparent)]
    Biot(#[from] undrained_biot::BiotError),
    /// A test stopped by an error after it had started recording: the cause, and every
    /// record made up to it (so a failure late in a long run keeps what it measured; the
    /// examples write them to the CSV).
    /// Fix: that of the cause ([`TriaxialError::root`], also its
    /// [`std::error::Error::source`]; [`error_chain`] prints both).
    #[error("test stopped after {} records", records.len())]
    TestStopped {
        /// What stopped the test.
        source: Box<TriaxialError>,
        /// The records made before it, in time order.
        records: Vec<crate::Record>,
    },
    /// A checkpoint cannot continue the test it is asked to continue, or does not hold a
    /// consistent state.
    /// Fix: resume with the checkpoint the run wrote (and the same build of the library),
    /// or start the test again.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The checkpoint file.
        path: String,
        /// What does not fit.
        reason: String,
    },
}

impl TriaxialError {
    /// The cause: the error a [`TriaxialError::TestStopped`] wraps, else `self`.
    pub fn root(&self) -> &TriaxialError {
        match self {
            TriaxialError::TestStopped { source, .. } => source.root(),
            e => e,
        }
    }

    /// The records a stopped test made before the error (empty for other errors).
    pub fn records(&self) -> &[crate::Record] {
        match self {
            TriaxialError::TestStopped { records, .. } => records,
            _ => &[],
        }
    }
}

/// An error and its causes on one line, `outer: cause: root cause`, following
/// [`std::error::Error::source`]: what the examples print. Each error's own message names
/// only what it adds, so nothing is printed twice.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, TriaxialError>;

/// Returns `value` if it is finite and `ok`, else [`TriaxialError::InvalidParameter`].
pub(crate) fn check(name: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<f64> {
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(TriaxialError::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}

pub(crate) fn io_err(path: &std::path::Path, e: std::io::Error) -> TriaxialError {
    TriaxialError::Io {
        path: path.display().to_string(),
        kind: e.kind(),
        source: dem_core::SharedError::new(e),
    }
}
