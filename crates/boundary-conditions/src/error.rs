//! The crate's error type.

/// Everything that can go wrong when building or driving a boundary. Each variant names the
/// bad value and says how to fix it; nothing in this crate panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundaryError {
    /// A stress target \[Pa\] is negative, NaN or infinite (compression positive, so a
    /// confining stress must be `>= 0`).
    /// Fix: pass a finite target `>= 0` in Pa (e.g. `100e3` for 100 kPa).
    #[error("{what} target {value} Pa is not finite and >= 0 (compression positive)")]
    InvalidStressTarget {
        /// Which target (e.g. "lateral stress").
        what: &'static str,
        /// The rejected value \[Pa\].
        value: f64,
    },
    /// A configuration number is out of its admissible range.
    /// Fix: see the field's documentation for its range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Admissible range.
        reason: &'static str,
    },
    /// A sphere of a cloud found no free place ([`crate::place_spheres`]).
    /// Fix: a looser cloud (a larger region for the same spheres) or more tries.
    #[error("cloud too dense: no free place for sphere {index} of radius {radius} m after {tries} tries")]
    CloudTooDense {
        /// Index (in the order placed) of the sphere that found no place.
        index: usize,
        /// Its radius \[m\].
        radius: f64,
        /// Tries made.
        tries: usize,
    },
    /// The box or cell has a non-positive or non-finite size along an axis.
    /// Fix: give `hi > lo` on every axis (sizes in m), or a cell with positive diagonal.
    #[error("box size along axis {axis} is {value} m: must be finite and > 0")]
    ZeroSize {
        /// Axis index (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// The rejected size \[m\].
        value: f64,
    },
    /// A particle centre lies outside the box at construction (or escaped during a step:
    /// a sign of a time step far too large).
    /// Fix: generate the particles inside the box (see [`crate::testing`]) or reduce `dt`.
    #[error("particle {index} at {position:?} m is outside the box (step {step})")]
    ParticleOutside {
        /// Particle index.
        index: usize,
        /// Its centre \[m\].
        position: [f64; 3],
        /// World step count when detected.
        step: u64,
    },
    /// The requested axial strain rate gives an inertia number above the quasi-static cap.
    /// Fix: lower the rate, raise the cap in [`crate::ServoConfig::max_inertia_number`], or
    /// set `allow_dynamic: true` in [`crate::AxialControl::StrainRate`] on purpose.
    #[error("axial strain rate {rate} 1/s gives inertia number {inertia_number:e} > cap {cap:e} (p' = {p_ref} Pa)")]
    RateAboveQuasiStaticCap {
        /// The requested rate \[1/s\].
        rate: f64,
        /// Its inertia number `I = rate d sqrt(rho / p')` \[-\].
        inertia_number: f64,
        /// The cap \[-\].
        cap: f64,
        /// The mean effective stress used \[Pa\].
        p_ref: f64,
    },
    /// The requested strain rate needs a platen speed above the configured cap.
    /// Fix: lower the rate or raise [`crate::ServoConfig::max_platen_speed`].
    #[error("platen speed {speed} m/s needed for the requested rate exceeds the cap {cap} m/s")]
    PlatenSpeedAboveCap {
        /// Required speed \[m/s\].
        speed: f64,
        /// The cap \[m/s\].
        cap: f64,
    },
    /// The quasi-static check needs a confining stress but none is known (no stress target
    /// and no measured mean stress > 0).
    /// Fix: consolidate first (isotropic compaction) or set `allow_dynamic: true`.
    #[error(
        "cannot check the inertia number of rate {rate} 1/s: mean stress {p_ref} Pa is not > 0"
    )]
    NoConfinement {
        /// The requested rate \[1/s\].
        rate: f64,
        /// The mean stress found \[Pa\].
        p_ref: f64,
    },
    /// The world's domain does not fit the boundary (e.g. a PeriodicCell boundary on an open
    /// domain, a RigidBox on a periodic one, or a sheared cell).
    /// Fix: build the world with `Domain::Periodic(PeriodicCell::orthorhombic(..))` for
    /// [`crate::PeriodicBoundary`] and `Domain::Open` for [`crate::RigidBox`].
    #[error("domain mismatch: {0}")]
    DomainMismatch(&'static str),
    /// The boundary was built for a different number of particles than the world holds.
    /// Fix: build the boundary from the world it will drive.
    #[error("boundary built for {expected} particles, world has {got}")]
    ParticleCountMismatch {
        /// Particles at construction.
        expected: usize,
        /// Particles in the world now.
        got: usize,
    },
    /// The world's time step is above the limit this boundary allows (wall contacts add
    /// stiffness to the particles they touch).
    /// Fix: `world.set_time_step(boundary.stable_time_step(&world))`, or use
    /// [`crate::TimeStepPolicy::Auto`].
    #[error("time step {requested} s is above the boundary's stable limit {limit} s")]
    UnstableTimeStep {
        /// The world's step \[s\].
        requested: f64,
        /// The combined limit \[s\].
        limit: f64,
    },
    /// This boundary kind does not support the requested control.
    /// Fix: pick a control listed in the boundary's documentation.
    #[error("{boundary} does not support {what}")]
    Unsupported {
        /// Boundary name.
        boundary: &'static str,
        /// The control asked for.
        what: &'static str,
    },
    /// Isotropic compaction did not reach the target within the step budget.
    /// Fix: raise `max_steps`, loosen the tolerances, or check the target is reachable.
    #[error("compaction not converged after {steps} steps: stresses {stresses:?} Pa for target {target} Pa, unbalanced force ratio {unbalanced}, relative volume change over the last check {volume_change}")]
    NotConverged {
        /// Steps run.
        steps: u64,
        /// Target \[Pa\].
        target: f64,
        /// Last measured [lateral x, lateral y, axial top, axial bottom] stresses \[Pa\].
        stresses: [f64; 4],
        /// Last unbalanced force ratio \[-\].
        unbalanced: f64,
        /// Relative volume change between the last two checks \[-\] (see
        /// `CompactionConfig::volume_tolerance`).
        volume_change: f64,
    },
    /// The volume the membrane and the two platens enclose (Eq. 8) is no longer positive and
    /// finite although every node is finite: the membrane has folded through itself or turned
    /// inside out. Every later measure (equivalent diameter, volumetric strain, pore pressure)
    /// would be meaningless, so the run stops at the step it happens.
    /// Fix: a stiffer membrane (larger `E t`; docs/performance.md, "Figures moved from the
    /// API docs", has a loose sample that collapsed in thin latex and consolidated in a
    /// thicker one), or a slower test: the paper-scale dense sample in the default latex
    /// folded at 11.9 % axial strain at inertia number 1e-3 and ran to 15 % at 1e-4
    /// (docs/speed-accuracy.md, "Inertia number"); untested alternatives are a
    /// smaller time step (`WorldConfig::safety_factor`) or more membrane damping. See
    /// docs/user-guide.md, "Membrane penetration and the membrane's thickness".
    #[error("membrane volume {volume} m^3 is not finite and > 0 at step {step} (reference {reference} m^3): the membrane has folded through itself; use a stiffer or thicker membrane (larger E t), a lower strain rate (inertia number), or a smaller time step")]
    MembraneCollapsed {
        /// Enclosed volume \[m^3\] at the failing step.
        volume: f64,
        /// Volume at the strain reference \[m^3\].
        reference: f64,
        /// World step count when detected.
        step: u64,
    },
    /// An error from the DEM engine.
    /// Fix: see the engine's message.
    #[error(transparent)]
    Engine(#[from] dem_core::Error),
    /// An error from a measurement.
    /// Fix: see the message (usually no contacts yet, or a non-finite state).
    #[error(transparent)]
    Stats(#[from] granular_stats::StatsError),
    /// An error of the membrane itself (mesh, material, a diverged element).
    /// Fix: see the membrane's message.
    #[cfg(feature = "membrane")]
    #[error(transparent)]
    Membrane(#[from] cst_membrane::MembraneError),
    /// An error of the grain–membrane contacts.
    /// Fix: see the coupling's message.
    #[cfg(feature = "membrane")]
    #[error(transparent)]
    Coupling(#[from] dem_fem_coupling::CouplingError),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, BoundaryError>;

pub(crate) fn check_target(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(BoundaryError::InvalidStressTarget { what, value })
    }
}

pub(crate) fn check_param(
    name: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<f64> {
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(BoundaryError::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}
