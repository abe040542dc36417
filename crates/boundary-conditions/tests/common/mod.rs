//! Shared prepared samples: one compaction per test binary (OnceLock), cloned by each test.
#![allow(dead_code)]

use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::{
    Boundary, CompactionConfig, CompactionReport, PeriodicBoundary, PeriodicConfig, RigidBox,
    RigidBoxConfig,
};
use dem_core::{Domain, RollingResistanceLinear, World, WorldConfig};
use std::sync::OnceLock;

pub type Law = RollingResistanceLinear;

/// Number of spheres of the shared samples.
pub const N: usize = 250;
/// Confining stress of the shared samples [Pa].
pub const P0: f64 = 100e3;

/// Preparation law: low friction so the cloud packs quickly, no rolling resistance.
pub fn prep_law() -> Law {
    Law {
        mu: 0.1,
        mu_r: 0.0,
        ..Default::default()
    }
}

/// Shearing law: sliding friction 0.5, no rolling resistance (keeps the step large).
pub fn shear_law() -> Law {
    Law {
        mu: 0.5,
        mu_r: 0.0,
        ..Default::default()
    }
}

pub fn world_config() -> WorldConfig {
    WorldConfig {
        assumed_contacts: 6,
        ..Default::default()
    }
}

pub struct Prepared<B> {
    pub world: World<Law>,
    pub boundary: B,
    /// Report of the low-friction compaction.
    pub first: CompactionReport,
    /// Report of the re-consolidation after switching to the shearing friction.
    pub second: CompactionReport,
}

fn consolidate<B: Boundary<Law>>(mut b: B, world: World<Law>) -> Prepared<B> {
    let cfg = CompactionConfig::new(P0);
    let (world, first, second) =
        testing::compact_then_switch(&mut b, world, shear_law(), &cfg).expect("compaction");
    b.reset_reference();
    Prepared {
        world,
        boundary: b,
        first,
        second,
    }
}

pub fn rigid_spec() -> CloudSpec {
    CloudSpec::for_solid_fraction(N, 2e-3, 4e-3, 0.22, 1.0, 11, false)
}

pub fn periodic_spec() -> CloudSpec {
    CloudSpec::for_solid_fraction(N, 2e-3, 4e-3, 0.3, 1.0, 11, true)
}

pub fn rigid() -> &'static Prepared<RigidBox<Law>> {
    static CELL: OnceLock<Prepared<RigidBox<Law>>> = OnceLock::new();
    CELL.get_or_init(|| {
        let spec = rigid_spec();
        let p = testing::random_cloud(&spec).unwrap();
        let world = World::new(p, Domain::Open, prep_law(), world_config()).unwrap();
        let b = RigidBox::new(&world, RigidBoxConfig::new(spec.lo, spec.hi)).unwrap();
        consolidate(b, world)
    })
}

pub fn periodic() -> &'static Prepared<PeriodicBoundary<Law>> {
    static CELL: OnceLock<Prepared<PeriodicBoundary<Law>>> = OnceLock::new();
    CELL.get_or_init(|| {
        let spec = periodic_spec();
        let p = testing::random_cloud(&spec).unwrap();
        let d = testing::periodic_domain(&spec).unwrap();
        let world = World::new(p, d, prep_law(), world_config()).unwrap();
        let b = PeriodicBoundary::new(&world, PeriodicConfig::default()).unwrap();
        consolidate(b, world)
    })
}

/// Runs until `eps_a` reaches `target` (or `max_steps`), calling `check` every `every` steps.
pub fn run_to_strain<B: Boundary<Law>>(
    b: &mut B,
    world: &mut World<Law>,
    target: f64,
    every: u64,
    max_steps: u64,
    mut check: impl FnMut(&B, &World<Law>),
) -> u64 {
    let mut steps = 0;
    while b.state().axial_strain.abs() < target && steps < max_steps {
        for _ in 0..every {
            b.step(world).unwrap();
        }
        steps += every;
        check(b, world);
    }
    steps
}

/// Largest relative deviation of `|a - b| / scale`.
pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}
