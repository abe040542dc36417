//! The two-stage preparation (design §10): compaction of the cloud with the preparation
//! friction, then re-consolidation with the shearing law.

use super::{
    generate_cloud, Cloud, Law, PorosityMeasure, PreparationReport, PreparedSample, SampleBoundary,
    SampleSpec, SpecimenShape,
};
use crate::error::{Result, TriaxialError};
pub use crate::measure::{boundary_porosity, porosity_in_measurement_sphere};
use boundary_conditions::{
    compact_isotropic, Boundary, BoundaryKind, CompactionConfig, PeriodicBoundary, PeriodicConfig,
    RigidBox, RigidBoxConfig, RigidCylinder,
};
use dem_core::{Domain, Particles, PeriodicCell, Vec3, World};

/// The servo speed cap \[m/s\] of a preparation at `cell_pressure` \[Pa\]:
/// `2 m/s min(1, sqrt(p / 100 kPa))`. Grains thrown by a face closing at speed `v` carry a
/// dynamic stress of order `rho v^2` (10.6 kPa at 2 m/s in quartz): a tenth of 100 kPa, but
/// as large as a 10 kPa target, where the periodic cell's servo with the fixed cap never
/// settled (docs/performance.md, "Figures moved from the API docs"). At 100 kPa and above
/// the cap is 2 m/s exactly, as before.
pub fn preparation_speed_cap(cell_pressure: f64) -> f64 {
    2.0 * (cell_pressure / 100e3).sqrt().min(1.0)
}

/// Prepares `spec`: cloud, compaction with the preparation friction and rolling friction
/// (default none) to `cell_pressure`, switch to `shear_law` (shear springs restart from
/// zero), re-consolidation, strain reference reset.
///
/// Errors: [`SampleSpec::validate`]; cloud generation; [`TriaxialError::Boundary`] for a
/// compaction that does not converge within `max_steps` (raise it or loosen the tolerances).
pub fn prepare(spec: &SampleSpec) -> Result<PreparedSample> {
    spec.validate()?;
    let cloud = generate_cloud(spec)?;
    if spec.boundary == BoundaryKind::FlexibleMembrane {
        return prepare_membrane(spec, &cloud);
    }
    let (mut world, mut boundary) = walls_first_stage(spec, &cloud, spec.preparation_friction)?;
    // The first stage only has to bring the cloud to the target; equilibrium to the full
    // tolerances is reached in the second stage, with the shearing law.
    let loose = loose_compaction(spec);
    let first = compact_isotropic(boundary.as_dyn_mut(), &mut world, &loose)?;
    walls_second_stage(spec, &cloud, &world, boundary, first.steps)
}

/// The consolidation settings of the second stage (full tolerances).
pub(super) fn full_compaction(spec: &SampleSpec) -> CompactionConfig {
    CompactionConfig {
        stress_tolerance: spec.stress_tolerance,
        unbalanced_tolerance: spec.unbalanced_tolerance,
        max_steps: spec.max_steps,
        ..CompactionConfig::new(spec.cell_pressure)
    }
}

/// The first (preparation-friction) stage of the rigid box and the periodic cell: five
/// times the tolerances, one check passing.
pub(super) fn loose_compaction(spec: &SampleSpec) -> CompactionConfig {
    let cfg = full_compaction(spec);
    CompactionConfig {
        stress_tolerance: 5.0 * cfg.stress_tolerance,
        unbalanced_tolerance: 5.0 * cfg.unbalanced_tolerance,
        checks_in_a_row: 1,
        ..cfg
    }
}

/// The world (preparation law with friction `mu`) and boundary of the cloud, rigid box or
/// periodic cell.
pub(super) fn walls_first_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    mu: f64,
) -> Result<(World<Law>, SampleBoundary)> {
    let particles = Particles::new(
        cloud.positions.clone(),
        cloud.radii.clone(),
        spec.grain_density,
    )?;
    let prep_law = spec
        .shear_law
        .with_friction(mu)
        .with_rolling_friction(spec.preparation_rolling_friction);
    let domain = match spec.boundary {
        BoundaryKind::PeriodicCell => {
            Domain::Periodic(PeriodicCell::orthorhombic(cloud.lo, cloud.hi)?)
        }
        _ => Domain::Open,
    };
    let world = World::new(particles, domain, prep_law, spec.world.clone())?;
    let boundary = new_boundary(spec, &world)?;
    Ok((world, boundary))
}

