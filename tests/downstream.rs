//! Written as a downstream user writes code: the public API only, the way someone who
//! reproduces another DEM code's published drained test uses the crates. Their packing
//! comes from a plain `x y z r` file, their time step is the other code's, their contact
//! law is their own. Each test is one thing such a user met and needs to work.

use std::sync::OnceLock;

use boundary_conditions::{Boundary, BoundaryKind, RigidBox, RigidBoxConfig, TimeStepPolicy};
use dem_core::dump::parse_xyzr;
use dem_core::law::{
    objective_history, spring_with_cap, ContactGeometry, ContactHistory, ContactLaw, ContactOutput,
    Stiffness,
};
use dem_core::{
    Domain, ExternalBody, Particles, RollingResistanceLinear, Vec3, World, WorldConfig,
};
use triaxial::{
    prepare, run_monotonic, MonotonicConfig, SampleBoundary, SampleSpec, SpecimenShape,
};

const P0: f64 = 100e3;
const DENSITY: f64 = 2650.0;

/// A small packing consolidated to `P0` in a rigid box, written out as another code would
/// write it: `x y z r` lines, plus the box corners and the law it was made with.
struct Exported {
    text: String,
    lo: Vec3,
    hi: Vec3,
    law: RollingResistanceLinear,
    stresses: [f64; 4],
}

fn exported() -> &'static Exported {
    static S: OnceLock<Exported> = OnceLock::new();
    S.get_or_init(|| {
        let shape = SpecimenShape::Box {
            width_x: 0.03,
            width_y: 0.03,
            height: 0.045,
        };
        let mut spec = SampleSpec::new(BoundaryKind::RigidBox, shape, 150, P0);
        spec.preparation_friction = 0.3;
        spec.shear_law = spec.shear_law.with_rolling_friction(0.0);
        spec.seed = 11;
        let s = prepare(&spec).expect("prepared");
        let SampleBoundary::RigidBox(b) = &s.boundary else {
            panic!("a rigid-box sample")
        };
        let w = b.wall_positions();
        let p = s.world.particles();
        let mut text = String::from("# x y z r [m], consolidated to 100 kPa\n");
        for i in 0..p.len() {
            let x = p.position[i];
            text += &format!("{} {} {} {}\n", x.x, x.y, x.z, p.radius[i]);
        }
        Exported {
            text,
            lo: Vec3::new(w[0], w[2], w[4]),
            hi: Vec3::new(w[1], w[3], w[5]),
            law: RollingResistanceLinear {
                mu_r: 0.0,
                ..Default::default()
            },
            stresses: s.report.stresses,
        }
    })
}

/// The user's world: the packing file read into a fresh world (no histories, no forces).
fn world_from_file<L: ContactLaw>(law: L) -> World<L> {
    let pk = parse_xyzr(&exported().text, "packing.txt").expect("reads");
    let p = Particles::new(pk.position, pk.radius, DENSITY).expect("particles");
    World::new(p, Domain::Open, law, WorldConfig::default()).expect("world")
}

/// A rate whose inertia number at `P0` is `i` for these grains.
fn rate_for(world: &World<impl ContactLaw>, i: f64) -> f64 {
    let p = world.particles();
    let d = p.mean_diameter();
    i / (d * (DENSITY / P0).sqrt())
}

fn short_drained(world: &World<impl ContactLaw>) -> MonotonicConfig {
    let mut c = MonotonicConfig::drained(P0, rate_for(world, 1e-3), 0.002);
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 2e-3;
    c
}

#[test]
fn a_box_built_around_a_packing_read_from_a_file_reports_its_stress_and_a_test_starts_from_it() {
    let e = exported();
    let mut world = world_from_file(e.law);
    let mut b = RigidBox::new(&world, RigidBoxConfig::new(e.lo, e.hi)).expect("box");
    // Before any step: the walls carry the packing's normal forces, as at the end of its
    // consolidation (the tangential wall forces do not enter a wall's normal stress).
    let s = b.state();
    let measured = [
        s.lateral_stress[0],
        s.lateral_stress[1],
        s.axial_stress_top,
        s.axial_stress_bottom,
    ];
    for (m, c) in measured.iter().zip(e.stresses) {
        assert!(
            (m / c - 1.0).abs() < 0.02,
            "fresh box {m} Pa, consolidated {c} Pa"
        );
    }
    let cfg = short_drained(&world);
    let r = run_monotonic(&mut world, &mut b, &cfg).expect("runs");
    let first = &r.records[0];
    assert!(
        (first.p_eff / P0 - 1.0).abs() < 0.02,
        "p'_0 {}",
        first.p_eff
    );
    let last = r.records.last().unwrap();
    assert!(
        last.eps_a >= 0.002 && last.q > 0.1 * P0,
        "q {} at {}",
        last.q,
        last.eps_a
    );
}

