//! A `Membrane` serialised with serde (JSON) and read back continues bitwise.

use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneCheckpoint, MembraneConfig};
use nalgebra::Vector3;

/// A damped, capped tube of 16 x 6 elements under internal pressure, stepped 60 times, its
/// reference reset to the inflated shape (the new reference is not the mesh's), then one ring
/// driven axially and the other clamped, and the pressure raised: every kind of state a
/// checkpoint must carry is away from its initial value.
fn loaded_tube() -> (Membrane, f64) {
    let tube = cylinder(&CylinderSpec {
        radius: 0.05,
        height: 0.1,
        z0: 0.0,
        n_circ: 16,
        n_axial: 6,
    })
    .unwrap();
    let config = MembraneConfig {
        damping: 150.0,
        mass_scale: 3.0,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(tube.mesh, config).unwrap();
    m.set_pressure_caps(vec![tube.bottom_ring.clone(), tube.top_ring.clone()])
        .unwrap();
    m.set_pressure(-200.0).unwrap();
    let dt = 0.8 * m.critical_time_step().dt;
    for _ in 0..60 {
        m.step(dt, &[]).unwrap();
    }
    m.reset_reference().unwrap();
    m.prescribe_velocity(&tube.top_ring, Vector3::new(0.0, 0.0, 2e-3))
        .unwrap();
    m.prescribe_velocity(&tube.bottom_ring, Vector3::zeros())
        .unwrap();
    m.set_pressure(-350.0).unwrap();
    for _ in 0..20 {
        m.step(dt, &[]).unwrap();
    }
    (m, dt)
}

/// Point loads that change with the step (a stand-in for grain contact forces) [N].
fn loads(m: &Membrane, k: usize) -> Vec<Vector3<f64>> {
    (0..m.n_nodes())
        .map(|i| {
            let s = ((i * 7 + k * 3) % 11) as f64 - 5.0;
            Vector3::new(1e-4 * s, -2e-4 * s, 5e-5)
        })
        .collect()
}

fn bits(v: &[Vector3<f64>]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

#[test]
fn a_membrane_round_trips_through_json_and_continues_bitwise() {
    let (mut a, dt) = loaded_tube();
    let json = serde_json::to_string(&a).unwrap();
    let mut b: Membrane = serde_json::from_str(&json).unwrap();

    // Before any further step the restored membrane reports what the saved one does,
    // including the last step's nodal forces and everything derived from the reference.
    assert_eq!(bits(a.positions()), bits(b.positions()));
    assert_eq!(bits(a.velocities()), bits(b.velocities()));
    assert_eq!(bits(a.reference_positions()), bits(b.reference_positions()));
    assert_eq!(bits(a.nodal_forces()), bits(b.nodal_forces()));
    assert!(a.nodal_forces().iter().any(|f| f.norm() > 0.0));
    assert_eq!(a.lumped_masses(), b.lumped_masses());
    assert_eq!(a.time(), b.time());
    assert_eq!(a.pressure().to_bits(), b.pressure().to_bits());
    assert_eq!(a.critical_time_step(), b.critical_time_step());
    assert_eq!(a.strain_energy().to_bits(), b.strain_energy().to_bits());
    assert!(a.strain_energy() > 0.0);
    for i in 0..a.n_nodes() {
        assert_eq!(a.is_prescribed(i), b.is_prescribed(i), "node {i}");
    }

    for k in 0..200 {
        let f = loads(&a, k);
        let ra = a.step(dt, &f).unwrap();
        let rb = b.step(dt, &f).unwrap();
        assert_eq!(ra, rb, "step {k}");
    }
    assert_eq!(bits(a.positions()), bits(b.positions()));
    assert_eq!(bits(a.velocities()), bits(b.velocities()));
    assert_eq!(bits(a.nodal_forces()), bits(b.nodal_forces()));
    assert_eq!(a.kinetic_energy().to_bits(), b.kinetic_energy().to_bits());
    assert_eq!(a.checkpoint(), b.checkpoint());
    // The run did move on (the driven ring and the loads changed the shape).
    let (moved, _) = loaded_tube();
    assert_ne!(bits(a.positions()), bits(moved.positions()));
}

#[test]
fn a_membrane_and_its_checkpoint_share_one_serde_format() {
    let (a, _) = loaded_tube();
    let from_membrane = serde_json::to_string(&a).unwrap();
    let from_checkpoint = serde_json::to_string(&a.checkpoint()).unwrap();
    assert_eq!(from_membrane, from_checkpoint);
    // A checkpoint written before `nodal_forces` was saved still loads (forces zero).
    let mut old: serde_json::Value = serde_json::from_str(&from_checkpoint).unwrap();
    old.as_object_mut().unwrap().remove("nodal_forces");
    let b: Membrane = serde_json::from_value(old).unwrap();
    assert_eq!(bits(a.positions()), bits(b.positions()));
    assert!(b.nodal_forces().iter().all(|f| *f == Vector3::zeros()));
}

#[test]
fn a_corrupt_membrane_file_is_an_error_naming_the_problem() {
    let (a, _) = loaded_tube();
    let mut ck: MembraneCheckpoint = a.checkpoint();
    ck.velocities.pop();
    let text = serde_json::to_string(&ck).unwrap();
    let e = serde_json::from_str::<Membrane>(&text).unwrap_err();
    assert!(e.to_string().contains("velocities"), "{e}");

    let mut ck = a.checkpoint();
    ck.triangles[3][1] = 10_000;
    let text = serde_json::to_string(&ck).unwrap();
    let e = serde_json::from_str::<Membrane>(&text).unwrap_err();
    assert!(e.to_string().contains("10000"), "{e}");
}