/// The second stage of the rigid box and the periodic cell: the shearing law in a world and
/// boundary rebuilt at the compacted geometry, consolidation to the full tolerances, strain
/// reference reset, the report.
pub(super) fn walls_second_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    world: &World<Law>,
    boundary: SampleBoundary,
    compaction_steps: u64,
) -> Result<PreparedSample> {
    let cfg = full_compaction(spec);
    // Second stage from rest with the shearing law, in a boundary
    // rebuilt at the compacted geometry (its grain density and contact springs restart;
    // normal forces follow from the geometry and are unchanged).
    let p = world.particles();
    let true_p = Particles::new(p.position.clone(), p.radius.clone(), spec.grain_density)?;
    let mut domain = world.domain().clone();
    if let Domain::Periodic(c) = &mut domain {
        c.set_velocity_gradient(dem_core::Mat3::zeros())?;
    }
    let mut world = World::new(true_p, domain, spec.shear_law, spec.world.clone())?;
    let mut boundary = match boundary {
        SampleBoundary::RigidBox(b) => {
            let w = b.wall_positions();
            let mut c = *b.config();
            c.lo = Vec3::new(w[0], w[2], w[4]);
            c.hi = Vec3::new(w[1], w[3], w[5]);
            SampleBoundary::RigidBox(RigidBox::new(&world, c)?)
        }
        SampleBoundary::PeriodicCell(b) => {
            SampleBoundary::PeriodicCell(PeriodicBoundary::new(&world, *b.config())?)
        }
        SampleBoundary::FlexibleMembrane(_) | SampleBoundary::RigidCylinder(_) => {
            return Err(TriaxialError::Unsupported {
                what: "the rigid-box / periodic second stage on a membrane",
                alternative: "prepare the membrane sample with triaxial::prepare",
            })
        }
    };
    let second = compact_isotropic(boundary.as_dyn_mut(), &mut world, &cfg)?;
    boundary.as_dyn_mut().reset_reference();
    let s = second.state;
    let by_volume = boundary_porosity(world.particles(), s.volume);
    let sphere = porosity_in_measurement_sphere(&world, &boundary)?;
    let porosity = match spec.porosity_measure {
        PorosityMeasure::MeasurementSphere => sphere.porosity,
        PorosityMeasure::Paper | PorosityMeasure::BoundaryVolume => by_volume,
    };
    let report = PreparationReport {
        n_particles: world.particles().len(),
        diameter_range: [
            2.0 * cloud.radii.iter().copied().fold(f64::INFINITY, f64::min),
            2.0 * cloud.radii[0],
        ],
        compaction_steps,
        consolidation_steps: second.steps,
        stresses: [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ],
        stress_error: second.stress_error,
        unbalanced: second.unbalanced,
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        boundary_porosity: by_volume,
        measurement_sphere: Some(sphere),
    };
    Ok(PreparedSample {
        spec: spec.clone(),
        world,
        boundary,
        report,
    })
}

/// The membrane path of [`prepare`] (design §4): compaction of the cloud inside the rigid
/// cylinder with the preparation friction (grains and platens), then the shearing law, the
/// membrane installed at the compacted radius and height (stress-free there) and the sample
/// consolidated again under the cell pressure; strain reference reset. The porosity is
/// measured in the 95 % measurement sphere.
fn prepare_membrane(spec: &SampleSpec, cloud: &Cloud) -> Result<PreparedSample> {
    let (mut world, mut rigid) = membrane_first_stage(spec, cloud, spec.preparation_friction)?;
    // Full tolerances here (not the loose first stage of the walls): the membrane is made
    // stress-free at this geometry, so it should be the consolidated one.
    let first = compact_isotropic(&mut rigid, &mut world, &full_compaction(spec))?;
    membrane_second_stage(spec, cloud, &world, &rigid, first.steps)
}

/// The world (preparation law with friction `mu`) and the rigid cylinder of the membrane
/// path's first stage (its platens with friction `mu` too).
pub(super) fn membrane_first_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    mu: f64,
) -> Result<(World<Law>, RigidCylinder<Law>)> {
    let set = &spec.membrane;
    let particles = Particles::new(
        cloud.positions.clone(),
        cloud.radii.clone(),
        spec.grain_density,
    )?;
    let prep_law = spec
        .shear_law
        .with_friction(mu)
        .with_rolling_friction(spec.preparation_rolling_friction);
    let world = World::new(particles, Domain::Open, prep_law, spec.world.clone())?;
    let cfg0 = set.boundary_config(
        &world,
        0.5 * (cloud.hi.x - cloud.lo.x),
        cloud.lo.z,
        cloud.hi.z,
        dem_core::particles::mean_diameter(&cloud.radii),
        mu,
        spec.servo,
    )?;
    let rigid = RigidCylinder::new(&world, cfg0)?;
    Ok((world, rigid))
}

