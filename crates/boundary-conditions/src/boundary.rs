//! The one trait through which a triaxial test drives any specimen boundary.

use crate::control::{AxialControl, LateralControl};
use crate::error::Result;
use dem_core::{BodyEnergy, ContactLaw, Vec3, World};
use granular_stats::Contact;
use serde::{Deserialize, Serialize};

/// Which kind of boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundaryKind {
    /// Six planar rigid walls ([`crate::RigidBox`]).
    RigidBox,
    /// Homogeneously deformed periodic cell ([`crate::PeriodicBoundary`]).
    PeriodicCell,
    /// CST membrane between two rigid platens ([`crate::FlexibleMembrane`]).
    FlexibleMembrane,
}

/// Snapshot of what a boundary measures, as plain data. SI units; every stress and strain
/// **compression positive** (design §1); Z axial, X and Y lateral.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundaryState {
    /// Boundary kind.
    pub kind: BoundaryKind,
    /// Specimen volume from the boundary geometry \[m^3\].
    pub volume: f64,
    /// Specimen height (platen to platen, or cell length along Z) \[m\].
    pub height: f64,
    /// Lateral sizes along X and Y \[m\] (box widths, cell lengths; membrane: extent).
    pub lateral_size: [f64; 2],
    /// Axial strain `eps_a = -(H - H0)/H0` \[-\] from boundary motion.
    pub axial_strain: f64,
    /// Lateral strains `-(W_k - W_k0)/W_k0` along X and Y \[-\].
    pub lateral_strain: [f64; 2],
    /// Volumetric strain `eps_v = -(V - V0)/V0` \[-\] (contraction positive).
    pub volumetric_strain: f64,
    /// Axial stress on the top platen \[Pa\] (force of the grains on it / its area).
    pub axial_stress_top: f64,
    /// Axial stress on the bottom platen \[Pa\].
    pub axial_stress_bottom: f64,
    /// Lateral stresses the boundary **applies** along X and Y \[Pa\]: for rigid walls and
    /// the periodic cell the stress they carry (mean of the two opposite faces, measured
    /// from the grains' forces on them, so applied and measured are one value); for the
    /// membrane the cell pressure it is loaded with. What the grains carry laterally, the
    /// **measured** value, is [`Boundary::lateral_stress_on_grains`]: for the membrane it
    /// adds the confinement of the membrane's own tension. Servos read this one every
    /// step; records hold both (`s_r` and `s_r_grains`).
    pub lateral_stress: [f64; 2],
    /// True when a face speed hit its cap during the last step (servo saturated).
    pub saturated: bool,
}

impl BoundaryState {
    /// Mean axial stress of the two platens \[Pa\].
    pub fn axial_stress(&self) -> f64 {
        0.5 * (self.axial_stress_top + self.axial_stress_bottom)
    }
    /// Mean lateral stress \[Pa\].
    pub fn lateral_stress_mean(&self) -> f64 {
        0.5 * (self.lateral_stress[0] + self.lateral_stress[1])
    }
    /// Deviator `q = s_a - s_r` \[Pa\] (mean axial minus mean lateral).
    pub fn deviator(&self) -> f64 {
        self.axial_stress() - self.lateral_stress_mean()
    }
    /// Mean stress `p = (s_a + 2 s_r)/3` \[Pa\].
    pub fn mean_stress(&self) -> f64 {
        (self.axial_stress() + 2.0 * self.lateral_stress_mean()) / 3.0
    }
}

/// A boundary's surface mesh as plain data (the membrane's triangles), for output such as
/// VTK files; see [`Boundary::surface_mesh`].
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    /// Node positions \[m\].
    pub positions: Vec<Vec3>,
    /// Node displacements from the stress-free reference \[m\].
    pub displacement: Vec<Vec3>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[usize; 3]>,
}

