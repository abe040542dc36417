//! Engine behaviour: periodic images, neighbour search, determinism, persistence,
//! energy balance, checkpoints, bad input.

mod common;
// The crate's proptest strategies (exported under the `proptest` feature); included by
// path because an integration test cannot turn on its own crate's feature.
#[path = "../src/strategies.rs"]
mod strategies;

use common::PlaneBody;
use dem_core::neighbor::brute_force_pairs;
use dem_core::{
    ContactLaw, Domain, Error, ExternalBody, LinearSpring, Mat3, Particles, PeriodicCell,
    RollingResistanceLinear, Vec3, World, WorldConfig,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use strategies::{dense_cluster, overlapping_pair, vector};

const RHO: f64 = 2650.0;

fn no_damping() -> WorldConfig {
    WorldConfig {
        local_damping: 0.0,
        ..Default::default()
    }
}

fn pair_particles(x1: Vec3, x2: Vec3, r: f64, v: [Vec3; 4]) -> Particles {
    let mut p = Particles::new(vec![x1, x2], vec![r, r * 0.8], RHO).unwrap();
    p.set_velocity(0, v[0]).unwrap();
    p.set_velocity(1, v[1]).unwrap();
    p.set_angular_velocity(0, v[2]).unwrap();
    p.set_angular_velocity(1, v[3]).unwrap();
    p
}

/// A sliding, rolling pair that drifts across the boundary of a sheared, deforming
/// periodic cell gives the same forces as the same pair in open space, where the image's
/// velocity `v_j + L h k` is given explicitly.
#[test]
fn periodic_pair_across_boundary_matches_interior_pair() {
    let r = 0.005;
    let h = Mat3::new(0.1, 0.0, 0.02, 0.0, 0.1, 0.0, 0.0, 0.0, 0.12);
    let mut cell = PeriodicCell::new(Vec3::zeros(), h).unwrap();
    let lgrad = Mat3::new(0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, -0.2);
    cell.set_velocity_gradient(lgrad).unwrap();
    // Particle 0 near the upper x face, particle 1 just across it (image k = (1,0,0)).
    // The tilted x face crosses z = 0.06 at x = 0.1 + 0.02 * 0.5.
    let x1 = Vec3::new(0.1075, 0.05, 0.06);
    let sep = Vec3::new(0.0088, 0.0012, -0.0007).normalize() * (0.009 - 2e-6);
    let shift = h * Vec3::x();
    let x2 = x1 + sep - shift;
    let drift = Vec3::new(0.4, 0.1, 0.0);
    let u = sep.normalize();
    let v = [
        drift + 0.0025 * u + Vec3::new(0.0, 0.0, 0.01),
        drift - 0.0025 * u - Vec3::new(0.0, 0.01, 0.0),
        Vec3::new(2.0, -0.5, 0.3),
        Vec3::new(-0.4, 1.0, 0.0),
    ];
    // Soft grains so that the contact lasts ~100 steps while the pair crosses the face.
    let law = RollingResistanceLinear {
        e_mod: 1e4,
        ..Default::default()
    };
    let pa = pair_particles(x1, x2, r, v);
    let mut a = World::new(pa, Domain::Periodic(cell.clone()), law, no_damping()).unwrap();
    assert!(
        !a.pairs()[0].is_primary(),
        "the pair must interact through an image"
    );
    // Interior copy in open space: j at its image position with the image velocity.
    let vb = [v[0], v[1] + lgrad * shift, v[2], v[3]];
    let pb = pair_particles(x1, x1 + sep, r, vb);
    let mut b = World::new(pb, Domain::Open, law, no_damping()).unwrap();
    let dt = 0.05 * a.time_step().min(b.time_step());
    a.set_time_step(dt).unwrap();
    b.set_time_step(dt).unwrap();
    let mut worst: f64 = 0.0;
    let mut touched = 0;
    for _ in 0..1000 {
        a.compute_forces().unwrap();
        b.compute_forces().unwrap();
        let (fa, fb) = (a.particles().force[0], b.particles().force[0]);
        let (ta, tb) = (a.particles().torque[1], b.particles().torque[1]);
        if fb.norm() > 0.0 {
            touched += 1;
            worst = worst.max((fa - fb).norm() / fb.norm());
            worst = worst.max((ta - tb).norm() / tb.norm());
        } else {
            assert_eq!(fa.norm(), 0.0);
        }
        a.integrate().unwrap();
        b.integrate().unwrap();
    }
    assert!(touched > 50, "contact must last: {touched} steps");
    assert!(
        a.rebuild_count() > 1,
        "the drift must trigger rebuilds and wraps"
    );
    assert!(worst < 1e-8, "relative force difference {worst}");
}

/// `must_push`: the law has no viscous term that can cancel the spring (no tension).
fn check_action_reaction<L: ContactLaw>(
    law: L,
    must_push: bool,
    x1: Vec3,
    r1: f64,
    x2: Vec3,
    r2: f64,
    v: [Vec3; 4],
) {
    let mut p = Particles::new(vec![x1, x2], vec![r1, r2], RHO).unwrap();
    for k in 0..2 {
        p.set_velocity(k, v[k]).unwrap();
        p.set_angular_velocity(k, v[k + 2]).unwrap();
    }
    let mut w = World::new(p, Domain::Open, law, no_damping()).unwrap();
    let dt = w.time_step();
    w.force_time_step(dt * 0.1).unwrap();
    for step in 0..5 {
        w.compute_forces().unwrap();
        let p = w.particles();
        let (f0, f1) = (p.force[0], p.force[1]);
        let (t0, t1) = (p.torque[0], p.torque[1]);
        for x in f0.iter().chain(f1.iter()).chain(t0.iter()).chain(t1.iter()) {
            assert!(x.is_finite());
        }
        let fmag = f0.norm();
        if step == 0 && must_push {
            assert!(fmag > 0.0, "overlapping pair must push");
        }
        assert!((f0 + f1).norm() <= 1e-12 * fmag, "action = reaction");
        let d = p.position[1] - p.position[0];
        let n = d.normalize();
        let ov = r1 + r2 - d.norm();
        let xc = p.position[0] + (r1 - 0.5 * ov) * n;
        let m = t0 + t1 + (p.position[0] - xc).cross(&f0) + (p.position[1] - xc).cross(&f1);
        assert!(
            m.norm() <= 1e-12 * fmag * (r1 + r2),
            "moment balance about the contact: {m}"
        );
        w.integrate().unwrap();
    }
}

fn config_cluster() -> ProptestConfig {
    ProptestConfig {
        cases: 24,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config_cluster())]

    #[test]
    fn random_pair_action_reaction_moment_balance_no_nan(
        (x1, r1, x2, r2) in overlapping_pair(),
        v0 in vector(0.5), v1 in vector(0.5), w0 in vector(200.0), w1 in vector(200.0),
    ) {
        let v = [v0, v1, w0, w1];
        check_action_reaction(RollingResistanceLinear::default(), true, x1, r1, x2, r2, v);
        check_action_reaction(LinearSpring::liggghts_benchmark(), false, x1, r1, x2, r2, v);
    }

    #[test]
    fn neighbour_search_finds_exactly_the_brute_force_pairs(
        (pos, rad) in dense_cluster(150, 0.002),
        skin_frac in 0.0f64..1.0,
        periodic in any::<bool>(),
    ) {
        let skin = skin_frac * 0.002;
        let domain = if periodic {
            // Cube around the lattice, large enough for the minimum image.
            let lo = Vec3::repeat(-0.004);
            Domain::Periodic(PeriodicCell::orthorhombic(lo, Vec3::repeat(0.03)).unwrap())
        } else {
            Domain::Open
        };
        let p = Particles::new(pos, rad, RHO).unwrap();
        let cfg = WorldConfig { skin: Some(skin), ..Default::default() };
        let w = World::new(p, domain.clone(), RollingResistanceLinear::default(), cfg).unwrap();
        let expect = brute_force_pairs(&w.particles().position, &w.particles().radius, &domain, skin);
        prop_assert!(!expect.is_empty());
        prop_assert_eq!(w.pairs(), &expect[..]);
    }

    #[test]
    fn dense_cluster_forces_sum_to_zero_and_list_contains_every_contact(
        (pos, rad) in dense_cluster(120, 0.002),
        vels in proptest::collection::vec(vector(0.3), 120),
    ) {
        let mut p = Particles::new(pos, rad, RHO).unwrap();
        for (i, v) in vels.iter().enumerate() {
            p.set_velocity(i, *v).unwrap();
        }
        let cfg = WorldConfig { local_damping: 0.0, skin: Some(2e-4), ..Default::default() };
        let mut w = World::new(p, Domain::Open, RollingResistanceLinear::default(), cfg).unwrap();
        for _ in 0..40 {
            w.compute_forces().unwrap();
            let p = w.particles();
            let mut fsum = Vec3::zeros();
            let mut msum = Vec3::zeros();
            let mut fscale: f64 = 0.0;
            for i in 0..p.len() {
                prop_assert!(p.force[i].iter().all(|x| x.is_finite()));
                fsum += p.force[i];
                msum += p.position[i].cross(&p.force[i]) + p.torque[i];
                fscale = fscale.max(p.force[i].norm());
            }
            prop_assert!(fsum.norm() <= 1e-11 * fscale * p.len() as f64);
            prop_assert!(msum.norm() <= 1e-11 * fscale * 0.05 * p.len() as f64);
            // Verlet property: every touching pair is listed.
            let touching = brute_force_pairs(&p.position, &p.radius, &Domain::Open, 0.0);
            for t in &touching {
                prop_assert!(w.pairs().binary_search(t).is_ok(), "missing pair {:?}", t);
            }
            w.integrate().unwrap();
        }
        prop_assert!(w.rebuild_count() > 1);
    }
}

