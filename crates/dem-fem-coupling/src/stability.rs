//! Time-step limit that the sphere–membrane contact springs impose (design §3:
//! "per membrane element from its wave speed and size and from the contact
//! springs on its nodes").
//!
//! A contact of stiffness k (N/m; pass the larger of the normal and shear
//! stiffness) joins a sphere to the membrane point Σ λ_j **x**_j. Its stiffness
//! matrix over (sphere, node 1, node 2, node 3) is k [1, −λᵀ; −λ, λλᵀ] (times the
//! 3×3 contact block, whose norm is k). Gershgorin's theorem on M⁻¹K bounds the
//! highest eigenfrequency by ω² ≤ max over bodies of (row sum of |K|) / mass, and
//! the row sums are 2k for the sphere and 2kλ_i for node i (because Σ λ_j = 1).
//! So each membrane contact adds 2kλ_i to its nodes and 2k to its sphere — twice
//! what the same spring against a fixed wall would, since both ends move.
//!
//! [`contact_row_stiffness`] sums these per sphere and per node;
//! [`contact_time_step`] turns them into min √(m/k_row), the DEM convention of
//! dem-core (design §3: √(m/k_sum) per body), which is half the central
//! difference bound 2/ω_max. The binding combines it with the membrane
//! elements' own wave-speed limit (cst-membrane) and dem-core's grain–grain
//! limit by taking the minimum, or more strictly by adding row stiffnesses of
//! the same node before dividing; membrane mass scaling enters through the node
//! masses passed here.

use serde::{Deserialize, Serialize};

use crate::error::CouplingError;
use crate::mesh_contacts::MeshContact;

/// Gershgorin row sums of the contact stiffness, N/m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowStiffness {
    /// Per sphere: Σ 2k over its membrane contacts.
    pub spheres: Vec<f64>,
    /// Per mesh node: Σ 2kλ_i over the contacts on triangles containing it.
    pub nodes: Vec<f64>,
}

/// Row-sum contact stiffness per sphere and per node (module docs), for
/// `contacts` as returned by [`crate::mesh_contacts::mesh_contacts_all`] and
/// `stiffness[c]` (N/m, ≥ 0) the spring stiffness of contact `c`. Accumulated
/// sequentially in contact order.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] if `stiffness` and `contacts` differ in
/// length or a contact names a sphere ≥ `sphere_count`;
/// [`CouplingError::InvalidConfig`] for a negative or non-finite stiffness;
/// [`CouplingError::TriangleIndexOutOfRange`] and
/// [`CouplingError::NodeIndexOutOfRange`] for a triangle past `triangles` or a
/// node ≥ `node_count`.
pub fn contact_row_stiffness(
    sphere_count: usize,
    node_count: usize,
    triangles: &[[u32; 3]],
    contacts: &[(u32, MeshContact)],
    stiffness: &[f64],
) -> Result<RowStiffness, CouplingError> {
    if stiffness.len() != contacts.len() {
        return Err(CouplingError::LengthMismatch {
            what: "contact stiffnesses",
            expected: contacts.len(),
            got: stiffness.len(),
        });
    }
    let mut out = RowStiffness {
        spheres: vec![0.0; sphere_count],
        nodes: vec![0.0; node_count],
    };
    for ((sphere, c), &k) in contacts.iter().zip(stiffness) {
        if !(k.is_finite() && k >= 0.0) {
            return Err(CouplingError::InvalidConfig {
                name: "contact stiffness",
                value: k,
                reason: "must be finite and >= 0 N/m",
            });
        }
        let ids =
            *triangles
                .get(c.triangle as usize)
                .ok_or(CouplingError::TriangleIndexOutOfRange {
                    triangle: c.triangle,
                    triangle_count: triangles.len(),
                })?;
        let s = out
            .spheres
            .get_mut(*sphere as usize)
            .ok_or(CouplingError::LengthMismatch {
                what: "sphere count (a contact names a sphere past it)",
                expected: *sphere as usize + 1,
                got: sphere_count,
            })?;
        *s += 2.0 * k;
        for i in 0..3 {
            let n =
                out.nodes
                    .get_mut(ids[i] as usize)
                    .ok_or(CouplingError::NodeIndexOutOfRange {
                        triangle: c.triangle as usize,
                        node: ids[i],
                        node_count,
                    })?;
            *n += 2.0 * k * c.contact.barycentric[i];
        }
    }
    Ok(out)
}

