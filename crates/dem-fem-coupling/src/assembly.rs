//! Accumulating the contact loads of all sphere–membrane contacts into nodal
//! forces, in a fixed order (same bits for any number of threads).

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::CouplingError;
use crate::mesh_contacts::MeshContact;
use crate::nodal_forces::nodal_forces_at_barycentric;

/// Load that one contact applies to the membrane at its contact point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLoad {
    /// Force on the triangle, N (the opposite of the force on the sphere).
    pub force: Vector3<f64>,
    /// Moment on the triangle about the contact point, N·m (zero for the
    /// paper's membrane contact: no rolling resistance, no twist).
    pub moment: Vector3<f64>,
}

/// Adds to `node_forces` (N, one per mesh node) the nodal forces equivalent to
/// each contact's load (paper Section 2.2, see [`crate::nodal_forces`]), on the
/// contact's owner triangle at its barycentric coordinates.
///
/// The per-contact forces are computed in parallel and added sequentially in
/// the order of `contacts`, so the result is bitwise independent of the thread
/// count. Pass the contacts in a fixed order (e.g. as returned by
/// [`crate::mesh_contacts::mesh_contacts_all`]).
///
/// # Errors
/// [`CouplingError::LengthMismatch`] if `loads` and `contacts` differ in length
/// or `node_forces` has not one entry per node;
/// [`CouplingError::TriangleIndexOutOfRange`], [`CouplingError::NodeIndexOutOfRange`],
/// and the errors of [`nodal_forces_at_barycentric`]. On error `node_forces` is
/// left unchanged.
pub fn accumulate_nodal_forces(
    nodes: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    contacts: &[MeshContact],
    loads: &[ContactLoad],
    node_forces: &mut [Vector3<f64>],
) -> Result<(), CouplingError> {
    if loads.len() != contacts.len() {
        return Err(CouplingError::LengthMismatch {
            what: "contact loads",
            expected: contacts.len(),
            got: loads.len(),
        });
    }
    if node_forces.len() != nodes.len() {
        return Err(CouplingError::LengthMismatch {
            what: "node forces",
            expected: nodes.len(),
            got: node_forces.len(),
        });
    }
    let per_contact: Vec<([u32; 3], [Vector3<f64>; 3])> = contacts
        .par_iter()
        .zip(loads.par_iter())
        .map(|(c, l)| {
            let ids = *triangles.get(c.triangle as usize).ok_or(
                CouplingError::TriangleIndexOutOfRange {
                    triangle: c.triangle,
                    triangle_count: triangles.len(),
                },
            )?;
            let mut x = [Vector3::zeros(); 3];
            for k in 0..3 {
                x[k] = *nodes
                    .get(ids[k] as usize)
                    .ok_or(CouplingError::NodeIndexOutOfRange {
                        triangle: c.triangle as usize,
                        node: ids[k],
                        node_count: nodes.len(),
                    })?;
            }
            let p = nodal_forces_at_barycentric(&x, &c.contact.barycentric, &l.force, &l.moment)?;
            Ok((ids, p.forces))
        })
        .collect::<Result<_, CouplingError>>()?;
    for (ids, p) in per_contact {
        for k in 0..3 {
            node_forces[ids[k] as usize] += p[k];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::broad_phase::{BroadPhaseConfig, GridBroadPhase};
    use crate::mesh_contacts::{mesh_contacts_all, PatchConfig};

    #[test]
    fn total_nodal_force_and_moment_equal_the_contact_loads_on_a_wavy_sheet() {
        let n = 20u32;
        let mut nodes = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
                nodes.push(Vector3::new(
                    x,
                    y,
                    0.004 * (30.0 * x).sin() * (20.0 * y).cos(),
                ));
            }
        }
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                tris.push([a, a + 1, a + n + 2]);
                tris.push([a, a + n + 2, a + n + 1]);
            }
        }
        let centres: Vec<Vector3<f64>> = (0..300)
            .map(|k| {
                let k = k as f64;
                Vector3::new((k * 0.618).fract() * 0.2, (k * 0.414).fract() * 0.2, 0.004)
            })
            .collect();
        let radii = vec![0.005; centres.len()];
        let mut bp = GridBroadPhase::new(BroadPhaseConfig::default()).unwrap();
        bp.update(&centres, &radii, &nodes, &tris).unwrap();
        let found = mesh_contacts_all(
            &centres,
            &radii,
            &nodes,
            &tris,
            &bp,
            &PatchConfig::default(),
        )
        .unwrap();
        assert!(found.len() > 100);
        let contacts: Vec<MeshContact> = found.iter().map(|(_, c)| *c).collect();
        // A normal load plus some friction and a moment, varying per contact.
        let loads: Vec<ContactLoad> = contacts
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let t = c.contact.normal.cross(&Vector3::x()).normalize();
                ContactLoad {
                    force: -c.contact.normal * (1.0 + k as f64) + t * 0.3,
                    moment: Vector3::new(0.001, -0.002, 0.0005 * k as f64),
                }
            })
            .collect();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut f = vec![Vector3::zeros(); nodes.len()];
                    accumulate_nodal_forces(&nodes, &tris, &contacts, &loads, &mut f).unwrap();
                    f
                })
        };
        let f1 = run(1);
        let f2 = run(2);
        assert!(f1
            .iter()
            .zip(&f2)
            .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits)));
        let total: Vector3<f64> = f1.iter().sum();
        let want: Vector3<f64> = loads.iter().map(|l| l.force).sum();
        assert!(
            (total - want).norm() <= 1e-12 * want.norm(),
            "{total} vs {want}"
        );
        let moment: Vector3<f64> = f1.iter().zip(&nodes).map(|(f, x)| x.cross(f)).sum();
        let want_m: Vector3<f64> = contacts
            .iter()
            .zip(&loads)
            .map(|(c, l)| c.contact.point.cross(&l.force) + l.moment)
            .sum();
        assert!((moment - want_m).norm() <= 1e-12 * (want.norm() * 0.3 + want_m.norm()));
    }

    #[test]
    fn mismatched_lengths_are_errors_and_leave_forces_unchanged() {
        let nodes = vec![Vector3::zeros(), Vector3::x(), Vector3::y()];
        let tris = vec![[0, 1, 2]];
        let mut f = vec![Vector3::zeros(); 2];
        assert!(matches!(
            accumulate_nodal_forces(&nodes, &tris, &[], &[], &mut f),
            Err(CouplingError::LengthMismatch {
                what: "node forces",
                ..
            })
        ));
        assert_eq!(f, vec![Vector3::zeros(); 2]);
    }
}
