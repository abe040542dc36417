//! FlexibleMembrane: a CST membrane between two platens around a few hundred grains.
//!
//! One shared preparation per test binary (OnceLock): a contact-free cloud compacted to
//! 100 kPa inside the rigid cylinder, the membrane installed at the consolidated radius,
//! and the sample consolidated again under the membrane's cell pressure.
#![cfg(feature = "membrane")]

use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::{
    specimen_stress, AxialControl, Boundary, BoundaryError, BoundaryKind, CompactionConfig,
    FlexibleMembrane, FlexibleMembraneConfig, LateralControl, NodeMassScaling, RigidCylinder,
};
use dem_core::{Domain, Particles, RollingResistanceLinear, Vec3, World, WorldConfig};
use std::f64::consts::PI;
use std::sync::OnceLock;

type Law = RollingResistanceLinear;
const P0: f64 = 100e3;

fn law() -> Law {
    Law {
        mu: 0.3,
        mu_r: 0.0,
        ..Default::default()
    }
}

fn world_config() -> WorldConfig {
    WorldConfig {
        assumed_contacts: 6,
        ..Default::default()
    }
}

/// Grains of radii 2–4 mm (mean diameter 6 mm) inside the cylinder of radius `W/2` of a
/// `W x W x W` cloud, shifted onto the Z axis. Returns the particles, W.
fn cylinder_cloud(n: usize, seed: u64) -> (Particles, f64) {
    let spec = CloudSpec::for_solid_fraction(n, 2e-3, 4e-3, 0.22, 1.0, seed, false);
    let p = testing::random_cloud(&spec).unwrap();
    let w = spec.hi.x;
    let c = Vec3::new(0.5 * w, 0.5 * w, 0.0);
    let (mut x, mut r) = (Vec::new(), Vec::new());
    for i in 0..p.len() {
        let q = p.position[i] - c;
        if q.xy().norm() + p.radius[i] <= 0.5 * w {
            x.push(q);
            r.push(p.radius[i]);
        }
    }
    (Particles::new(x, r, 2650.0).unwrap(), w)
}

/// Coarsest mesh of the tests: `n_circ` such that the element edge equals the mean grain
/// diameter (6 mm) at the consolidated radius.
fn n_circ_for(radius: f64) -> usize {
    ((2.0 * PI * radius / 6e-3).round() as usize).max(3)
}

/// Radial pressure force on the membrane and the net radial force on its free nodes \[N\]
/// (what mass-proportional damping and inertia still carry: 0 in equilibrium).
fn membrane_balance(b: &FlexibleMembrane<Law>) -> (f64, f64) {
    let m = b.membrane().unwrap();
    let nf = m.nodal_forces();
    let radial = |f: &Vec3, x: &Vec3| f.xy().dot(&x.xy().normalize());
    let free: f64 = (0..m.n_nodes())
        .filter(|&i| !m.is_prescribed(i))
        .map(|i| radial(&nf[i], &m.positions()[i]))
        .sum();
    let pf: f64 = m
        .pressure_forces()
        .iter()
        .zip(m.positions())
        .map(|(f, x)| radial(f, x))
        .sum();
    (pf, free)
}

struct Prepared {
    world: World<Law>,
    boundary: FlexibleMembrane<Law>,
}

fn prepared() -> &'static Prepared {
    static CELL: OnceLock<Prepared> = OnceLock::new();
    CELL.get_or_init(|| {
        let (p, w) = cylinder_cloud(300, 5);
        let mut world = World::new(p, Domain::Open, law(), world_config()).unwrap();
        // The mesh density is fixed here from an estimate of the consolidated radius
        // (a loose cloud of solid fraction ~0.17 shrinks to ~0.6: radius x ~0.65).
        let mut cfg = FlexibleMembraneConfig::new(0.5 * w, 0.0, w, n_circ_for(0.33 * w));
        // Axially fine (about 1.3 mm rows): the first row of triangles hands about half of
        // its pressure to the clamped ring, i.e. to the platen, so a lateral stress
        // fraction of ~row height / H never reaches the grains (15 % with square 6 mm
        // cells on this 4.5 cm sample, measured).
        cfg.n_axial = Some(30);
        // Mass scale and damping from the grains (mass scale ~11, damping ~5e4 1/s here;
        // see FlexibleMembrane::quasi_static_membrane).
        cfg.membrane = FlexibleMembrane::quasi_static_membrane(&world, &cfg, 0.025).unwrap();
        eprintln!(
            "membrane: mass scale {:.2}, damping {:.3e} 1/s",
            cfg.membrane.mass_scale, cfg.membrane.damping
        );
        // Frictionless membrane (latex on grains is lubricated in practice; with 0.3 and
        // the earlier heavy-membrane recipe consolidation did not converge: issue 6).
        cfg.membrane_friction = 0.0;
        cfg.platen_friction = 0.3;
        let mut r = RigidCylinder::new(&world, cfg).unwrap();
        let c = CompactionConfig::new(P0);
        boundary_conditions::compact_isotropic(&mut r, &mut world, &c).unwrap();
        let mut b = r.install_membrane().unwrap();
        // Under the membrane: the lateral stress is the cell pressure exactly; the membrane
        // creeps into the surface voids (membrane penetration) for ~25 000 steps before the
        // grains are balanced. The top platen is servoed to the target; the bottom one
        // carries less by the membrane's share of the axial load (measured 6-9 %, see
        // `platens_balance_with_the_membrane_share`), hence the 12 % tolerance.
        let c = CompactionConfig {
            stress_tolerance: 0.12,
            max_steps: 80_000,
            ..c
        };
        let r = boundary_conditions::compact_isotropic(&mut b, &mut world, &c).unwrap();
        eprintln!(
            "under the membrane: {} steps, unbalanced {:.4}",
            r.steps, r.unbalanced
        );
        b.reset_reference();
        Prepared { world, boundary: b }
    })
}