/// min over bodies of √(m_i / k_i), s, for masses `masses` (kg, > 0) and row
/// stiffnesses `row_stiffness` (N/m, ≥ 0, e.g. one field of [`RowStiffness`]);
/// `f64::INFINITY` when no body is loaded. Apply the time-step safety factor on
/// top.
///
/// # Errors
/// [`CouplingError::LengthMismatch`]; [`CouplingError::InvalidConfig`] for a
/// mass that is not finite and > 0 or a stiffness that is negative or not finite.
pub fn contact_time_step(masses: &[f64], row_stiffness: &[f64]) -> Result<f64, CouplingError> {
    if masses.len() != row_stiffness.len() {
        return Err(CouplingError::LengthMismatch {
            what: "row stiffnesses",
            expected: masses.len(),
            got: row_stiffness.len(),
        });
    }
    let mut dt = f64::INFINITY;
    for (&m, &k) in masses.iter().zip(row_stiffness) {
        if !(m.is_finite() && m > 0.0) {
            return Err(CouplingError::InvalidConfig {
                name: "mass",
                value: m,
                reason: "must be finite and > 0 kg",
            });
        }
        if !(k.is_finite() && k >= 0.0) {
            return Err(CouplingError::InvalidConfig {
                name: "row stiffness",
                value: k,
                reason: "must be finite and >= 0 N/m",
            });
        }
        if k > 0.0 {
            dt = dt.min((m / k).sqrt());
        }
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh_contacts::FeatureKey;
    use crate::sphere_triangle::{Feature, SphereTriangleContact};
    use crate::strategies::barycentric;
    use nalgebra::{DMatrix, Vector3};
    use proptest::prelude::*;

    fn contact(triangle: u32, l: [f64; 3]) -> MeshContact {
        MeshContact {
            key: FeatureKey::Face(triangle),
            triangle,
            contact: SphereTriangleContact {
                point: Vector3::zeros(),
                normal: Vector3::z(),
                overlap: 1e-4,
                distance: 1e-3,
                feature: Feature::Face,
                barycentric: l,
            },
        }
    }

    proptest! {
        /// Two triangles sharing an edge, up to three spheres on them: the
        /// Gershgorin step never exceeds the exact central-difference limit
        /// 2/ω_max of the spring–mass system (1-D, along the normal).
        #[test]
        fn bound_is_below_the_exact_central_difference_limit(
            ls in proptest::collection::vec((barycentric(), 0u32..2, 0usize..3, 1e3..1e6f64), 1..5),
            masses in proptest::collection::vec(1e-4..1e-1f64, 7),
        ) {
            let tris = [[0u32, 1, 2], [1, 3, 2]];
            let (ns, nn) = (3usize, 4usize);
            let contacts: Vec<(u32, MeshContact)> =
                ls.iter().map(|(l, t, s, _)| (*s as u32, contact(*t, *l))).collect();
            let ks: Vec<f64> = ls.iter().map(|x| x.3).collect();
            let rows = contact_row_stiffness(ns, nn, &tris, &contacts, &ks).unwrap();
            // Exact K over (spheres..., nodes...).
            let n = ns + nn;
            let mut k = DMatrix::<f64>::zeros(n, n);
            for ((s, c), &kc) in contacts.iter().zip(&ks) {
                let ids = tris[c.triangle as usize];
                let mut b = vec![0.0; n];
                b[*s as usize] = 1.0;
                for i in 0..3 {
                    b[ns + ids[i] as usize] -= c.contact.barycentric[i];
                }
                for p in 0..n {
                    for q in 0..n {
                        k[(p, q)] += kc * b[p] * b[q];
                    }
                }
            }
            let m = &masses[..n];
            let scaled = DMatrix::from_fn(n, n, |p, q| k[(p, q)] / (m[p] * m[q]).sqrt());
            let omega_max = scaled.symmetric_eigenvalues().max().max(0.0).sqrt();
            let dt_s = contact_time_step(&m[..ns], &rows.spheres).unwrap();
            let dt_n = contact_time_step(&m[ns..], &rows.nodes).unwrap();
            let dt = dt_s.min(dt_n);
            prop_assert!(2.0 * dt <= 2.0 / omega_max * (1.0 + 1e-9),
                "bound {} above exact {}", 2.0 * dt, 2.0 / omega_max);
        }
    }

    #[test]
    fn vertex_contact_with_a_heavy_sphere_is_twice_the_wall_stiffness() {
        let tris = [[0u32, 1, 2]];
        let c = vec![(0u32, contact(0, [0.0, 1.0, 0.0]))];
        let rows = contact_row_stiffness(1, 3, &tris, &c, &[1e5]).unwrap();
        assert_eq!(rows.nodes, vec![0.0, 2e5, 0.0]);
        assert_eq!(rows.spheres, vec![2e5]);
        let dt = contact_time_step(&[2e-3, 2e-3, 2e-3], &rows.nodes).unwrap();
        assert!((dt - (2e-3f64 / 2e5).sqrt()).abs() < 1e-18);
        assert_eq!(contact_time_step(&[1.0], &[0.0]).unwrap(), f64::INFINITY);
    }

    #[test]
    fn bad_inputs_return_named_errors() {
        let tris = [[0u32, 1, 2]];
        let c = vec![(0u32, contact(0, [0.2, 0.3, 0.5]))];
        assert!(matches!(
            contact_row_stiffness(1, 3, &tris, &c, &[-1.0]),
            Err(CouplingError::InvalidConfig { .. })
        ));
        assert!(matches!(
            contact_row_stiffness(1, 2, &tris, &c, &[1.0]),
            Err(CouplingError::NodeIndexOutOfRange { node: 2, .. })
        ));
        assert!(matches!(
            contact_row_stiffness(0, 3, &tris, &c, &[1.0]),
            Err(CouplingError::LengthMismatch { .. })
        ));
        assert!(matches!(
            contact_time_step(&[0.0], &[1.0]),
            Err(CouplingError::InvalidConfig { name: "mass", .. })
        ));
    }
}