#[test]
fn a_forced_time_step_is_kept_through_a_whole_test() {
    let e = exported();
    let mut world = world_from_file(e.law);
    let mut b = RigidBox::new(&world, RigidBoxConfig::new(e.lo, e.hi)).expect("box");
    // The other code's step: 0.6 of our estimate (not a value the box would pick).
    let forced = 0.6 * b.stable_time_step(&world);
    world.force_time_step(forced).unwrap();
    let cfg = short_drained(&world);
    let r = run_monotonic(&mut world, &mut b, &cfg).expect("runs");
    assert_eq!(world.time_step(), forced);
    assert!(world.time_step_is_forced());
    // Every step was that step: the clock is the step count times it.
    let t = world.step_count() as f64 * forced;
    assert!(
        (world.time() - t).abs() < 1e-9 * t,
        "{} vs {t}",
        world.time()
    );
    assert!(r.records.len() > 2);
    // Under the Check policy a forced step is not refused either.
    let mut cfg = RigidBoxConfig::new(e.lo, e.hi);
    cfg.time_step = TimeStepPolicy::Check;
    let mut world = world_from_file(e.law);
    let mut b = RigidBox::new(&world, cfg).expect("box");
    world
        .force_time_step(1.2 * b.stable_time_step(&world))
        .unwrap();
    assert!(b.step(&mut world).is_ok());
}

/// The user's own law: constant stiffness, Coulomb friction, no damping, no rolling.
#[derive(Clone)]
struct Elastic {
    k: f64,
    mu: f64,
}

impl ContactLaw for Elastic {
    fn contact(&self, g: &ContactGeometry, h: &mut ContactHistory) -> ContactOutput {
        let fn_mag = self.k * g.overlap;
        objective_history(h, g, false);
        let vt = g.rel_velocity - g.rel_velocity.dot(&g.normal) * g.normal;
        let (fs, lost, _) = spring_with_cap(
            h.shear_force,
            h.shear_force - self.k * g.dt * vt,
            self.k,
            self.mu * fn_mag,
        );
        h.shear_force = fs;
        ContactOutput {
            force: fs - fn_mag * g.normal,
            normal_force: fn_mag,
            friction_dissipation: lost,
            ..Default::default()
        }
    }
    fn surface_law(&self, mu: f64) -> Self {
        Self { mu, ..*self }
    }
    fn stiffness(&self, _r1: f64, _r2: f64) -> Stiffness {
        Stiffness {
            normal: self.k,
            tangential: self.k,
            rolling: 0.0,
        }
    }
    fn validate(&self) -> Result<(), dem_core::Error> {
        Ok(())
    }
}

#[test]
fn a_custom_law_bounces_a_grain_off_a_wall_of_the_box_without_losing_energy() {
    // One grain flying head-on at the top platen, no damping anywhere: an elastic law
    // gives it back its speed, reversed; the box's energy account sees no loss.
    let r = 1e-3;
    let v0 = 0.05;
    let p = Particles::new(vec![Vec3::new(0.005, 0.005, 0.005)], vec![r], DENSITY).unwrap();
    let cfg = WorldConfig {
        local_damping: 0.0,
        ..WorldConfig::default()
    };
    let mut world = World::new(p, Domain::Open, Elastic { k: 1e4, mu: 0.3 }, cfg).unwrap();
    world.particles_mut().velocity[0] = Vec3::new(0.0, 0.0, v0);
    let mut b = RigidBox::new(
        &world,
        RigidBoxConfig::new(Vec3::zeros(), Vec3::repeat(0.01)),
    )
    .expect("box");
    // A step well below the limit: the leapfrog's error in a contact that starts and ends
    // between two steps is first order in the step (1 % at the limit itself).
    world
        .force_time_step(0.02 * b.stable_time_step(&world))
        .unwrap();
    let mut touched = false;
    for _ in 0..2_000_000 {
        b.step(&mut world).unwrap();
        touched |= !b.wall_contacts().is_empty();
        if touched && b.wall_contacts().is_empty() && world.particles().velocity[0].z < 0.0 {
            break;
        }
    }
    assert!(touched, "the grain reached the platen");
    let v = world.particles().velocity[0];
    assert!((v.z / -v0 - 1.0).abs() < 1e-3, "rebound {v:?}");
    assert!(v.x.abs() + v.y.abs() < 1e-12 * v0);
    // `energy()` on the box is not ambiguous with both traits in scope, and one account.
    let e = b.energy();
    assert_eq!(e, Boundary::energy(&b));
    assert_eq!(e, ExternalBody::energy(&b));
    assert!(e.dissipated.abs() < 1e-12, "dissipated {e:?}");
}

