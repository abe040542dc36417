//! World API used by the boundary crates: velocity edits that keep the Verlet list, the
//! forced-step flag, and contact forces carried through a checkpoint.

use dem_core::{
    ContactInfo, Domain, Error, LinearSpring, Particles, RollingResistanceLinear, Vec3, World,
    WorldConfig,
};
use rand::{Rng, SeedableRng};

mod common;
use common::PlaneBody;
use dem_core::ExternalBody;

const RHO: f64 = 2650.0;

/// 200 spheres falling in a jittered column onto a plane wall (the test-only
/// [`PlaneBody`]), soft modulus: they reach the floor and pile up (about 60 contacts after 800 steps).
fn pile(seed: u64) -> (World<RollingResistanceLinear>, PlaneBody) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let r = 0.002;
    let n = 200;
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
        let v = Vec3::new(rng.gen_range(-0.1..0.1), rng.gen_range(-0.1..0.1), -0.3);
        p.set_velocity(i, v).unwrap();
        p.set_angular_velocity(i, v * 100.0).unwrap();
    }
    let cfg = WorldConfig {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        ..Default::default()
    };
    let law = RollingResistanceLinear {
        e_mod: 2e5,
        ..Default::default()
    };
    let w = World::new(p, Domain::Open, law, cfg).unwrap();
    (w, PlaneBody::new(Vec3::zeros(), Vec3::z(), n))
}

fn advance(w: &mut World<RollingResistanceLinear>, plane: &mut PlaneBody, steps: usize) {
    for _ in 0..steps {
        let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] = &mut [plane];
        w.step_with(bodies).unwrap();
    }
}

fn state_bits<L>(w: &World<L>) -> Vec<u64>
where
    L: dem_core::ContactLaw,
{
    let p = w.particles();
    let mut b: Vec<u64> = p
        .position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
        .chain(&p.force)
        .chain(&p.torque)
        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        .collect();
    // Histories of the pairs in contact (a rebuild may list other non-touching pairs).
    for (pair, h) in w.pairs().iter().zip(w.histories()) {
        if !h.is_fresh() {
            b.push(((pair.i as u64) << 32) | pair.j as u64);
            b.extend(
                h.shear_force
                    .iter()
                    .chain(h.rolling_moment.iter())
                    .map(|x| x.to_bits()),
            );
        }
    }
    b
}

#[test]
fn add_velocities_matches_particles_mut_bitwise_without_forcing_a_rebuild() {
    let (mut a, mut pa) = pile(21);
    advance(&mut a, &mut pa, 700);
    let (mut b, mut pb) = (a.clone(), pa.clone());
    let dv = Vec3::new(0.03, -0.02, 0.01);
    let e_before = a.energy();
    a.add_velocities(&vec![dv; a.particles().len()]).unwrap();
    {
        let p = b.particles_mut();
        for v in p.velocity.iter_mut() {
            *v += dv;
        }
    }
    // The booked supply equals the kinetic energy added, so the balance is unchanged.
    let e_after = a.energy();
    let dke = e_after.kinetic_translational - e_before.kinetic_translational;
    let booked = e_after.ledger.prescribed_work - e_before.ledger.prescribed_work;
    assert!(dke.abs() > 0.0);
    assert!(
        (booked - dke).abs() <= 1e-12 * e_before.kinetic_translational,
        "booked {booked} J, kinetic change {dke} J"
    );
    assert!(
        (e_after.balance() - e_before.balance()).abs() <= 1e-12 * e_before.kinetic_translational
    );
    let (ra, rb) = (a.rebuild_count(), b.rebuild_count());
    advance(&mut a, &mut pa, 1);
    advance(&mut b, &mut pb, 1);
    assert_eq!(
        a.rebuild_count(),
        ra,
        "add_velocities must not force a rebuild"
    );
    assert_eq!(b.rebuild_count(), rb + 1, "particles_mut forces one");
    advance(&mut a, &mut pa, 300);
    advance(&mut b, &mut pb, 300);
    assert!(a.contact_count() > 50, "{} contacts", a.contact_count());
    let (sa, sb) = (state_bits(&a), state_bits(&b));
    assert_eq!(sa.len(), sb.len());
    let diff = sa.iter().zip(&sb).filter(|(x, y)| x != y).count();
    assert_eq!(diff, 0, "{diff} of {} words differ", sa.len());
}

