//! RigidBox and PeriodicBoundary saved to JSON with their world during shearing, at the
//! moments where a resume can go wrong through the time step, and read back: both copies
//! continue bitwise.
//!
//! Under [`TimeStepPolicy::Auto`] a boundary re-sets the world's step to the current limit
//! when the neighbour list changed (an "event") and otherwise only lowers it when it is
//! above the limit. A boundary read back must therefore see the same event / no-event as
//! the saved one would. The hard moments:
//! - RigidBox: its limit includes the grains within reach of a wall, so it moves between
//!   rebuilds. Saved when it has risen above the step set at the last event (grains left
//!   the reach of a platen lifting off in fast extension), a box that forgot which list its
//!   stiffness cache belongs to would take the load for an event and raise the step.
//! - PeriodicBoundary: its limit is the world's, fixed between rebuilds. Saved right after
//!   the world rebuilt its list with a limit different from the step, the first step after
//!   the load must re-set the step in both copies.

mod common;
use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::*;
use common::*;
use dem_core::{Domain, World, WorldConfig};
use serde::{de::DeserializeOwned, Serialize};

/// Steps run on both copies after the save.
const AFTER: usize = 2000;
/// Shearing steps of the cell before the search for the save moment starts.
const WARM_UP: usize = 200;
/// Longest search for the save moment [steps].
const SEARCH: usize = 20_000;

/// Drives the top platen at 0.2 /s (dynamic: the test is about the resume, not the
/// physics), lateral stress held by the prepared sample's servo.
fn shear<B: Boundary<Law>>(b: &mut B) {
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
}

/// What happened to the time step after the save, in the saved copy.
struct AfterSave {
    /// Step count after the save at which the time step first changed, if it did.
    first_dt_change: Option<usize>,
    /// Neighbour-list rebuilds after the save.
    rebuilds: u64,
}