fn settling_scene(seed: u64, n: usize) -> (World<RollingResistanceLinear>, PlaneBody) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let r = 0.002;
    let mut pos = Vec::new();
    let mut rad = Vec::new();
    for k in 0..n {
        let (x, y, z) = (k % 10, (k / 10) % 10, k / 100);
        let j = Vec3::new(rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2), 0.0) * r;
        pos.push(Vec3::new(x as f64, y as f64, z as f64 + 0.6) * 2.0 * r * 0.97 + j);
        rad.push(r * rng.gen_range(0.8..1.0));
    }
    let mut p = Particles::new(pos, rad, RHO).unwrap();
    for i in 0..n {
        p.set_velocity(
            i,
            Vec3::new(rng.gen_range(-0.1..0.1), rng.gen_range(-0.1..0.1), -0.3),
        )
        .unwrap();
    }
    let cfg = WorldConfig {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        ..Default::default()
    };
    // A soft modulus keeps the run short: grains reach the floor and pile up in 600 steps.
    let law = RollingResistanceLinear {
        e_mod: 2e5,
        ..Default::default()
    };
    let w = World::new(p, Domain::Open, law, cfg).unwrap();
    let plane = PlaneBody::new(Vec3::zeros(), Vec3::z(), n);
    (w, plane)
}