#[test]
fn add_velocity_moves_one_particle_and_books_its_kinetic_energy() {
    // Two spheres far apart: no contact, so the added velocity is pure free flight.
    let make = || {
        let mut p = Particles::new(
            vec![Vec3::zeros(), Vec3::new(0.05, 0.0, 0.0)],
            vec![0.002, 0.003],
            RHO,
        )
        .unwrap();
        p.set_velocity(1, Vec3::new(0.1, -0.2, 0.3)).unwrap();
        World::new(
            p,
            Domain::Open,
            LinearSpring::liggghts_benchmark(),
            WorldConfig::default(),
        )
        .unwrap()
    };
    let mut w = make();
    let mut reference = make();
    let m = w.particles().mass[1];
    let v0 = w.particles().velocity[1];
    let dv = Vec3::new(0.5, 0.0, -0.25);
    w.add_velocity(1, dv).unwrap();
    assert_eq!(w.particles().velocity[1], v0 + dv);
    assert_eq!(w.particles().velocity[0], Vec3::zeros());
    let booked = w.energy().ledger.prescribed_work;
    let expect = 0.5 * m * ((v0 + dv).norm_squared() - v0.norm_squared());
    assert!(
        (booked - expect).abs() <= 1e-15 * expect.abs(),
        "{booked} vs {expect}"
    );
    let dt = w.time_step();
    w.run(10).unwrap();
    reference.run(10).unwrap();
    let dx = w.particles().position[1] - reference.particles().position[1];
    // Rounding of positions of 0.05 m over 10 steps: a few 1e-17 m.
    assert!((dx - dv * (10.0 * dt)).norm() <= 1e-15, "dx = {dx}");
    assert_eq!(w.rebuild_count(), reference.rebuild_count());
    let e = w.energy();
    assert!((e.balance() - reference.energy().balance()).abs() <= 1e-15 * expect.abs());
}

#[test]
fn bad_velocity_edits_return_errors_and_change_nothing() {
    let (mut w, _) = pile(5);
    let n = w.particles().len();
    let before = w.particles().velocity.clone();
    let ledger = w.energy().ledger;
    assert!(matches!(
        w.add_velocity(n, Vec3::x()),
        Err(Error::IndexOutOfRange { index, len }) if index == n && len == n
    ));
    assert!(matches!(
        w.add_velocity(3, Vec3::new(f64::NAN, 0.0, 0.0)),
        Err(Error::NonFiniteVector { index: 3, .. })
    ));
    assert!(matches!(
        w.add_velocity(2, Vec3::new(0.0, f64::MAX, 0.0) * 2.0),
        Err(Error::NonFiniteVector { index: 2, .. })
    ));
    assert!(matches!(
        w.add_velocities(&vec![Vec3::zeros(); n - 1]),
        Err(Error::LengthMismatch { got, expected, .. }) if got == n - 1 && expected == n
    ));
    let mut dv = vec![Vec3::x(); n];
    dv[40] = Vec3::new(0.0, 0.0, f64::INFINITY);
    assert!(matches!(
        w.add_velocities(&dv),
        Err(Error::NonFiniteVector { index: 40, .. })
    ));
    assert_eq!(
        w.particles().velocity,
        before,
        "nothing may change on error"
    );
    assert_eq!(w.energy().ledger, ledger);
}

#[test]
fn time_step_is_forced_reports_how_the_step_was_set() {
    let (mut w, _) = pile(6);
    assert!(!w.time_step_is_forced(), "new() uses the stable estimate");
    let limit = w.stable_time_step();
    w.force_time_step(3.0 * limit).unwrap();
    assert!(w.time_step_is_forced());
    assert_eq!(w.time_step(), 3.0 * limit);
    w.set_time_step(0.5 * limit).unwrap();
    assert!(!w.time_step_is_forced());
    // A rejected forced step leaves the flag as it was.
    assert!(w.force_time_step(-1.0).is_err());
    assert!(!w.time_step_is_forced());
}

fn contact_bits(c: &ContactInfo) -> Vec<u64> {
    let mut b = vec![
        c.i as u64,
        c.j as u64,
        c.overlap.to_bits(),
        c.normal_force.to_bits(),
    ];
    for v in [c.normal, c.branch, c.shear_force, c.force] {
        b.extend(v.iter().map(|x| x.to_bits()));
    }
    b
}

#[test]
fn contacts_after_a_checkpoint_reload_equal_those_before_saving() {
    let (mut w, mut plane) = pile(8);
    advance(&mut w, &mut plane, 800);
    let json = serde_json::to_string(&w).unwrap();
    let r: World<RollingResistanceLinear> = serde_json::from_str(&json).unwrap();
    let before: Vec<Vec<u64>> = w.contacts().map(|c| contact_bits(&c)).collect();
    let after: Vec<Vec<u64>> = r.contacts().map(|c| contact_bits(&c)).collect();
    assert!(before.len() > 50, "{} contacts", before.len());
    let loaded = r.contacts().filter(|c| c.normal_force > 0.0).count();
    assert!(loaded > 50, "reloaded contacts carry forces: {loaded}");
    assert_eq!(before, after);
    // And the reloaded world still continues bitwise.
    let (mut r, mut plane_r) = (r, plane.clone());
    advance(&mut w, &mut plane, 50);
    advance(&mut r, &mut plane_r, 50);
    assert_eq!(state_bits(&w), state_bits(&r));
}

