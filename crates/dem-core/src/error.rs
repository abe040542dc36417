//! Error type of the crate.

/// Everything that can go wrong in `dem-core`. Each variant names the bad value and says
/// how to fix it. No function of this crate panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A particle radius is not a finite positive number \[m\].
    /// Fix: give every particle a radius `> 0` and finite.
    #[error("particle {index}: radius {value} m is not finite and > 0")]
    InvalidRadius {
        /// Particle index (position in the input arrays).
        index: usize,
        /// The rejected radius \[m\].
        value: f64,
    },
    /// A particle mass or density is not a finite positive number.
    /// Fix: pass a density `> 0` \[kg/m^3\] (or a mass `> 0` \[kg\]).
    #[error("particle {index}: mass/density {value} is not finite and > 0")]
    InvalidMass {
        /// Particle index.
        index: usize,
        /// The rejected mass \[kg\] or density \[kg/m^3\].
        value: f64,
    },
    /// A particle position, velocity or other vector has a NaN or infinite component.
    /// Fix: check the input data (file parsing, generator).
    #[error("particle {index}: {what} {value:?} is not finite")]
    NonFiniteVector {
        /// Particle index.
        index: usize,
        /// Which quantity (e.g. "position").
        what: &'static str,
        /// The rejected vector.
        value: [f64; 3],
    },
    /// Input arrays for particle construction have different lengths.
    /// Fix: pass one radius per position.
    #[error("length mismatch: {what} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length (number of particles).
        expected: usize,
    },
    /// A particle index passed to an API is out of range.
    /// Fix: use an index `< particles.len()`.
    #[error("particle index {index} out of range (n = {len})")]
    IndexOutOfRange {
        /// The rejected index.
        index: usize,
        /// Number of particles.
        len: usize,
    },
    /// A contact-law or engine parameter is invalid (negative, NaN, out of range).
    /// Fix: see the field's documentation for its admissible range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Admissible range.
        reason: &'static str,
    },
    /// The requested time step \[s\] is above the stable estimate.
    /// Fix: use a step `<= limit`, or call `World::force_time_step` if you know better
    /// (the estimate is conservative, see `World::stable_time_step`).
    #[error("time step {requested} s is above the stable limit {limit} s")]
    UnstableTimeStep {
        /// The requested step \[s\].
        requested: f64,
        /// The current stable estimate (safety factor included) \[s\].
        limit: f64,
    },
    /// The periodic cell matrix is singular, non-finite or too small for the neighbour
    /// cut-off (every perpendicular width must exceed twice the cut-off `2 r_max + skin`, so
    /// that the minimum image is unique).
    /// Fix: enlarge the cell, reduce the skin, or use fewer/smaller particles.
    #[error("periodic cell invalid: {reason} (value {value})")]
    InvalidCell {
        /// What is wrong.
        reason: &'static str,
        /// The offending number (width \[m\], determinant \[m^3\]...).
        value: f64,
    },
    /// The simulation state became non-finite (NaN/inf force or position) at particle `index`.
    /// Fix: usually a time step too large or a stiffness/damping too high; reduce `dt`.
    #[error("state became non-finite at particle {index} (step {step})")]
    NonFiniteState {
        /// Particle index.
        index: usize,
        /// Step count when detected.
        step: u64,
    },
    /// A packing file could not be read or parsed.
    /// Fix: check the path and that the file is a LAMMPS dump with `id radius x y z`
    /// columns, or plain `x y z r` lines for [`crate::dump::read_xyzr`].
    #[error("packing file {path}: {reason}")]
    Io {
        /// The file path.
        path: String,
        /// What went wrong (line number included where known).
        reason: String,
        /// The OS error, when the file could not be read (`None` for a parse error).
        #[source]
        source: Option<SharedError>,
    },
    /// A world was created without particles.
    /// Fix: pass at least one particle.
    #[error("empty sample: a world needs at least one particle")]
    EmptySample,
    /// An external body reported an error from one of its hooks (`add_forces`,
    /// `after_integration`); the body's own error is the source, and can be downcast
    /// ([`SharedError::downcast_ref`]) to its type.
    /// Fix: see the body's error (the next in the chain).
    #[error("an external body failed")]
    Body(#[source] SharedError),
}

/// An error of another crate or of the OS kept as the source of one of the workspace's
/// errors, so that the chain ([`std::error::Error::source`]) reaches it and a caller can
/// downcast it: shared behind an `Arc` (the errors stay `Clone`) and compared by its
/// message (they stay `PartialEq`).
#[derive(Debug, Clone)]
pub struct SharedError(std::sync::Arc<dyn std::error::Error + Send + Sync + 'static>);

impl SharedError {
    /// Keeps `error`.
    pub fn new(error: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(std::sync::Arc::new(error))
    }

    /// A source that is only a message (for a failure that has no error value of its own).
    pub fn msg(message: impl Into<String>) -> Self {
        Self::new(Message(message.into()))
    }

    /// The kept error, if it is a `T`.
    pub fn downcast_ref<T: std::error::Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl std::fmt::Display for SharedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for SharedError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl PartialEq for SharedError {
    fn eq(&self, other: &Self) -> bool {
        self.to_string() == other.to_string()
    }
}

#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct Message(String);