#[test]
fn a_plain_packing_file_reads_back_to_the_bits_written_and_bad_lines_are_named() {
    let e = exported();
    let pk = parse_xyzr(&e.text, "packing.txt").unwrap();
    assert_eq!(pk.id.len(), 150);
    assert_eq!(pk.id[0], 1);
    // Commas and tabs are separators too; the values are the same bits.
    let csv = e.text.replace(' ', ",\t");
    assert_eq!(parse_xyzr(&csv, "packing.csv").unwrap(), pk);
    // The box encloses every sphere, and the spheres lie in the box they were made in.
    for (x, r) in pk.position.iter().zip(&pk.radius) {
        for a in 0..3 {
            assert!(x[a] - r >= pk.box_lo[a] && x[a] + r <= pk.box_hi[a]);
            assert!(x[a] >= e.lo[a] && x[a] <= e.hi[a]);
        }
    }
    for (text, needle) in [
        ("0 0 0 1\n1 2 3\n", "line 2"),
        ("# c\n0 0 0 -1\n", "radius -1"),
        ("0 0 NaN 1\n", "field 3"),
        ("# nothing\n", "no sphere"),
    ] {
        let m = parse_xyzr(text, "p.txt").unwrap_err().to_string();
        assert!(m.contains(needle) && m.contains("p.txt"), "{m}");
    }
}

/// A boundary of one's own: the rigid box with a step counter, delegating everything else.
/// (A new boundary is one file like this one plus, if it is a new kind, an enum variant.)
struct CountingBox<L: ContactLaw> {
    inner: RigidBox<L>,
    steps: u64,
}

impl<L: ContactLaw> Boundary<L> for CountingBox<L> {
    fn kind(&self) -> BoundaryKind {
        self.inner.kind()
    }
    fn name(&self) -> &'static str {
        "CountingBox"
    }
    fn set_lateral_control(
        &mut self,
        c: boundary_conditions::LateralControl,
    ) -> boundary_conditions::Result<()> {
        self.inner.set_lateral_control(c)
    }
    fn set_axial_control(
        &mut self,
        c: boundary_conditions::AxialControl,
    ) -> boundary_conditions::Result<()> {
        self.inner.set_axial_control(c)
    }
    fn lateral_control(&self) -> boundary_conditions::LateralControl {
        self.inner.lateral_control()
    }
    fn axial_control(&self) -> boundary_conditions::AxialControl {
        self.inner.axial_control()
    }
    fn step(&mut self, world: &mut World<L>) -> boundary_conditions::Result<()> {
        self.steps += 1;
        self.inner.step(world)
    }
    fn state(&self) -> boundary_conditions::BoundaryState {
        self.inner.state()
    }
    fn reset_reference(&mut self) {
        self.inner.reset_reference()
    }
    fn stable_time_step(&self, world: &World<L>) -> f64 {
        self.inner.stable_time_step(world)
    }
    fn boundary_contacts(&self) -> Vec<granular_stats::Contact> {
        self.inner.boundary_contacts()
    }
    fn energy(&self) -> dem_core::BodyEnergy {
        self.inner.energy()
    }
    fn specimen_extent(&self, world: &World<L>) -> Option<(Vec3, f64)> {
        Boundary::specimen_extent(&self.inner, world)
    }
    fn servo_compliance(&self, world: &World<L>) -> [f64; 2] {
        Boundary::servo_compliance(&self.inner, world)
    }
}