fn run_settling(threads: usize, steps: usize) -> (Vec<u64>, usize, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (mut w, mut plane) = settling_scene(7, 500);
        for _ in 0..steps {
            let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] = &mut [&mut plane];
            w.step_with(bodies).unwrap();
        }
        let p = w.particles();
        let mut bits = Vec::new();
        for i in 0..p.len() {
            for v in [
                p.position[i],
                p.velocity[i],
                p.angular_velocity[i],
                p.force[i],
            ] {
                bits.extend(v.iter().map(|x| x.to_bits()));
            }
        }
        let e = w.energy();
        bits.push(e.ledger.friction.to_bits());
        bits.push(e.ledger.local_damping.to_bits());
        (bits, w.contact_count(), plane.friction)
    })
}

#[test]
fn settling_500_particles_gives_identical_bits_with_1_and_2_threads() {
    let (a, ca, fa) = run_settling(1, 600);
    let (b, cb, fb) = run_settling(2, 600);
    assert!(ca > 150, "the packing must be in contact: {ca} contacts");
    assert!(fa > 0.0, "particles must reach the floor");
    assert_eq!(ca, cb);
    assert_eq!(fa.to_bits(), fb.to_bits());
    let diff = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert_eq!(diff, 0, "{diff} of {} words differ", a.len());
}

