//! Coordination number and mechanical coordination number (paper Eq. 14,
//! design §8).
//!
//! - `Z = 2 N_c / N` counts every particle–particle contact passed in and every
//!   particle.
//! - The mechanical coordination number removes *rattlers* iteratively: a
//!   particle is a rattler when it has fewer than
//!   [`RattlerConfig::min_contacts`] (default 2) force-bearing contacts with
//!   non-rattler particles (plus its force-bearing boundary contacts, if given).
//!   Removing a rattler removes its contacts, which can turn a neighbour into a
//!   rattler, so removal repeats until no particle changes. A contact is
//!   force-bearing when `|force| > force_tol` (default 0 N: any non-zero
//!   force). Then `Z_mech = 2 N_c' / N'` over the remaining particles and the
//!   force-bearing contacts between them (boundary contacts keep a particle in
//!   the network but are not counted in `N_c'`).
//!
//! In symbols, with `N_c` the contacts and `N` the particles passed in, and the
//! primed counts after rattler removal:
//!
//! $$ Z = \frac{2 N_c}{N} \tag{14} $$
//!
//! $$ Z_{mech} = \frac{2 N_c^{\prime}}{N^{\prime}} $$
//!
//! Duplicate contacts (the same pair twice) are not detected; pass each contact
//! once.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, Result, StatsError};
use crate::types::Contact;

/// Rattler criterion of the mechanical coordination number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RattlerConfig {
    /// A particle with fewer force-bearing contacts than this is a rattler.
    /// Default 2 (a particle held by one contact cannot be in equilibrium under
    /// a non-zero contact force).
    pub min_contacts: usize,
    /// A contact is force-bearing when `|force| > force_tol`, N. Default 0.
    pub force_tol: f64,
}

impl Default for RattlerConfig {
    fn default() -> Self {
        Self {
            min_contacts: 2,
            force_tol: 0.0,
        }
    }
}

/// Result of [`mechanical_coordination`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MechanicalCoordination {
    /// `Z_mech = 2 N_c' / N'` (dimensionless); 0 when every particle is a
    /// rattler (no load-bearing network).
    pub z_mech: f64,
    /// `rattler[p]` is true when particle `p` was removed.
    pub rattler: Vec<bool>,
    /// Number of rattlers `N - N'`.
    pub n_rattlers: usize,
    /// Number of force-bearing particle–particle contacts before removal.
    pub n_force_bearing: usize,
    /// Number of force-bearing contacts between remaining particles, `N_c'`.
    pub n_network_contacts: usize,
}

fn check_pair(k: usize, c: &Contact, n_particles: usize) -> Result<()> {
    for index in [c.i, c.j] {
        if index >= n_particles {
            return Err(StatsError::ContactIndexOutOfRange {
                contact: k,
                index,
                n_particles,
            });
        }
    }
    if c.i == c.j {
        return Err(StatsError::SelfContact {
            contact: k,
            index: c.i,
        });
    }
    Ok(())
}

/// Coordination number `Z = 2 N_c / N` (Eq. 14) of `n_particles` particles and
/// their particle–particle `contacts` (all of them, loaded or not).
///
/// # Errors
/// [`StatsError::TooFew`] for `n_particles == 0`,
/// [`StatsError::ContactIndexOutOfRange`] / [`StatsError::SelfContact`] for bad
/// indices.
pub fn coordination_number(n_particles: usize, contacts: &[Contact]) -> Result<f64> {
    if n_particles == 0 {
        return Err(StatsError::TooFew {
            what: "particles for the coordination number",
            min: 1,
            got: 0,
        });
    }
    for (k, c) in contacts.iter().enumerate() {
        check_pair(k, c, n_particles)?;
    }
    Ok(2.0 * contacts.len() as f64 / n_particles as f64)
}