#[test]
fn a_boundary_of_ones_own_is_driven_by_the_protocol_to_the_same_bits_and_every_column() {
    let e = exported();
    let cfg = {
        let w = world_from_file(e.law);
        short_drained(&w)
    };
    let mut w1 = world_from_file(e.law);
    let mut plain = RigidBox::new(&w1, RigidBoxConfig::new(e.lo, e.hi)).unwrap();
    let r1 = run_monotonic(&mut w1, &mut plain, &cfg).unwrap();
    let mut w2 = world_from_file(e.law);
    let mut own = CountingBox {
        inner: RigidBox::new(&w2, RigidBoxConfig::new(e.lo, e.hi)).unwrap(),
        steps: 0,
    };
    let r2 = run_monotonic(&mut w2, &mut own, &cfg).unwrap();
    assert_eq!(r2.boundary, "CountingBox");
    assert_eq!(own.steps, w2.step_count());
    // The protocol asks the boundary, never its type: the same records, bit for bit,
    // every column measured (the void ratio in the measurement sphere included).
    assert_eq!(r1.records, r2.records);
    assert!(r2
        .records
        .iter()
        .all(|r| r.values().iter().all(|v| v.is_finite())));
}

#[test]
fn integral_action_holds_the_lateral_stress_of_a_fast_test_on_its_target() {
    // A fast drained test (I = 5e-3): the proportional servo's lateral stress stands off
    // its target while the walls follow the bulging sample; integral action removes it.
    let e = exported();
    let run = |beta: f64| {
        let mut world = world_from_file(e.law);
        let mut b = RigidBox::new(&world, RigidBoxConfig::new(e.lo, e.hi)).unwrap();
        let servo = boundary_conditions::ServoConfig {
            integral_gain: beta,
            ..b.config().servo
        };
        b.set_servo(servo).unwrap();
        let mut cfg = MonotonicConfig::drained(P0, rate_for(&world, 5e-3), 0.004);
        cfg.records.interval = 50;
        cfg.quasi_static.max_inertia_number = 1e-2;
        let r = run_monotonic(&mut world, &mut b, &cfg).unwrap();
        let late = &r.records[r.records.len() / 2..];
        late.iter().map(|x| x.s_r / P0 - 1.0).sum::<f64>() / late.len() as f64
    };
    let (p_only, pi) = (run(0.0), run(0.005));
    assert!(p_only.abs() > 2e-3, "the proportional servo lags: {p_only}");
    assert!(pi.abs() < 0.3 * p_only.abs(), "P {p_only}, PI {pi}");
}

#[test]
fn a_drained_test_on_the_periodic_cell_from_a_toml_configuration() {
    // A configuration file as a user writes it: only the keys that differ from the
    // defaults. The sample is built from it, prepared, and sheared drained.
    let text = r#"
        n = 300
        strain = 0.002
        inertia = 0.001
        cell_pressure = 100000.0
        seed = 5
        boundaries = ["PeriodicCell"]
    "#;
    let cfg: triaxial::config::DrainedCompareConfig = triaxial::config::parse(text).unwrap();
    let spec = cfg.spec(BoundaryKind::PeriodicCell);
    assert_eq!((spec.seed, spec.cell_pressure), (5, 100e3));
    let sample = prepare(&spec).expect("prepared");
    let p = sample.world.particles();
    assert_eq!(p.len(), 300);
    let rate = cfg.inertia / (p.mean_diameter() * (spec.grain_density / cfg.cell_pressure).sqrt());
    let mut test = MonotonicConfig::drained(cfg.cell_pressure, rate, cfg.strain);
    test.records.interval = 100;
    test.quasi_static.max_inertia_number = 2e-3;
    let r = sample.run_monotonic(&test).expect("runs");
    // Drained: the cell holds the lateral stress at the cell pressure, the deviator rises.
    for rec in &r.records {
        assert!(
            (rec.s_r / 100e3 - 1.0).abs() < 0.02,
            "s_r {} at {}",
            rec.s_r,
            rec.eps_a
        );
    }
    let (first, last) = (&r.records[0], r.records.last().unwrap());
    assert!(
        last.eps_a >= 0.002 && last.q > first.q + 0.1 * 100e3,
        "q {} -> {}",
        first.q,
        last.q
    );
    // An unknown key is an error naming it, not a silent default.
    let e = triaxial::config::parse::<triaxial::config::DrainedCompareConfig>("strian = 0.1")
        .unwrap_err()
        .to_string();
    assert!(e.contains("strian"), "{e}");
}