/// The membrane path's second stage: the shearing law, the membrane installed at the
/// compacted radius and height, consolidation under the cell pressure, the report.
pub(super) fn membrane_second_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    world: &World<Law>,
    rigid: &RigidCylinder<Law>,
    compaction_steps: u64,
) -> Result<PreparedSample> {
    let set = &spec.membrane;
    let cfg = full_compaction(spec);
    let d_mean = dem_core::particles::mean_diameter(&cloud.radii);
    let p = world.particles();
    let true_p = Particles::new(p.position.clone(), p.radius.clone(), spec.grain_density)?;
    let mut world = World::new(true_p, Domain::Open, spec.shear_law, spec.world.clone())?;
    let [z_bottom, z_top] = rigid.platens();
    let mcfg = set.boundary_config(
        &world,
        rigid.radius(),
        z_bottom,
        z_top,
        d_mean,
        set.platen_friction.unwrap_or(spec.shear_law.friction()),
        spec.servo,
    )?;
    let mut r = RigidCylinder::new(&world, mcfg)?;
    r.set_isotropic_target(spec.cell_pressure)?;
    let mut b = r.install_membrane()?;
    // With a volume criterion, checks 1000 steps apart: it needs a window longer than the
    // membrane's oscillations.
    let c2 = CompactionConfig {
        stress_tolerance: set.stress_tolerance,
        max_steps: set.max_steps,
        check_interval: if set.volume_tolerance.is_some() {
            1000
        } else {
            cfg.check_interval
        },
        volume_tolerance: set.volume_tolerance,
        ..cfg
    };
    let second = compact_isotropic(&mut b, &mut world, &c2)?;
    b.reset_reference();
    let s = b.state();
    let boundary = SampleBoundary::FlexibleMembrane(b);
    let measured = porosity_in_measurement_sphere(&world, &boundary)?;
    let p = world.particles();
    let by_volume = boundary_porosity(p, s.volume);
    let porosity = match spec.porosity_measure {
        PorosityMeasure::BoundaryVolume => by_volume,
        PorosityMeasure::Paper | PorosityMeasure::MeasurementSphere => measured.porosity,
    };
    let report = PreparationReport {
        n_particles: p.len(),
        diameter_range: [
            2.0 * cloud.radii.iter().copied().fold(f64::INFINITY, f64::min),
            2.0 * cloud.radii[0],
        ],
        compaction_steps,
        consolidation_steps: second.steps,
        stresses: [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ],
        stress_error: second.stress_error,
        unbalanced: second.unbalanced,
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        boundary_porosity: by_volume,
        measurement_sphere: Some(measured),
    };
    Ok(PreparedSample {
        spec: spec.clone(),
        world,
        boundary,
        report,
    })
}

pub(super) fn new_boundary(spec: &SampleSpec, world: &World<Law>) -> Result<SampleBoundary> {
    Ok(match world.domain() {
        Domain::Open => {
            let mut c = RigidBoxConfig::new(Vec3::zeros(), Vec3::zeros());
            let (lo, hi) = bounding_region(spec)?;
            c.lo = lo;
            c.hi = hi;
            c.servo = spec.servo;
            c.platen_friction = spec.platen_friction;
            SampleBoundary::RigidBox(RigidBox::new(world, c)?)
        }
        Domain::Periodic(_) => {
            let cfg = PeriodicConfig {
                servo: spec.servo,
                ..Default::default()
            };
            SampleBoundary::PeriodicCell(PeriodicBoundary::new(world, cfg)?)
        }
    })
}

/// The cloud region `[lo, hi]` of `spec` \[m\] (see [`generate_cloud`]).
pub(super) fn bounding_region(spec: &SampleSpec) -> Result<(Vec3, Vec3)> {
    let f = (spec.expected_solid_fraction / spec.cloud_solid_fraction).cbrt();
    Ok(match spec.shape.scaled(f) {
        SpecimenShape::Box {
            width_x,
            width_y,
            height,
        } => (Vec3::zeros(), Vec3::new(width_x, width_y, height)),
        SpecimenShape::Cylinder { diameter, height } => (
            Vec3::new(-0.5 * diameter, -0.5 * diameter, 0.0),
            Vec3::new(0.5 * diameter, 0.5 * diameter, height),
        ),
    })
}