#[test]
fn energy_balance_closes_for_a_colliding_cluster_without_damping() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let n = 64;
    let mut pos = Vec::new();
    for k in 0..n {
        let (x, y, z) = (k % 4, (k / 4) % 4, k / 16);
        pos.push(Vec3::new(x as f64, y as f64, z as f64) * 0.0042);
    }
    let rad: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0015..0.002)).collect();
    let mut p = Particles::new(pos, rad, RHO).unwrap();
    for i in 0..n {
        let v = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        p.set_velocity(i, v).unwrap();
        p.set_angular_velocity(i, v * 300.0).unwrap();
    }
    let mut w = World::new(
        p,
        Domain::Open,
        RollingResistanceLinear::default(),
        no_damping(),
    )
    .unwrap();
    let dt = w.time_step();
    w.set_time_step(0.1 * dt).unwrap();
    let e0 = w.energy();
    let scale = e0.kinetic_translational + e0.kinetic_rotational;
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        w.step().unwrap();
        worst = worst.max((w.energy().balance() - e0.balance()).abs() / scale);
    }
    let e = w.energy();
    assert!(
        e.ledger.friction > 0.01 * scale,
        "sliding must happen: {:?}",
        e.ledger
    );
    assert!(
        e.ledger.rolling > 0.0,
        "rolling must dissipate: {:?}",
        e.ledger
    );
    assert!(
        worst < 1e-3,
        "worst balance error {worst} of the initial energy"
    );
}

/// Bound stated: with local damping AND friction the booked balance drifts at first order
/// in dt (damping makes grains chatter step to step; each step the normal and shear
/// springs do work on the second-order part of the displacement that the incremental
/// laws do not see). Measured on this scene: 1.9 % of the input energy at 0.3 x the
/// stable step, 0.64 % at 0.1, 0.19 % at 0.03, 0.064 % at 0.01 (this test). Without
/// local damping the error is much smaller at the same step (cluster test above:
/// 9.5e-4 at 0.25 x the stable step, 3.9e-4 at 0.1, this test's bound 1e-3).
#[test]
fn energy_balance_closes_for_settling_with_gravity_damping_and_a_wall() {
    let (mut w, mut plane) = settling_scene(11, 200);
    let law = *w.law();
    let dt = w.time_step();
    let fac = 0.01;
    w.set_time_step(fac * dt).unwrap();
    let e_start = w.energy();
    let e0 = e_start.balance();
    let mut worst: f64 = 0.0;
    let mut worst_ext: f64 = 0.0;
    for _ in 0..(600.0 / fac) as usize {
        let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] = &mut [&mut plane];
        w.step_with(bodies).unwrap();
        let e = w.energy();
        let body = ExternalBody::<RollingResistanceLinear>::energy(&plane);
        // The wall's work on the grains is what it stores and dissipates: count the wall's
        // energy instead of the world's external_work term.
        let total = e.kinetic_translational + e.kinetic_rotational + e.elastic + e.dissipated()
            - e.ledger.gravity_work
            + plane.stored_energy(&law, w.particles())
            + body.dissipated;
        worst = worst.max((total - e0).abs());
        // And the two views agree: external work = -(wall stored + wall dissipated).
        let wall = plane.stored_energy(&law, w.particles()) + body.dissipated;
        worst_ext = worst_ext.max((e.ledger.external_work + wall).abs());
    }
    let e = w.energy();
    assert!(
        e.ledger.local_damping > 0.0 && plane.friction > 0.0,
        "{:?}",
        e.ledger
    );
    assert!(e.ledger.external_work < 0.0, "the wall must take energy");
    let scale = e_start.kinetic_translational + e_start.elastic + e.ledger.gravity_work;
    let rel = worst / scale;
    assert!(rel < 1e-3, "balance error {worst} J, relative {rel}");
    assert!(worst_ext / scale < 1e-3, "wall work mismatch {worst_ext} J");
}