#[test]
fn with_no_grains_the_membrane_volume_is_the_analytic_cylinder() {
    // One small grain on the axis, touching nothing (a world needs a particle).
    let p = Particles::new(vec![Vec3::new(0.0, 0.0, 0.05)], vec![1e-3], 2650.0).unwrap();
    let world = World::new(p, Domain::Open, law(), world_config()).unwrap();
    let (r, h) = (0.035, 0.1);
    for n in [12usize, 48, 192] {
        let cfg = FlexibleMembraneConfig::new(r, 0.0, h, n);
        let b = FlexibleMembrane::new(&world, cfg).unwrap();
        let s = b.state();
        assert_eq!(s.kind, BoundaryKind::FlexibleMembrane);
        // Eq. 8 on the inscribed polygonal prism is exact for it...
        let polygon = 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin() * h;
        assert!(
            (s.volume - polygon).abs() <= 1e-12 * polygon,
            "{} vs {polygon}",
            s.volume
        );
        // ...and converges to pi R^2 H at second order: relative error 2 pi^2 / (3 n^2)
        // to leading order, slightly less (the next term is positive).
        let err = (s.volume - PI * r * r * h).abs() / (PI * r * r * h);
        let bound = 2.0 * PI * PI / (3.0 * (n * n) as f64);
        assert!(
            err <= bound && err >= 0.95 * bound,
            "n {n}: {err} vs {bound}"
        );
        assert!((s.height - h).abs() < 1e-15);
    }
}

#[test]
fn rigid_cylinder_then_membrane_consolidate_to_100_kpa_and_membrane_pressure_matches_love_weber() {
    let prep = prepared();
    let s = prep.boundary.state();
    assert!(prep.boundary.membrane().is_some());
    assert_eq!(s.lateral_stress[0], P0);
    let err_top = (s.axial_stress_top - P0).abs() / P0;
    let err_bottom = (s.axial_stress_bottom - P0).abs() / P0;
    eprintln!("platens after consolidation: top {err_top:.4}, bottom {err_bottom:.4} off 100 kPa");
    // The consolidation tolerance under the membrane (prepared()); measured: top 0.1 %,
    // bottom 7.8 % (the membrane's share of the axial load).
    assert!(
        err_top < 0.02 && err_bottom < 0.12,
        "{err_top} {err_bottom}"
    );
    // Love–Weber of grain–grain plus grain–boundary contacts over the Eq. 8 volume.
    let sig = specimen_stress(&prep.world, &prep.boundary).unwrap();
    let lateral_lw = 0.5 * (sig[(0, 0)] + sig[(1, 1)]);
    let rel = (lateral_lw - P0).abs() / P0;
    eprintln!(
        "LW lateral {lateral_lw:.1} Pa vs membrane pressure {P0} Pa: {:.2} %; LW axial {:.1} Pa; {} grains, {} membrane contacts",
        100.0 * rel,
        sig[(2, 2)],
        prep.world.particles().len(),
        prep.boundary.coupled_membrane().unwrap().contacts().contacts().len()
    );
    let (pf, free) = membrane_balance(&prep.boundary);
    eprintln!("radial: pressure on the membrane {pf:.2} N, net on its free nodes {free:.2} N");
    // Measured 0.93 % low (the membrane's own hoop compression after it was installed
    // stress-free and the sample shrank a little takes the rest).
    assert!(rel < 0.05, "LW lateral {lateral_lw} vs {P0}: {rel}");
    // The membrane is in equilibrium: what its free nodes still carry net (inertia and
    // damping) is a small part of the pressure load (measured 0.2 %).
    assert!(free.abs() < 0.02 * pf.abs(), "net {free} N of {pf} N");
}

/// Sum of the Z forces of the membrane on the grains \[N\].
fn membrane_z_force_on_grains(b: &FlexibleMembrane<Law>) -> f64 {
    b.coupled_membrane()
        .unwrap()
        .contacts()
        .contacts()
        .iter()
        .map(|c| c.force_on_sphere.z)
        .sum()
}