fn bits(v: &[dem_core::Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

/// Saves `world` and `b` to JSON, reads them back, steps both pairs [`AFTER`] times and
/// asserts the same bits: the time step after every step, positions, velocities and spins
/// every step, and at the end the whole world and boundary (their JSON), the boundary
/// state, energy and contacts.
fn assert_resumes_bitwise<B>(mut world: World<Law>, mut b: B) -> AfterSave
where
    B: Boundary<Law> + Serialize + DeserializeOwned,
{
    let ws = serde_json::to_string(&world).unwrap();
    let bs = serde_json::to_string(&b).unwrap();
    let mut world2: World<Law> = serde_json::from_str(&ws).unwrap();
    let mut b2: B = serde_json::from_str(&bs).unwrap();
    let dt0 = world.time_step();
    let rebuilds0 = world.rebuild_count();
    let mut first_dt_change = None;
    for k in 1..=AFTER {
        b.step(&mut world).unwrap();
        b2.step(&mut world2).unwrap();
        assert_eq!(
            world.time_step().to_bits(),
            world2.time_step().to_bits(),
            "time step {} (saved copy) vs {} (read back), step {k} after the save",
            world.time_step(),
            world2.time_step()
        );
        if first_dt_change.is_none() && world.time_step() != dt0 {
            first_dt_change = Some(k);
        }
        let (p, p2) = (world.particles(), world2.particles());
        assert!(
            bits(&p.position) == bits(&p2.position),
            "positions, step {k} after the save"
        );
        assert!(
            bits(&p.velocity) == bits(&p2.velocity),
            "velocities, step {k} after the save"
        );
        assert!(
            bits(&p.angular_velocity) == bits(&p2.angular_velocity),
            "spins, step {k} after the save"
        );
    }
    assert_eq!(world.step_count(), world2.step_count());
    assert_eq!(world.rebuild_count(), world2.rebuild_count());
    assert_eq!(b.state(), b2.state());
    assert_eq!(b.energy(), b2.energy());
    assert_eq!(
        format!("{:?}", b.boundary_contacts()),
        format!("{:?}", b2.boundary_contacts())
    );
    assert_eq!(
        b.stable_time_step(&world).to_bits(),
        b2.stable_time_step(&world2).to_bits()
    );
    // Every saved field, bit for bit (serde_json with float_roundtrip).
    assert!(serde_json::to_string(&world).unwrap() == serde_json::to_string(&world2).unwrap());
    assert!(serde_json::to_string(&b).unwrap() == serde_json::to_string(&b2).unwrap());
    AfterSave {
        first_dt_change,
        rebuilds: world.rebuild_count() - rebuilds0,
    }
}

/// Sphere count and radius range [m] of the box sample: a narrow range, so that every
/// grain's own limit is about the same.
const BOX_N: usize = 200;
const BOX_R: [f64; 2] = [2.9e-3, 3.1e-3];
/// Contacts assumed per grain: above the listed pairs of nearly every grain, so every
/// grain's own limit is its floor and the box's limit is set by the grains near a wall.
const BOX_ASSUMED_CONTACTS: usize = 12;
/// Extension rate [1/s]: faster than the sample follows, the top platen lifts off.
const BOX_RATE: f64 = -10.0;

/// A box sample whose step limit is set by the grains near the walls: [`BOX_N`] grains of
/// radii [`BOX_R`], world floor of [`BOX_ASSUMED_CONTACTS`] contacts, compacted to
/// [`P0`] with the preparation friction then the shearing one (the recipe of the shared
/// samples).
fn wall_limited_box() -> (World<Law>, RigidBox<Law>) {
    let spec = CloudSpec::for_solid_fraction(BOX_N, BOX_R[0], BOX_R[1], 0.22, 1.0, 5, false);
    let p = testing::random_cloud(&spec).unwrap();
    let cfg = WorldConfig {
        assumed_contacts: BOX_ASSUMED_CONTACTS,
        ..Default::default()
    };
    let world = World::new(p, Domain::Open, prep_law(), cfg).unwrap();
    let mut b = RigidBox::new(&world, RigidBoxConfig::new(spec.lo, spec.hi)).unwrap();
    let (world, _, _) =
        testing::compact_then_switch(&mut b, world, shear_law(), &CompactionConfig::new(P0))
            .unwrap();
    b.reset_reference();
    (world, b)
}

#[test]
fn a_box_saved_when_its_step_limit_has_risen_since_the_last_rebuild_resumes_bitwise() {
    let (mut world, mut b) = wall_limited_box();
    assert_eq!(b.config().time_step, TimeStepPolicy::Auto);
    // The floor sets every grain's own limit: the world's limit is below the box's only
    // through the walls.
    assert!(b.stable_time_step(&world) < world.stable_time_step());
    b.set_axial_control(AxialControl::StrainRate {
        rate: BOX_RATE,
        allow_dynamic: true,
    })
    .unwrap();
    // Search for a step after which the list did not change (the cache the box filled at
    // the last rebuild still describes it) and the box's limit, which moves with the grains
    // near the walls, is above the step: the grains left the lifting platen's reach.
    let mut found = None;
    for k in 1..=SEARCH {
        let r = world.rebuild_count();
        b.step(&mut world).unwrap();
        let limit = b.stable_time_step(&world);
        if world.rebuild_count() == r && limit > world.time_step() {
            found = Some((k, limit));
            break;
        }
    }
    let (k, limit) = found.expect("the box's step limit never rose above the step");
    let dt = world.time_step();
    eprintln!(
        "saved after {k} extension steps: step {dt:e} s, box limit {limit:e} s ({:+.2e})",
        limit / dt - 1.0
    );
    // The precondition of the hard case: the limit drifted away from the step (which the
    // box sets to the limit only at a rebuild) and a re-set would raise the step.
    assert!(limit > dt && limit.is_finite());
    let after = assert_resumes_bitwise(world, b);
    eprintln!(
        "after the save: {} rebuilds, first step change at {:?}",
        after.rebuilds, after.first_dt_change
    );
    // The resume also went through rebuilds (where the step is re-set on purpose).
    assert!(after.rebuilds > 0, "no rebuild in {AFTER} steps");
    assert!(
        after.first_dt_change.is_some(),
        "the step never changed in {AFTER} steps"
    );
}

#[test]
fn a_cell_saved_right_after_a_rebuild_that_changed_its_step_limit_resumes_bitwise() {
    let p = periodic();
    assert_eq!(p.boundary.config().time_step, TimeStepPolicy::Auto);
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    shear(&mut b);
    for _ in 0..WARM_UP {
        b.step(&mut world).unwrap();
    }
    // Search for a step in which the world rebuilt its list and got a limit other than the
    // current step: the boundary has not applied it yet.
    let mut found = None;
    for k in 0..SEARCH {
        let r = world.rebuild_count();
        b.step(&mut world).unwrap();
        let limit = b.stable_time_step(&world);
        if world.rebuild_count() != r && limit != world.time_step() {
            found = Some((k, limit));
            break;
        }
    }
    let (k, limit) = found.expect("no rebuild changed the cell's step limit");
    let dt = world.time_step();
    eprintln!(
        "saved after {} shearing steps: step {dt:e} s, new limit {limit:e} s",
        WARM_UP + k + 1
    );
    // Between rebuilds the cell's limit is the world's, which depends on the list only:
    // the step equals it, except now.
    assert!(limit != dt && limit.is_finite());
    let after = assert_resumes_bitwise(world, b);
    assert_eq!(
        after.first_dt_change,
        Some(1),
        "the first step after the load applies the new limit"
    );
    assert!(after.rebuilds > 0, "no rebuild in {AFTER} steps");
}
