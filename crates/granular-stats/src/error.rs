//! The crate's error type.
//!
//! Every function that takes user data validates it and returns one of these
//! variants instead of panicking or letting a NaN through. Each variant names the
//! offending value and says how to fix the input.

use thiserror::Error;

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, StatsError>;

/// Invalid input to one of the measurements of this crate.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StatsError {
    /// A value that must be a finite number is NaN or infinite.
    ///
    /// Fix: check the producer of the data (a NaN usually means an unstable DEM
    /// step upstream); `index` is the position in the slice named by `quantity`.
    #[error("{quantity}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input (e.g. "positions", "contact force").
        quantity: &'static str,
        /// Index of the bad entry in its slice (0 for scalars).
        index: usize,
        /// The offending value (the first non-finite component).
        value: f64,
    },

    /// A scalar that must be strictly positive is zero or negative.
    ///
    /// Fix: pass a positive value in SI units (volume in m^3, radius in m,
    /// density in kg/m^3, time step in s ...).
    #[error("{quantity} must be > 0, got {value}")]
    NonPositive {
        /// Which input.
        quantity: &'static str,
        /// The offending value.
        value: f64,
    },

    /// A particle radius is negative or zero.
    ///
    /// Fix: radii are sphere radii in metres and must be > 0.
    #[error("radius[{index}] must be > 0, got {value} m")]
    NonPositiveRadius {
        /// Index of the particle.
        index: usize,
        /// The offending radius in m.
        value: f64,
    },

    /// Two slices that must describe the same particles have different lengths.
    ///
    /// Fix: pass one entry per particle in both slices, in the same order.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// Which pair of slices.
        what: &'static str,
        /// Length of the first slice.
        left: usize,
        /// Length of the second slice.
        right: usize,
    },

    /// Fewer particles (or contacts) than the measurement needs.
    ///
    /// Fix: the best-fit velocity gradient needs at least 4 particles not on a
    /// plane; fabric and stress need at least one contact; coordination numbers
    /// need at least one particle.
    #[error("{what}: need at least {min}, got {got}")]
    TooFew {
        /// What is counted.
        what: &'static str,
        /// The minimum required.
        min: usize,
        /// What was passed.
        got: usize,
    },

    /// The particle positions are (numerically) on a plane or a line, so the
    /// velocity gradient is not determined by them.
    ///
    /// `eigen_ratio` is the smallest over the largest eigenvalue of
    /// sum (x - x_mean)(x - x_mean)^T; it is below `threshold`
    /// ([`crate::StrainFitConfig::min_eigen_ratio`]).
    /// Fix: fit over a 3-D set of particles (a slab thinner than about
    /// sqrt(threshold) times its width counts as flat), or lower the threshold
    /// knowingly (the fitted gradient loses about log10(1/eigen_ratio) digits).
    #[error(
        "particle set is degenerate (coplanar or collinear): eigenvalue ratio {eigen_ratio:e} < threshold {threshold:e}"
    )]
    DegenerateParticleSet {
        /// lambda_min / lambda_max of the position scatter matrix (0 when all
        /// particles coincide).
        eigen_ratio: f64,
        /// The threshold in force.
        threshold: f64,
    },

    /// The points of a convex hull span no volume (all on a plane or a line, or
    /// coincident), or the hull algorithm could not close the hull.
    ///
    /// Fix: pass the centres of a 3-D packing (at least 4 points not on a plane).
    #[error("convex hull of {points} points has no volume: {reason}")]
    DegenerateHull {
        /// Number of points passed.
        points: usize,
        /// What the hull algorithm reported.
        reason: String,
    },

    /// A contact refers to a particle index outside `0..n_particles`.
    ///
    /// Fix: contacts passed to the coordination functions must be
    /// particle–particle contacts with both indices below `n_particles`; count
    /// wall/membrane contacts through the `boundary_contacts` argument instead.
    #[error(
        "contact {contact}: particle index {index} out of range (n_particles = {n_particles})"
    )]
    ContactIndexOutOfRange {
        /// Index of the contact in the slice.
        contact: usize,
        /// The bad particle index.
        index: usize,
        /// Number of particles.
        n_particles: usize,
    },

    /// A contact joins a particle to itself.
    ///
    /// Fix: drop the contact; `i` and `j` must differ.
    #[error("contact {contact} joins particle {index} to itself")]
    SelfContact {
        /// Index of the contact in the slice.
        contact: usize,
        /// The particle index.
        index: usize,
    },

    /// A contact normal is not a unit vector (|n| differs from 1 by more than
    /// 1e-6).
    ///
    /// Fix: normalise the normal (the fabric tensor is defined for unit
    /// normals; a zero normal means a contact with coincident centres).
    #[error("normal[{index}] is not a unit vector (|n| = {norm})")]
    NotUnitNormal {
        /// Index of the normal or contact.
        index: usize,
        /// Its norm.
        norm: f64,
    },

    /// The measurement sphere contains no solid at all, so the void ratio is
    /// infinite.
    ///
    /// Fix: place the measurement sphere inside the sample (the paper centres it
    /// in the specimen with 95 % of the sample diameter).
    #[error("measurement sphere of radius {radius} m contains no solid")]
    EmptyMeasurementSphere {
        /// Radius of the measurement sphere in m.
        radius: f64,
    },

    /// The summed solid volume is at least the measurement volume (porosity
    /// <= 0), which happens only with particles overlapping far beyond DEM
    /// contact overlaps.
    ///
    /// Fix: check the radii and positions (units, duplicated particles).
    #[error("solid volume {solid} m^3 >= measurement volume {volume} m^3 (porosity <= 0)")]
    SolidExceedsVolume {
        /// Sum of particle–sphere intersection volumes in m^3.
        solid: f64,
        /// Measurement-sphere volume in m^3.
        volume: f64,
    },

    /// A particle-size-distribution table is invalid.
    ///
    /// Fix: diameters in m, strictly increasing and > 0; percent passing in
    /// [0, 100], non-decreasing, ending at exactly 100; at least two rows.
    #[error("invalid PSD table at row {row}: {reason}")]
    InvalidPsd {
        /// The offending row (0-based).
        row: usize,
        /// What is wrong with it.
        reason: &'static str,
    },

    /// A percentage argument lies outside [0, 100].
    ///
    /// Fix: pass a percent passing between 0 and 100 (e.g. 10 for D10).
    #[error("percent {value} is outside [0, 100]")]
    PercentOutOfRange {
        /// The offending value.
        value: f64,
    },

    /// A size range with d_min >= d_max.
    ///
    /// Fix: pass 0 < d_min < d_max in metres.
    #[error("size range [{d_min}, {d_max}] m is empty or inverted")]
    InvalidSizeRange {
        /// Requested smallest diameter in m.
        d_min: f64,
        /// Requested largest diameter in m.
        d_max: f64,
    },

    /// Limit void ratios with e_max <= e_min.
    ///
    /// Fix: pass e_max > e_min (e.g. Toyoura 0.977 / 0.597).
    #[error("void-ratio limits e_max = {e_max} <= e_min = {e_min}")]
    InvalidVoidRatioLimits {
        /// Maximum void ratio.
        e_max: f64,
        /// Minimum void ratio.
        e_min: f64,
    },
}

/// Checks that a scalar is finite.
pub(crate) fn check_finite(quantity: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(StatsError::NonFinite {
            quantity,
            index: 0,
            value,
        })
    }
}

/// Checks that a scalar is finite and strictly positive.
pub(crate) fn check_positive(quantity: &'static str, value: f64) -> Result<f64> {
    check_finite(quantity, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(StatsError::NonPositive { quantity, value })
    }
}

/// Checks that every component of every vector is finite.
pub(crate) fn check_vectors(quantity: &'static str, v: &[nalgebra::Vector3<f64>]) -> Result<()> {
    for (index, x) in v.iter().enumerate() {
        if let Some(&value) = x.iter().find(|c| !c.is_finite()) {
            return Err(StatsError::NonFinite {
                quantity,
                index,
                value,
            });
        }
    }
    Ok(())
}