#[test]
fn a_checkpoint_without_pair_forces_still_loads_and_resumes() {
    // Checkpoints written before the pair forces were saved lack the field: they load
    // with no contact forces (zero until the next step) and continue bitwise.
    let (mut w, mut plane) = pile(9);
    advance(&mut w, &mut plane, 800);
    let mut v: serde_json::Value = serde_json::to_value(&w).unwrap();
    assert!(v.as_object_mut().unwrap().remove("out").is_some());
    let mut r: World<RollingResistanceLinear> = serde_json::from_value(v).unwrap();
    assert!(r.contacts().all(|c| c.force == Vec3::zeros()));
    let mut plane_r = plane.clone();
    advance(&mut w, &mut plane, 5);
    advance(&mut r, &mut plane_r, 5);
    assert_eq!(state_bits(&w), state_bits(&r));
    assert!(r.contacts().filter(|c| c.normal_force > 0.0).count() > 50);
}

#[test]
fn prescribing_a_velocity_mid_run_takes_effect_at_the_next_step() {
    // The engine caches whether any particle is constrained; the setters must refresh it.
    let (mut w, mut plane) = pile(12);
    advance(&mut w, &mut plane, 50);
    let vp = Vec3::new(0.0, 0.02, 0.0);
    w.set_prescribed_velocity(17, Some(vp)).unwrap();
    let x0 = w.particles().position[17];
    let dt = w.time_step();
    advance(&mut w, &mut plane, 20);
    assert_eq!(w.particles().velocity[17], vp);
    assert_eq!(w.particles().angular_velocity[17], Vec3::zeros());
    let dx = w.particles().position[17] - x0;
    assert!((dx - vp * (20.0 * dt)).norm() <= 1e-15, "dx = {dx}");
    // Released through particles_mut: it falls again under gravity.
    w.particles_mut().prescribed_velocity[17] = None;
    w.particles_mut().fixed[18] = true;
    advance(&mut w, &mut plane, 20);
    assert!(w.particles().velocity[17].z < 0.0);
    assert_eq!(w.particles().velocity[18], Vec3::zeros());
}

#[test]
fn particle_forces_equal_the_sum_of_their_contact_forces_across_many_kernel_tasks() {
    // 12^3 spheres on a jittered lattice in a periodic cell, overlapping their neighbours:
    // about 5,300 listed pairs, i.e. ten kernel tasks, and pairs across the cell faces.
    // Each particle's force, however the engine splits the sum between the kernel and
    // the gather, must be the sum of its contacts' forces.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
    let (m, a) = (12usize, 0.004);
    let mut pos = Vec::new();
    let mut rad = Vec::new();
    for k in 0..m * m * m {
        let c = Vec3::new((k % m) as f64, ((k / m) % m) as f64, (k / (m * m)) as f64);
        let j = Vec3::new(
            rng.gen_range(-0.05..0.05),
            rng.gen_range(-0.05..0.05),
            rng.gen_range(-0.05..0.05),
        );
        pos.push((c + Vec3::repeat(0.5) + j) * a);
        rad.push(a * rng.gen_range(0.5..0.56));
    }
    let mut p = Particles::new(pos, rad, RHO).unwrap();
    for i in 0..p.len() {
        let v = Vec3::new(
            rng.gen_range(-0.1..0.1),
            rng.gen_range(-0.1..0.1),
            rng.gen_range(-0.1..0.1),
        );
        p.set_velocity(i, v).unwrap();
    }
    let l = m as f64 * a;
    let cell = dem_core::PeriodicCell::orthorhombic(Vec3::zeros(), Vec3::repeat(l)).unwrap();
    let mut w = World::new(
        p,
        Domain::Periodic(cell),
        LinearSpring::liggghts_benchmark(),
        WorldConfig::default(),
    )
    .unwrap();
    w.set_time_step(1e-6).unwrap();
    w.run(20).unwrap();
    w.compute_forces().unwrap();
    assert!(w.pairs().len() > 5000, "{} pairs", w.pairs().len());
    let n = w.particles().len();
    let mut sum = vec![Vec3::zeros(); n];
    let mut count = 0;
    for c in w.contacts() {
        sum[c.i] += c.force;
        sum[c.j] -= c.force;
        count += 1;
    }
    assert!(count > 3000, "{count} contacts");
    let scale = w.contacts().map(|c| c.force.norm()).fold(0.0, f64::max);
    let worst = (0..n)
        .map(|i| (w.particles().force[i] - sum[i]).norm())
        .fold(0.0, f64::max);
    assert!(
        worst <= 1e-12 * scale,
        "worst mismatch {worst} N (largest contact {scale} N)"
    );
}