#[test]
fn platens_balance_with_the_membrane_share_of_the_axial_load() {
    // The membrane wraps round the surface grains (frictionless, but its facets are
    // tilted), so it pushes the grains axially and passes that load to the platens through
    // the clamped rings: the grains alone load the two platens differently, grains plus
    // rings (what a load cell sees) equally.
    let prep = prepared();
    let b = &prep.boundary;
    let [bottom, top] = b.platen_forces();
    let rings = b.ring_forces();
    let fz = membrane_z_force_on_grains(b);
    eprintln!(
        "platens: grains top {top:.3} N bottom {bottom:.3} N, membrane on grains (z) {fz:.3} N, rings top {:.3} bottom {:.3}",
        rings[1], rings[0]
    );
    // Axial balance of the grains: top push down = bottom push up + membrane push up.
    assert!(
        (top - bottom - fz).abs() < 0.02 * top,
        "grains not balanced axially: {top} - {bottom} - {fz}"
    );
    assert!(fz > 0.0, "the membrane should lift the sample: {fz}");
    let (t, bo) = (top + rings[1], bottom + rings[0]);
    assert!(
        (t - bo).abs() < 0.02 * t,
        "load cells top {t} N vs bottom {bo} N"
    );
}

/// Drained compression at `rate` \[1/s\] for `steps` steps on `threads` threads from the
/// prepared sample: final bits of grain and node positions, and every 1 000 steps
/// (axial strain, grains' top and bottom platen stress \[Pa\], load-cell forces top and
/// bottom \[N\]).
fn shear(threads: usize, rate: f64, steps: usize) -> (Vec<u64>, Vec<[f64; 5]>) {
    let prep = prepared();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let mut world = prep.world.clone();
            let mut b = prep.boundary.clone();
            b.set_axial_control(AxialControl::StrainRate {
                rate,
                allow_dynamic: true,
            })
            .unwrap();
            let mut rec = Vec::new();
            for k in 0..steps {
                b.step(&mut world).unwrap();
                if k % 1000 == 999 {
                    let s = b.state();
                    let (p, r) = (b.platen_forces(), b.ring_forces());
                    rec.push([
                        s.axial_strain,
                        s.axial_stress_top,
                        s.axial_stress_bottom,
                        p[1] + r[1],
                        p[0] + r[0],
                    ]);
                }
            }
            let bits = world
                .particles()
                .position
                .iter()
                .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                .chain(
                    b.membrane()
                        .unwrap()
                        .positions()
                        .iter()
                        .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()),
                )
                .collect();
            (bits, rec)
        })
}

#[test]
fn drained_compression_to_two_percent_is_stable_and_deterministic() {
    // 4 1/s (inertia number ~4e-3, dynamic on purpose to reach a few percent quickly).
    let steps = 12_000;
    let (a, rec) = shear(1, 4.0, steps);
    let (b, _) = shear(2, 4.0, steps);
    assert!(a == b, "1 and 2 threads differ");
    let last = rec.last().unwrap();
    eprintln!("drained at 4 1/s: {rec:?}");
    assert!(last[0] > 0.02, "axial strain {}", last[0]);
    // The deviator has built up (loose 215-grain sample, grain friction 0.3).
    assert!(last[1] > 1.2 * P0, "top {}", last[1]);
}