#[test]
fn a_test_at_a_true_strain_rate_follows_the_logarithmic_strain() {
    let e = exported();
    let mut world = world_from_file(e.law);
    let mut b = RigidBox::new(&world, RigidBoxConfig::new(e.lo, e.hi)).unwrap();
    let mut cfg = short_drained(&world);
    cfg.true_strain_rate = true;
    let rate = cfg.axial_strain_rate;
    let r = run_monotonic(&mut world, &mut b, &cfg).unwrap();
    for rec in &r.records[1..] {
        let log_strain = -(1.0 - rec.eps_a).ln();
        assert!(
            (log_strain / (rate * rec.time) - 1.0).abs() < 1e-3,
            "{log_strain} at {}",
            rec.time
        );
    }
}

/// A body of one's own whose hook fails with its own error type.
struct Failing;

#[derive(Debug, PartialEq)]
struct OutOfFuel {
    step: u64,
}

impl std::fmt::Display for OutOfFuel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "out of fuel at step {}", self.step)
    }
}

impl std::error::Error for OutOfFuel {}

impl<L: ContactLaw> ExternalBody<L> for Failing {
    fn add_forces(
        &mut self,
        _: &Particles,
        _: &L,
        _: f64,
        _: &mut dem_core::ForceSink<'_>,
    ) -> Result<(), dem_core::Error> {
        Err(dem_core::Error::Body(dem_core::SharedError::new(
            OutOfFuel { step: 7 },
        )))
    }
}

#[test]
fn errors_keep_their_sources_a_body_error_and_an_os_error_are_reached_by_the_chain() {
    use std::error::Error as _;
    // A body's own error comes back as the source of the engine's, of its own type, and
    // its text appears once in the chain.
    let p = Particles::new(vec![Vec3::new(0.0, 0.0, 0.0)], vec![1e-3], DENSITY).unwrap();
    let mut world = World::new(
        p,
        Domain::Open,
        RollingResistanceLinear::default(),
        WorldConfig::default(),
    )
    .unwrap();
    let e = world.step_with(&mut [&mut Failing]).unwrap_err();
    let source = e.source().expect("the body's error is the source");
    let mine = e
        .source()
        .and_then(|s| s.downcast_ref::<dem_core::SharedError>())
        .and_then(|s| s.downcast_ref::<OutOfFuel>());
    assert_eq!(mine, Some(&OutOfFuel { step: 7 }), "{source}");
    let chain = triaxial::error_chain(&e);
    assert_eq!(chain.matches("out of fuel").count(), 1, "{chain}");
    // A file that is not there: the OS error is kept, with its kind, as the source.
    let missing = std::path::Path::new("/nonexistent/dir/sample.json");
    let e = triaxial::PreparedSample::load(missing).unwrap_err();
    let triaxial::TriaxialError::Io { kind, .. } = &e else {
        panic!("expected an i/o error, got {e}");
    };
    assert_eq!(*kind, std::io::ErrorKind::NotFound);
    let os = e
        .source()
        .and_then(|s| s.downcast_ref::<dem_core::SharedError>())
        .and_then(|s| s.downcast_ref::<std::io::Error>())
        .expect("the io::Error is the source");
    assert_eq!(os.kind(), std::io::ErrorKind::NotFound);
    let chain = triaxial::error_chain(&e);
    assert!(
        chain.starts_with("i/o error on /nonexistent/dir/sample.json: "),
        "{chain}"
    );
    assert_eq!(chain.matches(&os.to_string()).count(), 1, "{chain}");
}