/// The specimen boundary of a triaxial test (design §9). Object-safe: a test holds a
/// `Box<dyn Boundary<L>>` and drives rigid walls, a periodic cell or a membrane alike.
///
/// A step of the coupled system is [`Boundary::step`], which advances `world` by one time
/// step with the boundary's forces (walls, membrane) or cell deformation, then updates the
/// servo. Controls may be changed between any two steps (undrained tests change the lateral
/// target every step, cyclic tests the axial one). Everything reported is compression
/// positive and in SI units.
///
/// What a deforming boundary (the membrane) supplies through the same methods: its own
/// mass and critical step ([`Boundary::stable_time_step`]), volume from its geometry
/// ([`BoundaryState::volume`]), the cell pressure as the lateral stress target (a follower
/// load), its own energy ([`Boundary::energy`]).
///
/// A boundary belongs to the world it was built with (or saved and reloaded with): it keeps
/// per-grain caches keyed on that world's neighbour-list rebuilds (the step-limit stiffness
/// sums), which a *different* world with the same rebuild and pair counts would not
/// invalidate. Build a new boundary for a new world, as `triaxial` does.
///
/// `Send`: the loops that step a boundary run on a rayon worker ([`dem_core::on_worker`]),
/// so that the parallel regions of each step start from inside the pool.
///
/// # A boundary of one's own
///
/// A new boundary is one type implementing this trait (and, to be saved with a sample, one
/// variant of [`crate::AnyBoundary`]); the protocols drive it as they drive the
/// workspace's three. A toy: an oedometer, a rigid box whose lateral walls never move,
/// which refuses any other lateral control. It keeps a [`crate::RigidBox`] for the walls
/// and answers the rest itself:
///
/// ```
/// use boundary_conditions::{
///     testing, AxialControl, Boundary, BoundaryError, BoundaryKind, BoundaryState,
///     LateralControl, RigidBox, RigidBoxConfig,
/// };
/// use dem_core::{BodyEnergy, ContactLaw, Domain, RollingResistanceLinear, Vec3, World};
/// use granular_stats::Contact;
///
/// struct Oedometer<L>(RigidBox<L>);
///
/// impl<L: ContactLaw> Oedometer<L> {
///     fn new(world: &World<L>, lo: Vec3, hi: Vec3) -> boundary_conditions::Result<Self> {
///         let mut walls = RigidBox::new(world, RigidBoxConfig::new(lo, hi))?;
///         walls.set_lateral_control(LateralControl::Fixed)?;
///         Ok(Self(walls))
///     }
/// }
///
/// impl<L: ContactLaw> Boundary<L> for Oedometer<L> {
///     fn kind(&self) -> BoundaryKind { BoundaryKind::RigidBox }
///     fn name(&self) -> &'static str { "oedometer" }
///     fn set_lateral_control(&mut self, c: LateralControl) -> boundary_conditions::Result<()> {
///         match c {
///             LateralControl::Fixed => Ok(()),
///             _ => Err(BoundaryError::Unsupported {
///                 boundary: "oedometer",
///                 what: "a lateral control other than Fixed",
///             }),
///         }
///     }
///     fn set_axial_control(&mut self, c: AxialControl) -> boundary_conditions::Result<()> {
///         self.0.set_axial_control(c)
///     }
///     fn lateral_control(&self) -> LateralControl { LateralControl::Fixed }
///     fn axial_control(&self) -> AxialControl { self.0.axial_control() }
///     fn step(&mut self, world: &mut World<L>) -> boundary_conditions::Result<()> {
///         self.0.step(world)
///     }
///     fn state(&self) -> BoundaryState { self.0.state() }
///     fn reset_reference(&mut self) { self.0.reset_reference() }
///     fn stable_time_step(&self, world: &World<L>) -> f64 { self.0.stable_time_step(world) }
///     fn boundary_contacts(&self) -> Vec<Contact> { Boundary::boundary_contacts(&self.0) }
///     fn energy(&self) -> BodyEnergy { Boundary::energy(&self.0) }
///     // The walls' extent and servo compliance hold as they are for the box.
///     fn specimen_extent(&self, world: &World<L>) -> Option<(Vec3, f64)> {
///         self.0.specimen_extent(world)
///     }
/// }
///
/// let spec = testing::CloudSpec::for_solid_fraction(60, 2e-3, 3e-3, 0.3, 1.0, 3, false);
/// let law = RollingResistanceLinear { mu: 0.1, mu_r: 0.0, ..Default::default() };
/// let mut world = World::new(testing::random_cloud(&spec)?, Domain::Open, law, Default::default())?;
/// let mut cell = Oedometer::new(&world, spec.lo, spec.hi)?;
/// // An isotropic target is refused: its lateral half is a stress control.
/// assert!(matches!(cell.set_isotropic_target(50e3), Err(BoundaryError::Unsupported { .. })));
/// cell.set_axial_control(AxialControl::Stress { target: 50e3 })?;
/// for _ in 0..3000 {
///     cell.step(&mut world)?;
/// }
/// let s = cell.state();
/// // The platen came down onto the grains, the lateral walls stayed where they were.
/// assert!(s.axial_strain > 0.0 && s.axial_stress() > 0.0, "{s:?}");
/// assert_eq!(s.lateral_strain, [0.0, 0.0]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Boundary<L: ContactLaw>: Send {
    /// Which kind this is.
    fn kind(&self) -> BoundaryKind;

    /// Human-readable name (for records and messages).
    fn name(&self) -> &'static str;

    /// Sets the lateral control. Errors: invalid target, or a control the boundary does not
    /// support ([`crate::BoundaryError::Unsupported`]).
    fn set_lateral_control(&mut self, control: LateralControl) -> Result<()>;

    /// Sets the axial control. Errors: invalid target or rate, a strain rate above the
    /// quasi-static cap or needing a platen speed above the cap.
    fn set_axial_control(&mut self, control: AxialControl) -> Result<()>;

    /// Current lateral control.
    fn lateral_control(&self) -> LateralControl;

    /// Current axial control.
    fn axial_control(&self) -> AxialControl;

    /// Isotropic compaction (or consolidation) to `target` \[Pa\]: lateral and axial stress
    /// servo to the same target.
    fn set_isotropic_target(&mut self, target: f64) -> Result<()> {
        self.set_lateral_control(LateralControl::Stress { target })?;
        self.set_axial_control(AxialControl::Stress { target })
    }

    /// Advances `world` by one step with this boundary and updates its servo.
    fn step(&mut self, world: &mut World<L>) -> Result<()>;

    /// What the boundary measures now (after the last step).
    fn state(&self) -> BoundaryState;

    /// Mean lateral stress the boundary exerts on the grains now \[Pa\], compression
    /// positive. Rigid walls and the periodic cell measure their lateral stress on the
    /// grains, so this is [`BoundaryState::lateral_stress_mean`] (the default). The membrane
    /// reports its cell pressure as the lateral stress and the grains' share here, the
    /// cell pressure plus the confinement of its own tension
    /// ([`crate::FlexibleMembrane::lateral_stress_on_grains`]). Not part of
    /// [`Boundary::state`], which servos read every step: this one costs a pass over the
    /// membrane, so it is read where it is recorded.
    fn lateral_stress_on_grains(&self) -> f64 {
        self.state().lateral_stress_mean()
    }

    /// Makes the current geometry the reference for strains (`H0`, `W0`, `V0`), e.g. at the
    /// end of consolidation before shearing.
    fn reset_reference(&mut self);

    /// Largest stable time step \[s\] of the particles together with this boundary (its
    /// contact stiffness on the particles, its own mass for a membrane), safety factor of
    /// the world's config included.
    fn stable_time_step(&self, world: &World<L>) -> f64;

    /// Particle–boundary contacts of the last step as plain data for statistics: `i` the
    /// particle, `j = n_particles + face index`, `branch` from the particle centre to the
    /// contact point, `force` exerted by the particle on the boundary \[N\]. Empty for a
    /// periodic cell.
    fn boundary_contacts(&self) -> Vec<Contact>;

    /// Energy of the boundary \[J\]: elastic energy in its contacts, cumulative dissipation
    /// in them, cumulative work done by the boundary's motion on the specimen.
    fn energy(&self) -> BodyEnergy;

    /// Where the specimen is: its centre \[m\] and its smallest width \[m\], from which the
    /// paper's measurement sphere (95 % of the width, about the centre) is built. Rigid box:
    /// wall to wall; periodic cell: the smallest distance between opposite cell faces;
    /// membrane: the diameter of the deformed membrane, half-way between the platens.
    /// `None` (the default) for a boundary that does not say: a test then records NaN for
    /// the void ratio in the sphere.
    fn specimen_extent(&self, _world: &World<L>) -> Option<(Vec3, f64)> {
        None
    }

    /// Servo compliances `[lateral, axial]` \[1/Pa\]: the volumetric strain per unit
    /// correction of the effective stress by the lateral servo (both lateral directions) and
    /// by the axial servo, from the contact stiffness the servos act through. The
    /// undrained protocol uses them to split a volume change between the fluid and the
    /// servos' lag. Zero (the default) for a boundary without servos, or one whose lateral
    /// load is applied as given (the membrane's cell pressure).
    fn servo_compliance(&self, _world: &World<L>) -> [f64; 2] {
        [0.0; 2]
    }

    /// The boundary's surface mesh, when it has one (the membrane, once installed); `None`
    /// (the default) otherwise. Built on demand: call it at output times, not every step.
    fn surface_mesh(&self) -> Option<SurfaceMesh> {
        None
    }
}