#[test]
#[ignore = "slow: a slow shear of the membrane column"]
fn at_low_strain_rate_the_platens_carry_the_same_load() {
    // 0.2 1/s: inertia number ~2e-4, twice the paper's quasi-static cap.
    let (_, rec) = shear(1, 0.2, 30_000);
    let spread = |f: &dyn Fn(&[f64; 5]) -> f64| {
        rec.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    eprintln!(
        "drained at 0.2 1/s to eps_a {:.4}: load cells differ {:?}, grains differ {:?}",
        rec.last().unwrap()[0],
        spread(&|r| (r[3] - r[4]) / (0.5 * (r[3] + r[4]))),
        spread(&|r| (r[1] - r[2]) / (0.5 * (r[1] + r[2])))
    );
    assert!(rec.last().unwrap()[0] > 0.0025);
    for r in &rec {
        let [eps, top, bottom, cell_top, cell_bottom] = *r;
        // Load cells (grains + membrane rings): equal but for the grains' damping and
        // inertia (measured 1.5-8.4 %).
        let cells = (cell_top - cell_bottom).abs() / (0.5 * (cell_top + cell_bottom));
        assert!(
            cells < 0.10,
            "eps {eps}: load cells {cell_top} {cell_bottom}: {cells}"
        );
        // Grains only: the membrane's share on top (measured 7.3-13 %).
        assert!(top > bottom, "eps {eps}: {top} {bottom}");
        let grains = (top - bottom) / (0.5 * (top + bottom));
        assert!(
            grains < 0.16,
            "eps {eps}: top {top} bottom {bottom}: {grains}"
        );
        assert!(
            top > P0,
            "eps {eps}: the deviator must not be negative: {top}"
        );
    }
}

#[test]
fn no_grain_passes_the_coarsest_membrane_at_400_kpa() {
    let prep = prepared();
    let mut world = prep.world.clone();
    let mut b = prep.boundary.clone();
    let r_ring = b.radius();
    let n_circ = b.config().n_circ;
    let edge = 2.0 * PI * r_ring / n_circ as f64;
    assert!(edge >= 5.5e-3, "mesh not coarse: edge {edge}");
    b.set_isotropic_target(400e3).unwrap();
    for _ in 0..8000 {
        // A pass-through is an error of `step`; escapes are checked every step too.
        b.step(&mut world).unwrap();
    }
    let s = b.state();
    assert!(s.volumetric_strain > 0.0);
    let worst = b
        .coupled_membrane()
        .unwrap()
        .contacts()
        .contacts()
        .iter()
        .map(|c| c.overlap / world.particles().radius[c.sphere as usize])
        .fold(0.0, f64::max);
    eprintln!(
        "400 kPa: edge {edge:.4} m, worst overlap / radius {worst:.3e}, eps_v {}",
        s.volumetric_strain
    );
    assert!(worst < 0.05, "worst overlap / radius {worst}");
}

#[test]
fn cell_pressure_follows_the_lateral_target_every_step() {
    let prep = prepared();
    let mut world = prep.world.clone();
    let mut b = prep.boundary.clone();
    for k in 0..50 {
        let target = P0 - 200.0 * k as f64;
        b.set_lateral_control(LateralControl::Stress { target })
            .unwrap();
        b.step(&mut world).unwrap();
        assert_eq!(b.state().lateral_stress, [target, target]);
        assert_eq!(b.membrane().unwrap().pressure(), target);
    }
    assert!(b
        .set_lateral_control(LateralControl::ConstantVolume)
        .is_err());
}

#[test]
#[ignore = "slow: the membrane settling to its static solution"]
fn membrane_alone_under_internal_pressure_expands_as_the_thin_wall_solution() {
    // One grain on the axis touching nothing (a world needs a particle); 4 mm so that its
    // own time-step limit is not the smallest.
    let p = Particles::new(vec![Vec3::new(0.0, 0.0, 0.05)], vec![4e-3], 2650.0).unwrap();
    let mut world = World::new(p, Domain::Open, law(), world_config()).unwrap();
    let (r, h) = (0.035, 0.1);
    let mut cfg = FlexibleMembraneConfig::new(r, 0.0, h, 24);
    let mat = cfg.membrane.material;
    // Near-critical damping of the breathing mode (omega = c / R), as cst-membrane's test.
    cfg.membrane.damping = 2.0 * mat.wave_speed() / r;
    let mut b = FlexibleMembrane::new(&world, cfg).unwrap();
    // Hoop strain ~1e-4 (small-strain regime of the analytic solution).
    let pressure = 1e-4 * mat.young_modulus * mat.thickness / r;
    b.set_lateral_control(LateralControl::Stress { target: -pressure })
        .unwrap();
    assert_eq!(b.state().lateral_stress, [-pressure, -pressure]);
    b.set_axial_control(AxialControl::Fixed).unwrap();
    let period = 2.0 * PI * r / mat.wave_speed();
    let mut t = 0.0;
    while t < 20.0 * period {
        b.step(&mut world).unwrap();
        t += world.time_step();
    }
    // Rings clamped to fixed platens: no axial strain on average, so away from the rings
    // N_theta = p R, N_z = nu p R (linear membrane theory; the clamped-end transition is
    // a layer of length ~ R sqrt(nu (1 - nu^2) p R / (E t)) = 0.006 R here, inside the
    // first element row) and u_r = p R^2 (1 - nu^2) / (E t). cst-membrane's closed-end
    // test has N_z = p R / 2 instead; both are the same thin-wall theory.
    let nu = mat.poisson_ratio;
    let exact = pressure * r * r * (1.0 - nu * nu) / (mat.young_modulus * mat.thickness);
    let m = b.membrane().unwrap();
    let mid: Vec<f64> = m
        .positions()
        .iter()
        .filter(|x| (x.z - 0.5 * h).abs() < h / 6.0)
        .map(|x| x.xy().norm())
        .collect();
    // The mesh is the inscribed 24-gon: measure from its nodes' initial radius r.
    let u_r = mid.iter().sum::<f64>() / mid.len() as f64 - r;
    let err = (u_r - exact).abs() / exact;
    eprintln!(
        "internal pressure {pressure:.2} Pa: mid-height u_r {u_r:.4e} m vs {exact:.4e} m ({:.2} %), {} steps",
        100.0 * err,
        world.step_count()
    );
    // Measured: +1.99 % at 24 elements around, +1.20 % at 48. The excess is the clamped
    // rings: in the first element row (height h ~ 2 pi R / n) the hoop strain is held near
    // 0, so that row stretches axially and the rest must shorten for a zero mean axial
    // strain; N_z drops below nu p R by ~h/H and u_r rises by ~nu^2 (h/H) / (1 - nu^2),
    // first order in h/H (2.9 % and 1.5 % for rows of a full element).
    assert!(
        u_r > exact,
        "the clamped-ring excess has the wrong sign: {u_r} vs {exact}"
    );
    assert!(err < 0.025, "u_r {u_r} vs {exact}: {err}");
    // Volume (Eq. 8) grows and the volumetric strain is negative (dilation).
    assert!(b.state().volumetric_strain < 0.0);
}

#[test]
fn a_membrane_folded_through_itself_stops_the_run_with_its_negative_volume() {
    // One small grain on the axis, touching nothing, so the membrane alone is stepped.
    let p = Particles::new(vec![Vec3::new(0.0, 0.0, 0.05)], vec![1e-3], 2650.0).unwrap();
    let mut world = World::new(p, Domain::Open, law(), world_config()).unwrap();
    let cfg = FlexibleMembraneConfig::new(0.035, 0.0, 0.1, 24);
    let mut b = FlexibleMembrane::new(&world, cfg).unwrap();
    b.set_lateral_control(LateralControl::Stress { target: 1e3 })
        .unwrap();
    b.reset_reference();
    let v0 = b.state().volume;
    let mut intact = world.clone();
    let mut ok = b.clone();
    ok.step(&mut intact).unwrap();
    // Mirroring every node through the x = 0 plane keeps each node finite, the cylinder's
    // shape and every element's strain (a reflection leaves F^T F unchanged), but turns the
    // surface inside out: the same closed surface, enclosing -V.
    let mut json = serde_json::to_value(&b).unwrap();
    let nodes = json["membrane"]["body"]["membrane"]["positions"]
        .as_array_mut()
        .unwrap();
    for x in nodes.iter_mut() {
        x[0] = serde_json::json!(-x[0].as_f64().unwrap());
    }
    let mut folded: FlexibleMembrane<Law> = serde_json::from_value(json).unwrap();
    let folded_volume = folded.state().volume;
    assert!(
        (folded_volume + v0).abs() <= 1e-12 * v0,
        "{folded_volume} vs {v0}"
    );
    match folded.step(&mut world) {
        Err(BoundaryError::MembraneCollapsed {
            volume,
            reference,
            step,
        }) => {
            assert!(volume < -0.99 * v0, "{volume} vs {v0}");
            assert_eq!(reference, v0);
            assert_eq!(step, 1);
        }
        other => panic!("expected MembraneCollapsed, got {other:?}"),
    }
}

/// The empty membrane of `a_membrane_folded_through_itself...` after one step, saved, with
/// the bottom platen's face raised to `face_below(z) ` under node 24 (the first node of the
/// second row, at rest at height z) and node 24's position and velocity changed by `edit`;
/// read back and stepped once more. Returns the boundary and node 24's position and
/// velocity after that step, and the time step.
fn step_with_node_moved(
    face_below: impl Fn(f64, f64) -> f64,
    edit: impl Fn(&mut [f64; 3], &mut [f64; 3], f64),
) -> (FlexibleMembrane<Law>, [f64; 3], [f64; 3], f64) {
    let p = Particles::new(vec![Vec3::new(0.0, 0.0, 0.05)], vec![1e-3], 2650.0).unwrap();
    let mut world = World::new(p, Domain::Open, law(), world_config()).unwrap();
    let mut cfg = FlexibleMembraneConfig::new(0.035, 0.0, 0.1, 24);
    cfg.n_axial = Some(32);
    let mut b = FlexibleMembrane::new(&world, cfg).unwrap();
    b.set_lateral_control(LateralControl::Stress { target: 1e3 })
        .unwrap();
    b.step(&mut world).unwrap();
    assert_eq!(b.membrane_nodes_on_platens(), 0);
    let dt = world.time_step();
    let mut json = serde_json::to_value(&b).unwrap();
    let node = 24;
    let m = &mut json["membrane"]["body"]["membrane"];
    let get =
        |v: &serde_json::Value| -> [f64; 3] { [0, 1, 2].map(|k| v[node][k].as_f64().unwrap()) };
    let (mut x, mut v) = (get(&m["positions"]), get(&m["velocities"]));
    let z_face = face_below(x[2], dt);
    edit(&mut x, &mut v, dt);
    m["positions"][node] = serde_json::json!(x);
    m["velocities"][node] = serde_json::json!(v);
    json["z"][0] = serde_json::json!(z_face);
    let mut b2: FlexibleMembrane<Law> = serde_json::from_value(json).unwrap();
    assert_eq!(b2.platens()[0], z_face);
    b2.step(&mut world).unwrap();
    let mem = b2.membrane().unwrap();
    let (xi, vi) = (mem.positions()[node], mem.velocities()[node]);
    (b2, [xi.x, xi.y, xi.z], [vi.x, vi.y, vi.z], dt)
}

#[test]
fn a_membrane_node_driven_through_a_platen_face_is_put_back_on_it() {
    // The face one step's travel at 1 m/s under the node, which moves down at 2 m/s, just
    // inside the rim: one step takes it through the face.
    let (b, x, v, dt) = step_with_node_moved(
        |z, dt| z - 1.0 * dt,
        |x, v, _| {
            x[0] *= 0.999;
            x[1] *= 0.999;
            *v = [0.0, 0.0, -2.0];
        },
    );
    let face = b.platens()[0];
    assert_eq!(b.membrane_nodes_on_platens(), 1);
    assert_eq!(x[2], face, "on the bottom face");
    assert_eq!(v[2], 0.0, "no velocity into the resting platen");
    // The momentum the node lost went into the bottom platen (compression positive): about
    // m * 2 m/s / dt; the step's element and pressure forces change it by a little.
    let m = b.membrane().unwrap().lumped_masses()[24];
    let expected = m * 2.0 / dt;
    let push = b.ring_forces()[0];
    assert!(
        (push - expected).abs() < 0.01 * expected,
        "{push} vs {expected}"
    );
}

#[test]
fn a_membrane_node_pushed_into_a_platen_from_the_side_is_put_back_on_the_side() {
    // The face 1 mm above the node, which sits just outside the rim moving inwards at 3 m/s:
    // one step takes it into the platen through its side.
    let (b, x, v, dt) = step_with_node_moved(
        |z, _| z + 1e-3,
        |x, v, dt| {
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            let e = [x[0] / r, x[1] / r];
            let r_new = 0.035 + 1.0 * dt;
            x[0] = e[0] * r_new;
            x[1] = e[1] * r_new;
            *v = [-3.0 * e[0], -3.0 * e[1], 0.0];
        },
    );
    // Row-two neighbours, now below the raised face, whose radius rounds to just under the
    // ring's may be counted too.
    assert!(b.membrane_nodes_on_platens() >= 1);
    let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
    let ring = b.radius();
    assert!((r - ring).abs() <= 1e-15 * ring, "{r} vs {ring} (dt {dt})");
    assert!(
        x[2] < b.platens()[0],
        "still below the face, beside the platen"
    );
    let inward = -(v[0] * x[0] + v[1] * x[1]) / r;
    assert!(
        inward.abs() < 1e-12,
        "radial velocity into the platen {inward}"
    );
}

/// Area-weighted mean hoop membrane force `e_theta . N . e_theta` \[N/m\] over the
/// membrane's triangles, compression positive (cst-membrane's convention: tension < 0).
fn mean_hoop_force(b: &FlexibleMembrane<Law>) -> f64 {
    let (mut n, mut a) = (0.0, 0.0);
    for t in b.membrane().unwrap().triangle_resultants() {
        let c = t.centroid;
        let e = Vec3::new(-c.y, c.x, 0.0).normalize();
        n += t.area * e.dot(&(t.membrane_force * e));
        a += t.area;
    }
    n / a
}

#[test]
#[ignore = "slow: 10,000 steps of a stiffened membrane"]
fn the_grains_carry_the_cell_pressure_plus_the_hoop_of_a_stretched_membrane() {
    let prep = prepared();
    let r = prep.boundary.radius();
    // Laboratory latex (E t = 420 N/m), consolidated: the grains carry the cell pressure.
    // The free nodes' share of the area is what makes this exact for a membrane without
    // stiffness: counting the ring rows' area too would put the grains ~3 % low here.
    // Measured +0.98 %.
    let latex = prep.boundary.lateral_stress_on_grains();
    eprintln!(
        "latex: lateral stress on the grains {latex:.1} Pa, mean hoop force {:.2} N/m",
        mean_hoop_force(&prep.boundary)
    );
    assert!(((latex - P0) / P0).abs() < 0.02, "{latex} Pa vs {P0} Pa");
    // A stiff membrane in hoop tension: E t x 200 (the nodal masses too, so the wave speed,
    // the time step and the damping ratio stay), the stress-free reference the present
    // shape shrunk radially by 0.5 %, the grains held fixed while the membrane settles.
    // A cylinder in hoop tension N_theta [N/m] adds N_theta / R to the radial stress
    // (Laplace), so the grains must carry p + N_theta / R. Measured with N_theta the mean
    // hoop force of the triangles and R the rings' radius: the excess is 1.12 x N_theta / R
    // after 10 000 steps (1.11 x after 20 000, still settling).
    let (eps, k) = (0.005, 200.0);
    let mut json = serde_json::to_value(&prep.boundary).unwrap();
    let body = &mut json["membrane"]["body"]["membrane"];
    let mut reference = body["positions"].clone();
    for x in reference.as_array_mut().unwrap() {
        for c in 0..2 {
            x[c] = serde_json::json!(x[c].as_f64().unwrap() * (1.0 - eps));
        }
    }
    body["reference_positions"] = reference;
    let stiffer = |cfg: &mut serde_json::Value| {
        let e = cfg["material"]["young_modulus"].as_f64().unwrap();
        cfg["material"]["young_modulus"] = serde_json::json!(e * k);
        let m = cfg["mass_scale"].as_f64().unwrap();
        cfg["mass_scale"] = serde_json::json!(m * k);
    };
    stiffer(&mut json["membrane"]["body"]["membrane"]["config"]);
    stiffer(&mut json["cfg"]["membrane"]);
    let mut b: FlexibleMembrane<Law> = serde_json::from_value(json).unwrap();
    let mut world = prep.world.clone();
    for i in 0..world.particles().len() {
        world.particles_mut().set_fixed(i, true).unwrap();
    }
    b.set_axial_control(AxialControl::Fixed).unwrap();
    for _ in 0..10_000 {
        b.step(&mut world).unwrap();
    }
    let s = b.state();
    assert_eq!(s.lateral_stress[0], P0, "the cell pressure is unchanged");
    let laplace = -mean_hoop_force(&b) / r;
    let excess = b.lateral_stress_on_grains() - P0;
    eprintln!(
        "stiff: grains {:.1} Pa, excess {excess:.1} Pa, N_theta / R {laplace:.1} Pa ({:.3})",
        b.lateral_stress_on_grains(),
        excess / laplace
    );
    assert!(
        laplace > 0.1 * P0,
        "the membrane is not in tension: {laplace} Pa"
    );
    assert!(
        (excess / laplace - 1.0).abs() < 0.15,
        "excess {excess} Pa vs N_theta / R {laplace} Pa"
    );
}

/// Steps `steps` of a drained compression at `rate` from the prepared sample with the given
/// node mass scaling. Checks on every step that the step taken is within the boundary's
/// limit of that moment and, under `ToGrainStep`, that the combined limit leaves the nodes
/// out and the scaled nodes stay stable at the step taken. Returns the simulated time and
/// the mean of the grains' limit (with their boundary contacts) \[s\].
fn shear_checking_the_step(mode: NodeMassScaling, rate: f64, steps: usize) -> (f64, f64) {
    let prep = prepared();
    let mut world = prep.world.clone();
    let mut b = prep.boundary.clone();
    b.set_node_mass_scaling(mode).unwrap();
    b.set_axial_control(AxialControl::StrainRate {
        rate,
        allow_dynamic: true,
    })
    .unwrap();
    let (mut time, mut grains) = (0.0, 0.0);
    for k in 0..steps {
        let limit = b.stable_time_step(&world);
        let l = b.time_step_limits(&world);
        if mode == NodeMassScaling::ToGrainStep {
            assert_eq!(
                limit,
                l.grains_with_boundary.min(l.membrane_elements),
                "step {k}: {l:?}"
            );
        }
        b.step(&mut world).unwrap();
        let dt = world.time_step();
        assert!(dt <= limit, "step {k}: dt {dt} above the limit {limit}");
        if mode == NodeMassScaling::ToGrainStep {
            // The masses were set for this step's contacts and step.
            let after = b.time_step_limits(&world);
            assert!(
                after.membrane_nodes >= dt * (1.0 - 1e-12),
                "step {k}: scaled nodes' limit {} below the step {dt}",
                after.membrane_nodes
            );
        }
        time += dt;
        grains += l.grains_with_boundary;
    }
    (time, grains / steps as f64)
}

#[test]
fn with_node_mass_scaling_the_coupled_step_is_the_grains_limit() {
    let prep = prepared();
    let l = prep.boundary.time_step_limits(&prep.world);
    eprintln!("limits of the prepared sample: {l:?}");
    // Without scaling the pressed nodes bind: the case the scaling is for.
    assert!(l.membrane_nodes < 0.9 * l.grains_with_boundary, "{l:?}");
    assert!(l.membrane_elements > 2.0 * l.grains_with_boundary, "{l:?}");
    let steps = 3000;
    let (t_fixed, _) = shear_checking_the_step(NodeMassScaling::Fixed, 0.2, steps);
    let (t_scaled, grains) = shear_checking_the_step(NodeMassScaling::ToGrainStep, 0.2, steps);
    let mean_dt = t_scaled / steps as f64;
    eprintln!(
        "mean step: fixed {:.4e} s, scaled {mean_dt:.4e} s, grains' limit {grains:.4e} s",
        t_fixed / steps as f64
    );
    // The scaled run steps at the grains' limit (the limit is re-applied at every
    // neighbour-list rebuild and whenever it falls; between rebuilds it may rise a little
    // above the step kept)...
    assert!(mean_dt >= 0.97 * grains, "{mean_dt} vs {grains}");
    // ...which the fixed masses did not reach.
    assert!(t_scaled > 1.1 * t_fixed, "{t_scaled} vs {t_fixed}");
}

/// Holds the prepared sample under the cell pressure (both platens servoed to it) for
/// `steps` steps with the given node mass scaling. Returns the kinetic energy of grains and
/// membrane every 500 steps, the stored elastic energy at the end \[J\] and the Love–Weber
/// lateral stress \[Pa\] averaged over the snapshots of the second half (the grains
/// rearrange in bursts, and one snapshot can fall in one), and the net radial force on the
/// membrane's free nodes as a fraction of its radial pressure load \[-\] (what inertia and
/// damping carry).
/// Holds the prepared sample at the cell pressure for `steps` steps: kinetic energy
/// every 500 steps \[J\], stored elastic energy \[J\], the Love–Weber lateral stress
/// and the membrane's radial push on the grains per unit area (both \[Pa\], means over
/// the second half), and the share of the pressure the free nodes' inertia and damping
/// carry \[-\].
fn hold(mode: NodeMassScaling, steps: usize) -> (Vec<f64>, f64, f64, f64, f64) {
    let prep = prepared();
    let mut world = prep.world.clone();
    let mut b = prep.boundary.clone();
    b.set_node_mass_scaling(mode).unwrap();
    b.set_axial_control(AxialControl::Stress { target: P0 })
        .unwrap();
    let (mut kinetic, mut lateral, mut pushed) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..steps {
        b.step(&mut world).unwrap();
        if k % 500 == 499 {
            let e = world.energy();
            let m = b.membrane().unwrap().kinetic_energy();
            kinetic.push(e.kinetic_translational + e.kinetic_rotational + m);
            if k >= steps / 2 {
                let sig = specimen_stress(&world, &b).unwrap();
                lateral.push(0.5 * (sig[(0, 0)] + sig[(1, 1)]));
                pushed.push(b.lateral_stress_on_grains());
            }
        }
    }
    let elastic = world.energy().elastic + b.energy().stored_elastic;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (lateral, pushed) = (mean(&lateral), mean(&pushed));
    let (pf, free) = membrane_balance(&b);
    eprintln!(
        "{mode:?}: radial pressure on the membrane {pf:.2} N, net on its free nodes {free:.3} N; on the grains {:.1} Pa",
        b.lateral_stress_on_grains()
    );
    (kinetic, elastic, lateral, pushed, free / pf)
}

#[test]
#[ignore = "slow: 12,000 coupled steps, twice"]
fn a_mass_scaled_membrane_holds_the_cell_pressure_quietly() {
    let steps = 12_000;
    let (ke, elastic, lateral, pushed, carried) = hold(NodeMassScaling::ToGrainStep, steps);
    let (ke_fixed, _, lateral_fixed, pushed_fixed, _) = hold(NodeMassScaling::Fixed, steps);
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let half = ke.len() / 2;
    let (first, second) = (max(&ke[..half]), max(&ke[half..]));
    eprintln!(
        "kinetic energy, scaled: max {first:.3e} J in the first {} steps, {second:.3e} J in the last; fixed masses: {:.3e} J; stored elastic {elastic:.3e} J\nscaled {ke:?}\nfixed {ke_fixed:?}",
        half * 500,
        max(&ke_fixed[half..])
    );
    // Bounded: no growth over the run (both runs see the same rearrangement bursts of
    // the grains, up to ~1e-4 J, then settle), and no noisier than the membrane of fixed
    // masses over as many steps (1.6 times less simulated time for the fixed masses).
    assert!(second <= first, "{second} after {first}");
    assert!(max(&ke) <= 1.5 * max(&ke_fixed), "{ke:?} vs {ke_fixed:?}");
    assert!(max(&ke) < 2e-3 * elastic, "{ke:?} vs {elastic}");
    // The scaled nodes' inertia and damping carry a small part of the pressure (measured
    // 0.20 %, fixed masses 0.12 %)...
    assert!(carried.abs() < 0.005, "{carried}");
    // ...so the membrane pushes the grains with the cell pressure: its radial force on
    // them over its own radial area, within 1 % (mean of the second half: +0.73 %, +0.82 % with fixed
    // masses; the excess is the hoop of the membrane draped over the surface grains)...
    let pushed_rel = (pushed - P0).abs() / P0;
    eprintln!(
        "membrane on the grains: scaled {pushed:.1} Pa ({:.3} % off the cell pressure), fixed {pushed_fixed:.1} Pa",
        100.0 * pushed_rel
    );
    assert!(pushed_rel < 0.01, "pushed {pushed} vs {P0}");
    // ...and the grains carry it (Love–Weber of every contact over the Eq. 8 volume):
    // measured 1.18 % low, 0.85 % low with fixed masses. Eq. 8 counts the membrane's sag
    // into the surface voids as specimen volume, where no grain carries stress, so this
    // measure reads low by that volume share (see the Love–Weber test above).
    let rel = (lateral - P0).abs() / P0;
    eprintln!(
        "Love–Weber lateral: scaled {lateral:.1} Pa ({:.3} % off the cell pressure), fixed {lateral_fixed:.1} Pa",
        100.0 * rel
    );
    assert!(rel < 0.015, "lateral {lateral} vs {P0}");
    assert!(
        (lateral - lateral_fixed).abs() < 0.005 * P0,
        "{lateral} vs {lateral_fixed}"
    );
}

#[test]
fn boundary_contacts_list_each_membrane_contact_once_with_its_force_on_the_membrane() {
    // The membrane's share of `boundary_contacts` is built from the coupled membrane's
    // records: one contact per record (body index n + 2 + triangle), force on the
    // boundary = minus the force on the grain, after a save and load too (a boundary
    // saved by an older version also held them in its own list).
    let prep = prepared();
    let b = &prep.boundary;
    let n = prep.world.particles().len();
    let records = b.coupled_membrane().unwrap().contacts().contacts();
    assert!(records.len() > 50, "{} membrane contacts", records.len());
    let check = |b: &FlexibleMembrane<Law>| {
        let all = b.boundary_contacts();
        let membrane: Vec<_> = all.iter().filter(|c| c.j >= n + 2).collect();
        let platens = all.iter().filter(|c| c.j < n + 2).count();
        assert!(platens > 10, "{platens} platen contacts");
        assert_eq!(membrane.len(), records.len());
        for (c, r) in membrane.iter().zip(records) {
            assert_eq!((c.i, c.j), (r.sphere as usize, n + 2 + r.triangle as usize));
            assert_eq!(c.force, -r.force_on_sphere);
        }
        // The grains' z balance of `platens_balance_...`, read from the contact list.
        let fz: f64 = membrane.iter().map(|c| -c.force.z).sum();
        assert!((fz - membrane_z_force_on_grains(b)).abs() <= 1e-9 * fz.abs());
        all.len()
    };
    let count = check(b);
    let json = serde_json::to_string(b).unwrap();
    let loaded: FlexibleMembrane<Law> = serde_json::from_str(&json).unwrap();
    assert_eq!(check(&loaded), count);
}
