//! The coupled scene of the `coupled_step` bench, shared with the
//! `coupled_digest` example (which checks that an optimisation leaves its
//! results bitwise unchanged).
//!
//! 7,500 grains of radius 1 mm on a cubic lattice of spacing 1.98 mm (every
//! neighbour pair overlaps: ~6 contacts per grain) inside a CST cylinder of
//! radius 21 mm and height 48 mm with 84 x 31 quads (5,208 triangles); the outer
//! shell of grains is moved onto the membrane (0.05 mm overlap with the facets).

use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneConfig};
use dem_core::{Domain, Particles, RollingResistanceLinear, World, WorldConfig};
use dem_fem_coupling::binding::{CoupledMembrane, CouplingConfig};
use nalgebra::Vector3;

const R: f64 = 0.021;
const H: f64 = 0.048;
const S: f64 = 1.98e-3;
const RG: f64 = 1e-3;

/// The grains (not stepped yet) and the membrane joined to them, with the
/// default coupling configuration.
pub fn scene() -> (
    World<RollingResistanceLinear>,
    CoupledMembrane<RollingResistanceLinear>,
) {
    let mut x = Vec::new();
    let n = (2.0 * R / S) as i64 + 1;
    'outer: for k in 0..((H / S) as i64) {
        for j in -n..=n {
            for i in -n..=n {
                let p = Vector3::new(i as f64 * S, j as f64 * S, RG + k as f64 * S);
                let rho = p.xy().norm();
                if rho + RG <= R && p.z + RG <= H {
                    // The outer shell is pushed out onto the membrane: 0.05 mm overlap
                    // with the facets (inscribed polygon).
                    let q = if rho + RG > R - S {
                        let r_new = R * (std::f64::consts::PI / 84.0).cos() - RG + 5e-5;
                        Vector3::new(p.x * r_new / rho, p.y * r_new / rho, p.z)
                    } else {
                        p
                    };
                    x.push(q);
                    if x.len() == 7_500 {
                        break 'outer;
                    }
                }
            }
        }
    }
    assert_eq!(x.len(), 7_500, "lattice too small");
    let radii = vec![RG; x.len()];
    let law = RollingResistanceLinear {
        mu: 0.5,
        mu_r: 0.0,
        ..Default::default()
    };
    let p = Particles::new(x, radii, 2650.0).unwrap();
    let world = World::new(p, Domain::Open, law, WorldConfig::default()).unwrap();
    let tube = cylinder(&CylinderSpec {
        radius: R,
        height: H,
        z0: 0.0,
        n_circ: 84,
        n_axial: 31,
    })
    .unwrap();
    let cfg = MembraneConfig {
        mass_scale: 1e4,
        damping: 1e3,
        ..Default::default()
    };
    let mut m = Membrane::new(tube.mesh, cfg).unwrap();
    m.prescribe_velocity(&tube.bottom_ring, Vector3::zeros())
        .unwrap();
    m.prescribe_velocity(&tube.top_ring, Vector3::zeros())
        .unwrap();
    m.set_pressure(100e3).unwrap();
    let body = CoupledMembrane::new(m, law, CouplingConfig::default()).unwrap();
    (world, body)
}

/// The step every user of the scene takes \[s\]: half the smaller of the membrane's
/// element limit and the grains' step (the bench and the examples must agree, or the
/// digests and instruction counts would not describe the benched step).
pub fn scene_time_step(
    world: &World<RollingResistanceLinear>,
    body: &CoupledMembrane<RollingResistanceLinear>,
) -> f64 {
    0.5 * body
        .membrane()
        .critical_time_step()
        .dt
        .min(world.time_step())
}
