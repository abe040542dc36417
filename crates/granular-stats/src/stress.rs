//! Average stress from contact forces (Love–Weber), with p and q (design §8).
//!
//! # Formula and signs
//! With the [`Contact`] conventions (force `f` exerted by `i` on `j`, branch `l`
//! from the centre of `i` to the centre of `j`), the compression-positive
//! average stress in a volume `V` is
//!
//! ```text
//! sigma_ab = (1/V) * sum_c f_a^c l_b^c        (Pa, compression positive)
//! ```
//!
//! The textbook tension-positive form `sigma_ab = (1/V) sum_p sum_c (x_c - x_p)_b
//! f_a^(c on p)` summed over particles `p` and their contacts reduces, pair by
//! pair, to `-(1/V) sum_c f_a l_b` with our `f` and `l`; the sign flip gives the
//! geomechanics convention. A repulsive contact has `f` along `l`, so an
//! isotropically compressed packing gives `p > 0`.
//!
//! The tensor is returned as computed (index `a` from the force, `b` from the
//! branch); it is symmetric only in static equilibrium, and
//! [`symmetric_part`] gives its symmetric part. Only contacts inside the volume
//! should be summed; a boundary contact can be included with `branch` from the
//! particle centre to the contact point and `force` the force of the particle on
//! the boundary.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Result, StatsError};
use crate::types::{chunked_sum, Axis, Contact};

/// Love–Weber average stress of `contacts` in a volume `volume` (m^3), in Pa,
/// compression positive (see the module docs for the exact formula).
///
/// Deterministic: bitwise the same result for any number of rayon threads.
///
/// # Errors
/// [`StatsError::NonPositive`] for `volume <= 0`, [`StatsError::NonFinite`] for a
/// NaN/infinite volume or contact field, [`StatsError::TooFew`] for no contacts.
///
/// # Example
/// Two spheres of radius 1 mm pressed together along x with 10 N, in 1 cm^3:
/// ```
/// use granular_stats::{love_weber_stress, Contact};
/// use nalgebra::Vector3;
/// let c = Contact::between(0, 1, Vector3::zeros(), Vector3::new(2e-3, 0.0, 0.0),
///                          Vector3::new(10.0, 0.0, 0.0))?;
/// let s = love_weber_stress(&[c], 1e-6)?;
/// assert!((s[(0, 0)] - 10.0 * 2e-3 / 1e-6).abs() < 1e-9);   // 20 kPa, compressive
/// # Ok::<(), granular_stats::StatsError>(())
/// ```
pub fn love_weber_stress(contacts: &[Contact], volume: f64) -> Result<Matrix3<f64>> {
    check_positive("volume", volume)?;
    if contacts.is_empty() {
        return Err(StatsError::TooFew {
            what: "contacts for Love-Weber stress",
            min: 1,
            got: 0,
        });
    }
    let sum = chunked_sum(contacts, Matrix3::zeros(), |chunk| {
        let mut s = Matrix3::zeros();
        for c in chunk {
            s += c.force * c.branch.transpose();
        }
        s
    });
    // A NaN or infinity in any force or branch reaches the sum; only then
    // search for the offending contact, so valid input is read once.
    if let Some(&value) = sum.iter().find(|x| !x.is_finite()) {
        for (index, c) in contacts.iter().enumerate() {
            for (quantity, v) in [("contact force", &c.force), ("contact branch", &c.branch)] {
                if let Some(&value) = v.iter().find(|x| !x.is_finite()) {
                    return Err(StatsError::NonFinite {
                        quantity,
                        index,
                        value,
                    });
                }
            }
        }
        return Err(StatsError::NonFinite {
            quantity: "Love-Weber sum (overflow of finite inputs)",
            index: 0,
            value,
        });
    }
    Ok(sum / volume)
}

/// Symmetric part `(s + s^T)/2` of a stress tensor (same units and sign).
pub fn symmetric_part(s: &Matrix3<f64>) -> Matrix3<f64> {
    (s + s.transpose()) * 0.5
}

/// Mean stress `p = tr(s)/3`, Pa, compression positive when `s` is.
pub fn mean_stress(s: &Matrix3<f64>) -> f64 {
    s.trace() / 3.0
}

/// Deviator stress `q = s_aa - (s_rr1 + s_rr2)/2` for the axial direction `axis`
/// (Pa): the axial normal stress minus the mean of the two lateral normal
/// stresses. Positive in triaxial compression (axial stress larger).
pub fn deviator_stress(s: &Matrix3<f64>, axis: Axis) -> f64 {
    let a = axis.index();
    let [r1, r2] = axis.lateral();
    s[(a, a)] - 0.5 * (s[(r1, r1)] + s[(r2, r2)])
}

/// Summary of a stress tensor in triaxial terms (Pa, compression positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StressInvariants {
    /// Axial normal stress s_a, Pa.
    pub axial: f64,
    /// Mean of the two lateral normal stresses s_r, Pa.
    pub radial: f64,
    /// Mean stress p = tr/3, Pa.
    pub p: f64,
    /// Deviator q = s_a - s_r, Pa.
    pub q: f64,
}