/// Mechanical coordination number with iterative rattler removal (see the module
/// docs).
///
/// `boundary_contacts`, when given, holds per particle the number of
/// force-bearing contacts with walls, platens or the membrane (length
/// `n_particles`); they count towards the rattler criterion only.
///
/// # Errors
/// As [`coordination_number`], plus [`StatsError::LengthMismatch`] for a
/// `boundary_contacts` of the wrong length, [`StatsError::NonFinite`] for a NaN
/// `force_tol` or contact field, and [`StatsError::NonPositive`] for a negative
/// `force_tol`.
pub fn mechanical_coordination(
    n_particles: usize,
    contacts: &[Contact],
    boundary_contacts: Option<&[usize]>,
    config: &RattlerConfig,
) -> Result<MechanicalCoordination> {
    if n_particles == 0 {
        return Err(StatsError::TooFew {
            what: "particles for the mechanical coordination number",
            min: 1,
            got: 0,
        });
    }
    check_finite("force_tol", config.force_tol)?;
    if config.force_tol < 0.0 {
        return Err(StatsError::NonPositive {
            quantity: "force_tol (must be >= 0)",
            value: config.force_tol,
        });
    }
    if let Some(b) = boundary_contacts {
        if b.len() != n_particles {
            return Err(StatsError::LengthMismatch {
                what: "boundary_contacts vs n_particles",
                left: b.len(),
                right: n_particles,
            });
        }
    }

    // One pass: validate indices and forces, keep the force-bearing pairs.
    let tol2 = config.force_tol * config.force_tol;
    let mut loaded: Vec<(usize, usize)> = Vec::with_capacity(contacts.len());
    for (k, c) in contacts.iter().enumerate() {
        check_pair(k, c, n_particles)?;
        let f2 = c.force.norm_squared();
        if !f2.is_finite() {
            let value = c
                .force
                .iter()
                .copied()
                .find(|x| !x.is_finite())
                .unwrap_or(f2);
            return Err(StatsError::NonFinite {
                quantity: "contact force",
                index: k,
                value,
            });
        }
        if f2 > tol2 {
            loaded.push((c.i, c.j));
        }
    }

    // Compressed adjacency of the force-bearing network.
    let mut degree = vec![0usize; n_particles];
    for &(i, j) in &loaded {
        degree[i] += 1;
        degree[j] += 1;
    }
    let mut start = vec![0usize; n_particles + 1];
    for p in 0..n_particles {
        start[p + 1] = start[p] + degree[p];
    }
    let mut fill = start.clone();
    let mut neighbours = vec![0usize; start[n_particles]];
    for &(i, j) in &loaded {
        neighbours[fill[i]] = j;
        fill[i] += 1;
        neighbours[fill[j]] = i;
        fill[j] += 1;
    }

    let mut count: Vec<usize> = match boundary_contacts {
        Some(b) => degree.iter().zip(b).map(|(d, b)| d + b).collect(),
        None => degree.clone(),
    };
    let mut rattler = vec![false; n_particles];
    // Peeling with a work stack touches each contact at most twice; the set it
    // ends with does not depend on the removal order (tested against
    // round-by-round peeling).
    let mut stack: Vec<usize> = (0..n_particles)
        .rev()
        .filter(|&p| count[p] < config.min_contacts)
        .collect();
    for &p in &stack {
        rattler[p] = true;
    }
    while let Some(p) = stack.pop() {
        for &q in &neighbours[start[p]..start[p + 1]] {
            if !rattler[q] {
                count[q] -= 1;
                if count[q] < config.min_contacts {
                    rattler[q] = true;
                    stack.push(q);
                }
            }
        }
    }

    let n_rattlers = rattler.iter().filter(|&&r| r).count();
    let n_network_contacts = loaded
        .iter()
        .filter(|&&(i, j)| !rattler[i] && !rattler[j])
        .count();
    let remaining = n_particles - n_rattlers;
    let z_mech = if remaining == 0 {
        0.0
    } else {
        2.0 * n_network_contacts as f64 / remaining as f64
    };
    Ok(MechanicalCoordination {
        z_mech,
        rattler,
        n_rattlers,
        n_force_bearing: loaded.len(),
        n_network_contacts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn contact(i: usize, j: usize, f: f64) -> Contact {
        Contact {
            i,
            j,
            normal: Vector3::x(),
            branch: Vector3::x(),
            force: Vector3::x() * f,
        }
    }

    /// Tetrahedron 0-1-2-3 (each particle 3 contacts), then a chain
    /// 0 - 4 - 5: particle 5 has one contact (rattler); once it is removed,
    /// particle 4 has one contact left and becomes a rattler too.
    #[test]
    fn removing_one_rattler_makes_another() {
        let mut contacts = vec![];
        for (i, j) in [
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 2),
            (1, 3),
            (2, 3),
            (0, 4),
            (4, 5),
        ] {
            contacts.push(contact(i, j, 1.0));
        }
        let z = coordination_number(6, &contacts).unwrap();
        assert_eq!(z, 2.0 * 8.0 / 6.0);
        let m = mechanical_coordination(6, &contacts, None, &RattlerConfig::default()).unwrap();
        assert_eq!(m.rattler, vec![false, false, false, false, true, true]);
        assert_eq!(m.n_rattlers, 2);
        assert_eq!(m.n_network_contacts, 6);
        assert_eq!(m.z_mech, 3.0);
        // One pass of the criterion alone would have kept particle 4.
        let one_pass: Vec<usize> = (0..6)
            .filter(|&p| contacts.iter().filter(|c| c.i == p || c.j == p).count() < 2)
            .collect();
        assert_eq!(one_pass, vec![5]);
    }

    #[test]
    fn boundary_contact_keeps_a_particle_in_the_network() {
        let mut contacts = vec![];
        for (i, j) in [
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 2),
            (1, 3),
            (2, 3),
            (0, 4),
            (4, 5),
        ] {
            contacts.push(contact(i, j, 1.0));
        }
        // particle 5 touches a wall: 5 has 2 contacts, so nothing is a rattler.
        let boundary = [0, 0, 0, 0, 0, 1];
        let m = mechanical_coordination(6, &contacts, Some(&boundary), &RattlerConfig::default())
            .unwrap();
        assert_eq!(m.n_rattlers, 0);
        assert_eq!(m.z_mech, 2.0 * 8.0 / 6.0);
    }

    #[test]
    fn contacts_without_force_are_not_force_bearing() {
        // A triangle 0-1-2 whose 1-2 contact carries no force: with the default
        // criterion the two loaded contacts form a chain, and chains unravel.
        let contacts = [contact(0, 1, 1.0), contact(1, 2, 0.0), contact(0, 2, 1.0)];
        let m = mechanical_coordination(3, &contacts, None, &RattlerConfig::default()).unwrap();
        assert_eq!(m.n_force_bearing, 2);
        // 1 and 2 have one loaded contact each -> rattlers; then 0 has none.
        assert_eq!(m.n_rattlers, 3);
        assert_eq!(m.z_mech, 0.0);
        let cfg = RattlerConfig {
            min_contacts: 1,
            force_tol: 0.0,
        };
        let m = mechanical_coordination(3, &contacts, None, &cfg).unwrap();
        assert_eq!(m.n_rattlers, 0);
        assert_eq!(m.z_mech, 2.0 * 2.0 / 3.0);
        let cfg = RattlerConfig {
            min_contacts: 1,
            force_tol: 1.0,
        };
        let m = mechanical_coordination(3, &contacts, None, &cfg).unwrap();
        assert_eq!(m.n_force_bearing, 0);
        assert_eq!(m.n_rattlers, 3);
    }

    /// Reference: remove all current rattlers simultaneously, round after
    /// round, recounting from scratch (the k-core peeling definition).
    fn rounds_reference(n: usize, contacts: &[Contact], k: usize) -> Vec<bool> {
        let mut removed = vec![false; n];
        loop {
            let mut count = vec![0usize; n];
            for c in contacts.iter().filter(|c| c.force.norm() > 0.0) {
                if !removed[c.i] && !removed[c.j] {
                    count[c.i] += 1;
                    count[c.j] += 1;
                }
            }
            let new: Vec<usize> = (0..n).filter(|&p| !removed[p] && count[p] < k).collect();
            if new.is_empty() {
                return removed;
            }
            for p in new {
                removed[p] = true;
            }
        }
    }

    proptest::proptest! {
        /// On random contact graphs the stack-based removal gives the same set
        /// as round-by-round peeling, and every survivor keeps at least
        /// `min_contacts` loaded contacts with other survivors.
        #[test]
        fn rattler_removal_matches_round_based_peeling(
            n in 2usize..40,
            pairs in proptest::collection::vec((0usize..40, 0usize..40, 0u8..4), 0..120),
            k in 1usize..5,
        ) {
            let contacts: Vec<Contact> = pairs
                .iter()
                .filter(|(i, j, _)| i % n != j % n)
                .map(|&(i, j, f)| contact(i % n, j % n, f as f64))
                .collect();
            let cfg = RattlerConfig { min_contacts: k, force_tol: 0.0 };
            let m = mechanical_coordination(n, &contacts, None, &cfg).unwrap();
            proptest::prop_assert_eq!(&m.rattler, &rounds_reference(n, &contacts, k));
            let mut count = vec![0usize; n];
            for c in contacts.iter().filter(|c| c.force.norm() > 0.0) {
                if !m.rattler[c.i] && !m.rattler[c.j] {
                    count[c.i] += 1;
                    count[c.j] += 1;
                }
            }
            for p in 0..n {
                proptest::prop_assert!(m.rattler[p] || count[p] >= k);
            }
            let kept = n - m.n_rattlers;
            if kept > 0 {
                let z = 2.0 * m.n_network_contacts as f64 / kept as f64;
                proptest::prop_assert_eq!(m.z_mech, z);
                proptest::prop_assert!(m.z_mech >= k as f64);
            }
        }
    }

    #[test]
    fn bad_indices_and_sizes_are_errors() {
        assert!(matches!(
            coordination_number(2, &[contact(0, 2, 1.0)]),
            Err(StatsError::ContactIndexOutOfRange { index: 2, .. })
        ));
        assert!(matches!(
            coordination_number(2, &[contact(1, 1, 1.0)]),
            Err(StatsError::SelfContact { index: 1, .. })
        ));
        assert!(matches!(
            coordination_number(0, &[]),
            Err(StatsError::TooFew { .. })
        ));
        assert!(matches!(
            mechanical_coordination(2, &[], Some(&[0]), &RattlerConfig::default()),
            Err(StatsError::LengthMismatch { .. })
        ));
        let cfg = RattlerConfig {
            min_contacts: 2,
            force_tol: f64::NAN,
        };
        assert!(matches!(
            mechanical_coordination(2, &[], None, &cfg),
            Err(StatsError::NonFinite { .. })
        ));
    }
}