#[test]
fn resumed_checkpoint_continues_bitwise() {
    let (mut w, _) = settling_scene(5, 500);
    w.run(150).unwrap();
    let json = serde_json::to_string(&w).unwrap();
    let mut r: World<RollingResistanceLinear> = serde_json::from_str(&json).unwrap();
    w.run(150).unwrap();
    r.run(150).unwrap();
    let bits = |w: &World<RollingResistanceLinear>| -> Vec<u64> {
        let p = w.particles();
        p.position
            .iter()
            .chain(&p.velocity)
            .chain(&p.angular_velocity)
            .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .chain(w.histories().iter().flat_map(|h| {
                h.shear_force
                    .iter()
                    .chain(h.rolling_moment.iter())
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            }))
            .collect()
    };
    assert!(w.contact_count() > 0);
    let (a, b) = (bits(&w), bits(&r));
    assert_eq!(a.len(), b.len());
    let diff = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert_eq!(diff, 0, "{diff} of {} words differ", a.len());
    assert_eq!(w.step_count(), r.step_count());
}

#[test]
fn contact_history_survives_rebuilds_and_is_lost_when_the_contact_opens() {
    // Sphere 0 fixed; sphere 1 slides past it at a prescribed velocity with 2 um overlap.
    let make = || {
        let mut p = Particles::new(
            vec![Vec3::zeros(), Vec3::new(0.009 - 2e-6, 0.0, 0.0)],
            vec![0.005, 0.004],
            RHO,
        )
        .unwrap();
        p.set_fixed(0, true).unwrap();
        p.set_prescribed_velocity(1, Some(Vec3::new(0.0, 0.02, 0.0)))
            .unwrap();
        World::new(
            p,
            Domain::Open,
            RollingResistanceLinear::default(),
            no_damping(),
        )
        .unwrap()
    };
    let (mut a, mut b) = (make(), make());
    for _ in 0..300 {
        a.step().unwrap();
        let _ = b.particles_mut(); // forces a neighbour rebuild every step
        b.step().unwrap();
        assert_eq!(a.histories()[0], b.histories()[0]);
    }
    assert!(b.rebuild_count() > 300 && a.rebuild_count() < 5);
    let h = a.histories()[0];
    assert!(h.shear_force.norm() > 0.0);
    // Separate the spheres: the history must reset to zero.
    a.set_prescribed_velocity(1, Some(Vec3::new(0.5, 0.0, 0.0)))
        .unwrap();
    for _ in 0..50 {
        a.step().unwrap();
    }
    assert_eq!(a.contact_count(), 0);
    assert!(a.histories().iter().all(|h| h.is_fresh()));
    assert!(a.energy().ledger.friction > 0.0);
}