impl StressInvariants {
    /// Extracts s_a, s_r, p and q from `s` with axial direction `axis`.
    pub fn from_tensor(s: &Matrix3<f64>, axis: Axis) -> Self {
        let a = axis.index();
        let [r1, r2] = axis.lateral();
        let axial = s[(a, a)];
        let radial = 0.5 * (s[(r1, r1)] + s[(r2, r2)]);
        Self {
            axial,
            radial,
            p: mean_stress(s),
            q: axial - radial,
        }
    }
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // tolerances only, not results
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    /// Two particles along x and one pair along z, forces hand-picked: the
    /// tensor is computed by hand below.
    #[test]
    fn love_weber_of_hand_computed_configuration() {
        // contact A: branch (2,0,0) mm, force (10, 1, 0) N
        // contact B: branch (0,0,3) mm, force (0, 0, 20) N
        let a = Contact {
            i: 0,
            j: 1,
            normal: Vector3::x(),
            branch: Vector3::new(2e-3, 0.0, 0.0),
            force: Vector3::new(10.0, 1.0, 0.0),
        };
        let b = Contact {
            i: 1,
            j: 2,
            normal: Vector3::z(),
            branch: Vector3::new(0.0, 0.0, 3e-3),
            force: Vector3::new(0.0, 0.0, 20.0),
        };
        let v = 2e-6;
        let s = love_weber_stress(&[a, b], v).unwrap();
        // sigma_xx = 10*2e-3/2e-6 = 1e4; sigma_yx = 1*2e-3/2e-6 = 1e3;
        // sigma_zz = 20*3e-3/2e-6 = 3e4; all others 0.
        let expected = Matrix3::new(1e4, 0.0, 0.0, 1e3, 0.0, 0.0, 0.0, 0.0, 3e4);
        assert_relative_eq!(s, expected, max_relative = 1e-14);
        let inv = StressInvariants::from_tensor(&s, Axis::Z);
        assert_relative_eq!(inv.p, 4e4 / 3.0, max_relative = 1e-14);
        assert_relative_eq!(inv.q, 3e4 - 0.5e4, max_relative = 1e-14);
        assert_relative_eq!(
            deviator_stress(&s, Axis::X),
            1e4 - 1.5e4,
            max_relative = 1e-14
        );
    }

    /// A simple cubic lattice of spheres of radius a, each contact pushed with
    /// force F: the exact continuum stress is F / (2a)^2 in each direction
    /// (one contact per face of area (2a)^2), compression positive.
    #[test]
    fn isotropic_compression_of_cubic_lattice_gives_positive_p_equal_to_f_over_area() {
        let n = 6usize;
        let a = 1e-3;
        let f = 3.0;
        let idx = |x: usize, y: usize, z: usize| (z * n + y) * n + x;
        let mut contacts = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    for (dx, dy, dz) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] {
                        // periodic: every particle has its +x, +y, +z contact
                        let (xn, yn, zn) = ((x + dx) % n, (y + dy) % n, (z + dz) % n);
                        let branch = Vector3::new(dx as f64, dy as f64, dz as f64) * 2.0 * a;
                        let normal = branch.normalize();
                        contacts.push(Contact {
                            i: idx(x, y, z),
                            j: idx(xn, yn, zn),
                            normal,
                            branch,
                            force: normal * f,
                        });
                    }
                }
            }
        }
        let volume = (n as f64 * 2.0 * a).powi(3);
        let s = love_weber_stress(&contacts, volume).unwrap();
        let expected = f / (2.0 * a * 2.0 * a);
        let inv = StressInvariants::from_tensor(&s, Axis::Z);
        assert!(inv.p > 0.0);
        assert_relative_eq!(inv.p, expected, max_relative = 1e-12);
        assert!(inv.q.abs() < 1e-9 * expected);
        assert_relative_eq!(s, Matrix3::identity() * expected, max_relative = 1e-12);
    }

    #[test]
    fn love_weber_bitwise_identical_with_one_or_four_threads() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let contacts: Vec<Contact> = (0..60_000)
            .map(|k| {
                let n = Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)).normalize();
                Contact {
                    i: k,
                    j: k + 1,
                    normal: n,
                    branch: n * rng.gen_range(1e-3..2e-3),
                    force: Vector3::from_fn(|_, _| rng.gen_range(-10.0..10.0)),
                }
            })
            .collect();
        let run = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| love_weber_stress(&contacts, 1e-3).unwrap())
        };
        let (a, b) = (run(1), run(4));
        for (x, y) in a.iter().zip(b.iter()) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        // and a NaN deep inside a large input is located
        let mut bad = contacts.clone();
        bad[41_000].branch.z = f64::NAN;
        assert!(matches!(
            love_weber_stress(&bad, 1e-3),
            Err(StatsError::NonFinite {
                quantity: "contact branch",
                index: 41_000,
                ..
            })
        ));
    }

    #[test]
    fn love_weber_rejects_bad_volume_and_nan_force() {
        let c = Contact {
            i: 0,
            j: 1,
            normal: Vector3::x(),
            branch: Vector3::x(),
            force: Vector3::x(),
        };
        assert!(matches!(
            love_weber_stress(&[c], 0.0),
            Err(StatsError::NonPositive {
                quantity: "volume",
                ..
            })
        ));
        assert!(matches!(
            love_weber_stress(&[], 1.0),
            Err(StatsError::TooFew { .. })
        ));
        let mut bad = c;
        bad.force.y = f64::NAN;
        assert!(matches!(
            love_weber_stress(&[c, bad], 1.0),
            Err(StatsError::NonFinite {
                quantity: "contact force",
                index: 1,
                ..
            })
        ));
    }
}