#[test]
fn a_law_named_in_a_toml_configuration_is_the_one_the_sample_is_prepared_and_sheared_with() {
    // The LIGGGHTS-style linear spring instead of the paper's law, chosen in the file.
    let text = r#"
        n = 200
        strain = 0.002
        inertia = 0.001
        cell_pressure = 100000.0
        seed = 3
        boundaries = ["RigidBox"]
        porosity_measure = "Paper"
        [shear_law]
        model = "linear_spring"
        k_n = 1.0e6
        k_t = 4.0e5
        mu = 0.5
        mu_r = 0.0
        gamma_n = 0.0
        gamma_t = 0.0
    "#;
    let cfg: triaxial::config::DrainedCompareConfig = triaxial::config::parse(text).unwrap();
    let spec = cfg.spec(BoundaryKind::RigidBox);
    let sample = prepare(&spec).expect("prepared");
    // The world shears with the named law, at its own friction (the preparation's lowered
    // friction does not leak into it), and consolidation met its tolerances with it.
    let dem_core::ContactLawModel::LinearSpring(law) = *sample.world.law() else {
        panic!("the linear spring, got {:?}", sample.world.law());
    };
    assert_eq!((law.k_n, law.k_t, law.mu), (1.0e6, 4.0e5, 0.5));
    assert!(sample.report.stress_error <= spec.stress_tolerance);
    // Its contacts have the law's constant normal stiffness, whatever the radii.
    let k = sample.world.law().stiffness(1e-3, 7e-3);
    assert_eq!(k.normal, 1.0e6);
    let d = sample.world.particles().mean_diameter();
    let rate = cfg.inertia / (d * (spec.grain_density / cfg.cell_pressure).sqrt());
    let mut test = MonotonicConfig::drained(cfg.cell_pressure, rate, cfg.strain);
    test.records.interval = 100;
    test.quasi_static.max_inertia_number = 2e-3;
    let r = sample.run_monotonic(&test).expect("runs");
    let (first, last) = (&r.records[0], r.records.last().unwrap());
    assert!(
        last.eps_a >= 0.002 && last.q > first.q + 0.1 * 100e3,
        "q {} -> {}",
        first.q,
        last.q
    );
    // A model the workspace does not have is refused, not replaced by the default law.
    let bad = text.replace("linear_spring", "hertz_mindlin");
    let e = triaxial::config::parse::<triaxial::config::DrainedCompareConfig>(&bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a contact law"), "{e}");
}

#[test]
fn two_platens_keep_the_mid_height_and_load_the_sample_symmetrically() {
    // The same packing sheared twice: the top platen alone (the paper's) and both platens,
    // each at half the speed (what several DEM codes do).
    let e = exported();
    let run = |two_platens: bool| {
        let mut world = world_from_file(e.law);
        let cfg = RigidBoxConfig {
            two_platens,
            ..RigidBoxConfig::new(e.lo, e.hi)
        };
        let mut b = RigidBox::new(&world, cfg).expect("box");
        let w0 = b.wall_positions();
        let test = short_drained(&world);
        let r = run_monotonic(&mut world, &mut b, &test).expect("runs");
        (r, w0, b.wall_positions())
    };
    let (top, t0, t1) = run(false);
    let (both, b0, b1) = run(true);
    let mid = |w: &[f64; 6]| 0.5 * (w[4] + w[5]);
    let h0 = t0[5] - t0[4];
    // Top platen only: the bottom stays, the mid-height falls by half the shortening.
    assert_eq!(t1[4], t0[4]);
    let eps = top.records.last().unwrap().eps_a;
    assert!((mid(&t0) - mid(&t1) - 0.5 * eps * h0).abs() < 0.02 * eps * h0);
    // Both platens: the mid-height stays (to round-off), the two platens move alike.
    assert!((mid(&b1) - mid(&b0)).abs() < 1e-9 * h0, "{b0:?} -> {b1:?}");
    assert!(((b1[4] - b0[4]) + (b1[5] - b0[5])).abs() < 1e-9 * h0);
    // The same axial strain path.
    let (lt, lb) = (top.records.last().unwrap(), both.records.last().unwrap());
    assert!(
        (lt.eps_a - lb.eps_a).abs() < 1e-3 * lt.eps_a,
        "{} {}",
        lt.eps_a,
        lb.eps_a
    );
    // At this fast rate (I = 1e-3) the moving platen alone carries more than the fixed
    // one, the wave of a one-sided load; two platens load the sample symmetrically, so
    // their two deviators agree several times better. The mean deviators still agree.
    let mean = |r: &triaxial::TestResult, f: &dyn Fn(&triaxial::Record) -> f64| {
        let half = &r.records[r.records.len() / 2..];
        half.iter().map(f).sum::<f64>() / half.len() as f64
    };
    let gap = |r: &triaxial::TestResult| mean(r, &|x| (x.q_top - x.q_bottom).abs());
    assert!(
        gap(&both) < 0.5 * gap(&top),
        "|q_top - q_bottom| {} (both) against {} (top)",
        gap(&both),
        gap(&top)
    );
    let (qt, qb) = (mean(&top, &|x| x.q), mean(&both, &|x| x.q));
    assert!(
        (qb / qt - 1.0).abs() < 0.25,
        "mean q {qt} (top) {qb} (both)"
    );
}