#[test]
fn bad_input_returns_errors_naming_the_value() {
    let x = vec![Vec3::zeros(), Vec3::new(0.01, 0.0, 0.0)];
    assert_eq!(
        Particles::new(x.clone(), vec![0.005, -0.001], RHO).unwrap_err(),
        Error::InvalidRadius {
            index: 1,
            value: -0.001
        }
    );
    let bad = vec![Vec3::zeros(), Vec3::new(f64::NAN, 0.0, 0.0)];
    assert!(matches!(
        Particles::new(bad, vec![0.005, 0.005], RHO),
        Err(Error::NonFiniteVector {
            index: 1,
            what: "position",
            ..
        })
    ));
    assert_eq!(
        Particles::with_masses(x.clone(), vec![0.005, 0.005], vec![1e-3, 0.0]).unwrap_err(),
        Error::InvalidMass {
            index: 1,
            value: 0.0
        }
    );
    assert!(matches!(
        Particles::new(x.clone(), vec![0.005, 0.005], 0.0),
        Err(Error::InvalidMass { .. })
    ));
    let p = Particles::new(x.clone(), vec![0.005, 0.005], RHO).unwrap();
    let mut w = World::new(
        p.clone(),
        Domain::Open,
        RollingResistanceLinear::default(),
        WorldConfig::default(),
    )
    .unwrap();
    let limit = w.stable_time_step();
    assert!(limit > 0.0 && limit.is_finite());
    match w.set_time_step(2.0 * limit) {
        Err(Error::UnstableTimeStep {
            requested,
            limit: l,
        }) => {
            assert_eq!(requested, 2.0 * limit);
            assert_eq!(l, limit);
        }
        other => panic!("expected UnstableTimeStep, got {other:?}"),
    }
    w.force_time_step(2.0 * limit).unwrap();
    assert_eq!(w.time_step(), 2.0 * limit);
    assert!(w.set_time_step(f64::NAN).is_err());
    let bad_law = RollingResistanceLinear {
        mu: -0.1,
        ..Default::default()
    };
    assert!(matches!(
        World::new(p.clone(), Domain::Open, bad_law, WorldConfig::default()),
        Err(Error::InvalidParameter { name: "mu", .. })
    ));
    let tiny = PeriodicCell::orthorhombic(Vec3::zeros(), Vec3::repeat(0.02)).unwrap();
    assert!(matches!(
        World::new(
            p.clone(),
            Domain::Periodic(tiny),
            RollingResistanceLinear::default(),
            WorldConfig::default()
        ),
        Err(Error::InvalidCell { .. })
    ));
    assert!(matches!(
        PeriodicCell::orthorhombic(Vec3::zeros(), Vec3::new(1.0, -1.0, 1.0)),
        Err(Error::InvalidCell { .. })
    ));
    // Edits through particles_mut are validated at the next step.
    let mut w2 = World::new(
        p.clone(),
        Domain::Open,
        RollingResistanceLinear::default(),
        WorldConfig::default(),
    )
    .unwrap();
    w2.particles_mut().radius[1] = -0.002;
    assert_eq!(
        w2.step().unwrap_err(),
        Error::InvalidRadius {
            index: 1,
            value: -0.002
        }
    );
    assert_eq!(
        World::new(
            Particles::new(vec![], vec![], RHO).unwrap(),
            Domain::Open,
            RollingResistanceLinear::default(),
            WorldConfig::default()
        )
        .unwrap_err(),
        Error::EmptySample
    );
    let cfg = WorldConfig {
        local_damping: 1.5,
        ..Default::default()
    };
    assert!(matches!(
        World::new(p, Domain::Open, RollingResistanceLinear::default(), cfg),
        Err(Error::InvalidParameter {
            name: "local_damping",
            ..
        })
    ));
}