#[test]
fn an_inconsistent_checkpoint_is_an_error_not_a_panic() {
    let (mut w, mut plane) = pile(14);
    advance(&mut w, &mut plane, 300);
    let v: serde_json::Value = serde_json::to_value(&w).unwrap();
    let load = |edit: &dyn Fn(&mut serde_json::Value)| -> World<RollingResistanceLinear> {
        let mut v = v.clone();
        edit(&mut v);
        serde_json::from_value(v).unwrap()
    };
    // One history too few.
    let mut r = load(&|v| {
        v["history"].as_array_mut().unwrap().pop();
    });
    assert!(matches!(
        r.step(),
        Err(Error::LengthMismatch { what, .. }) if what.contains("histories")
    ));
    // A j-side index pointing at a pair of another particle.
    let mut r = load(&|v| {
        let jl = v["j_list"].as_array_mut().unwrap();
        let last = jl.len() - 1;
        jl.swap(0, last);
    });
    assert!(matches!(r.step(), Err(Error::InvalidParameter { .. })));
    // An index beyond the list.
    let mut r = load(&|v| {
        v["j_list"][3] = serde_json::json!(u32::MAX);
    });
    assert!(matches!(r.step(), Err(Error::InvalidParameter { .. })));
    // The unedited checkpoint steps.
    let mut r = load(&|_| {});
    assert!(r.step().is_ok());
}

#[test]
fn the_verlet_skin_changes_the_list_and_the_step_estimate_but_no_force() {
    // The same pile from the same state, shaken onto the floor with a narrow and a wide
    // skin at one fixed step: a touching pair is listed with any skin and a listed pair
    // that does not touch adds nothing, so every bit of the motion must agree.
    let run = |skin_radii: f64| {
        let (mut w, mut plane) = pile(11);
        advance(&mut w, &mut plane, 300);
        let dt = w.time_step();
        let r_min = w.particles().min_radius();
        w.set_skin(skin_radii * r_min).unwrap();
        assert_eq!(w.skin(), skin_radii * r_min);
        let builds = w.rebuild_count();
        // The step the pile ran with, kept (not re-estimated from either list).
        w.force_time_step(dt).unwrap();
        advance(&mut w, &mut plane, 900);
        (
            state_bits(&w),
            w.rebuild_count() - builds,
            w.pairs().len(),
            w.stable_time_step(),
        )
    };
    let (narrow, narrow_builds, narrow_pairs, narrow_dt) = run(0.1);
    let (wide, wide_builds, wide_pairs, wide_dt) = run(2.0);
    assert_eq!(narrow, wide, "the skin moved a grain");
    assert!(
        narrow_builds > 2 * wide_builds && wide_builds >= 1,
        "rebuilds: narrow {narrow_builds}, wide {wide_builds}"
    );
    assert!(
        wide_pairs > 2 * narrow_pairs,
        "listed pairs: narrow {narrow_pairs}, wide {wide_pairs}"
    );
    assert!(
        wide_dt < narrow_dt,
        "every listed pair counts in the estimate: {wide_dt} against {narrow_dt}"
    );
    // Bad skins are refused by name, and leave the world as it was.
    let (mut w, _) = pile(11);
    let skin = w.skin();
    for bad in [-1e-4, f64::NAN, f64::INFINITY] {
        match w.set_skin(bad) {
            Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "skin"),
            other => panic!("skin {bad}: {other:?}"),
        }
        assert_eq!(w.skin(), skin);
    }
    // A periodic cell 0.03 m wide holds a reach 2 r_max + skin of at most 15 mm: with
    // 2 mm grains a 10 mm skin passes the minimum-image limit, 12 mm does not.
    let p = Particles::new(
        vec![Vec3::new(0.005, 0.005, 0.005), Vec3::new(0.02, 0.02, 0.02)],
        vec![0.002, 0.002],
        RHO,
    )
    .unwrap();
    let cell = dem_core::PeriodicCell::orthorhombic(Vec3::zeros(), Vec3::repeat(0.03)).unwrap();
    let mut w = World::new(
        p,
        Domain::Periodic(cell),
        LinearSpring::liggghts_benchmark(),
        WorldConfig::default(),
    )
    .unwrap();
    w.set_skin(0.010).unwrap();
    match w.set_skin(0.012) {
        Err(Error::InvalidCell { value, .. }) => assert_eq!(value, 0.03),
        other => panic!("skin 12 mm in a 30 mm cell: {other:?}"),
    }
    assert_eq!(w.skin(), 0.010);
}