#[test]
fn fixed_and_prescribed_particles_follow_their_constraint() {
    let r = 0.005;
    let v = [
        Vec3::new(0.0, 0.1, 0.0),
        Vec3::zeros(),
        Vec3::zeros(),
        Vec3::zeros(),
    ];
    let mut p = pair_particles(Vec3::zeros(), Vec3::new(0.00899, 0.0, 0.0), r, v);
    p.set_fixed(0, true).unwrap();
    p.set_prescribed_velocity(1, Some(Vec3::new(0.0, 0.0, 0.05)))
        .unwrap();
    let x1 = p.position[1];
    let mut w = World::new(
        p,
        Domain::Open,
        RollingResistanceLinear::default(),
        WorldConfig::default(),
    )
    .unwrap();
    let dt = w.time_step();
    w.run(100).unwrap();
    let p = w.particles();
    assert_eq!(p.position[0], Vec3::zeros());
    assert_eq!(p.velocity[0], Vec3::zeros());
    let expect = x1 + Vec3::new(0.0, 0.0, 0.05) * (100.0 * dt);
    assert!((p.position[1] - expect).norm() < 1e-15);
    assert!(p.force[0].norm() > 0.0, "they are in contact");
}

/// A fixed sphere of radius 10 mm with 40 touching grains of 1 mm on its surface
/// (Fibonacci directions, far apart), each pushed in, sliding and spinning: the big sphere
/// has 40 pairs, more than one block of the kernel's pass over a particle's pairs.
fn crowded_sphere(grains: &[usize]) -> World<RollingResistanceLinear> {
    let (big, small) = (0.01, 0.001);
    let mut pos = vec![Vec3::zeros()];
    let mut rad = vec![big];
    let golden = std::f64::consts::PI * (3.0 - 5.0f64.sqrt());
    for &k in grains {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / 40.0;
        let (s, a) = ((1.0 - z * z).sqrt(), golden * k as f64);
        let n = Vec3::new(s * a.cos(), s * a.sin(), z);
        pos.push(n * (big + small - 2e-5 * (1.0 + (k % 3) as f64)));
        rad.push(small);
    }
    let mut p = Particles::new(pos, rad, RHO).unwrap();
    p.set_fixed(0, true).unwrap();
    for (q, &k) in grains.iter().enumerate() {
        let t = Vec3::new(-(k as f64).sin(), (k as f64).cos(), 0.3);
        p.set_velocity(q + 1, t * 0.05).unwrap();
        p.set_angular_velocity(q + 1, Vec3::new(0.0, 20.0, -(k as f64)))
            .unwrap();
    }
    let law = RollingResistanceLinear {
        e_mod: 1e5,
        ..Default::default()
    };
    World::new(p, Domain::Open, law, no_damping()).unwrap()
}

#[test]
fn a_particle_with_more_pairs_than_a_kernel_block_gets_each_pairs_law_bit_for_bit() {
    let all: Vec<usize> = (0..40).collect();
    let mut w = crowded_sphere(&all);
    assert_eq!(
        w.pairs().len(),
        40,
        "only the big sphere's pairs are listed"
    );
    w.set_time_step(2e-7).unwrap();
    for _ in 0..300 {
        w.step().unwrap();
    }
    assert!(
        w.contact_count() > 30,
        "most grains still touch the big sphere"
    );
    let mut moment = Vec3::zeros();
    for k in all {
        // The grain alone with the fixed sphere moves with the same bits as in the crowd.
        let mut one = crowded_sphere(&[k]);
        one.set_time_step(2e-7).unwrap();
        for _ in 0..300 {
            one.step().unwrap();
        }
        let (a, b) = (w.particles(), one.particles());
        for (x, y) in [
            (a.position[k + 1], b.position[1]),
            (a.angular_velocity[k + 1], b.angular_velocity[1]),
            (a.force[k + 1], b.force[1]),
            (a.torque[k + 1], b.torque[1]),
        ] {
            assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "grain {k}");
        }
        moment += b.torque[0];
        assert!(b.force[1].norm() > 0.0 || b.torque[1].norm() == 0.0);
    }
    // The big sphere's torque is the sum of the 40 pair moments (in another order).
    let m = w.particles().torque[0];
    assert!(
        (m - moment).norm() <= 1e-12 * moment.norm().max(1e-30),
        "{m} {moment}"
    );
}
