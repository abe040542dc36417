//! Contact-normal fabric tensor and its axisymmetric anisotropy (paper Eq. 15–16,
//! design §8).
//!
//! `F_ab = (1/N_c) sum_c n_a n_b` over unit contact normals (dimensionless,
//! symmetric, trace 1). The anisotropy follows design §8:
//!
//! ```text
//! A = 3 (F_aa - F_rr) / (F_aa + 2 F_rr),   F_rr = (F_r1r1 + F_r2r2) / 2
//! ```
//!
//! with `a` the caller's axial direction and `r1`, `r2` the lateral ones, using
//! the lab-frame diagonal components. A = 0 for an isotropic fabric, 3 when all
//! normals are axial, -3/2 when all are lateral. In symbols, over the `N_c`
//! contacts `c` with unit normal `n^c`:
//!
//! $$ F_{ab} = \frac{1}{N_c} \sum_{c=1}^{N_c} n_a^c n_b^c \tag{15} $$
//!
//! $$ A = \frac{3 \left( F_{aa} - F_{rr} \right)}{F_{aa} + 2 F_{rr}}, \qquad
//! F_{rr} = \frac{F_{r_1 r_1} + F_{r_2 r_2}}{2} $$
//!
//! Note on the paper: its printed Eq. 16 reads `3 (F11 - F33)/(F11 + 2 F33)`
//! with principal directions 1, 2, 3 = Z, X, Y, so it uses a single lateral
//! component (Y) where the text describes the axisymmetric average, and its
//! second form `3 (F11 - F33)` silently uses `tr F = 1`. For an axisymmetric
//! fabric both agree with the form used here (design §8); for a non-axisymmetric
//! one, the mean of the two lateral components is the symmetric choice.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{check_finite, Result, StatsError};
use crate::types::{chunked_sum, Axis, Contact};

/// Largest accepted deviation of `|n|` from 1 for a contact normal.
pub const UNIT_NORMAL_TOLERANCE: f64 = 1e-6;

const UNIT_LO: f64 = (1.0 - UNIT_NORMAL_TOLERANCE) * (1.0 - UNIT_NORMAL_TOLERANCE);
const UNIT_HI: f64 = (1.0 + UNIT_NORMAL_TOLERANCE) * (1.0 + UNIT_NORMAL_TOLERANCE);

/// True for a NaN or non-unit normal (squared norm compared, no square root).
fn bad_normal(n: &Vector3<f64>) -> bool {
    let n2 = n.norm_squared();
    !(UNIT_LO..=UNIT_HI).contains(&n2)
}

/// The error for the first bad normal of a sequence known to contain one.
fn first_bad_normal(normals: impl Iterator<Item = Vector3<f64>>) -> StatsError {
    for (index, n) in normals.enumerate() {
        if let Some(&value) = n.iter().find(|x| !x.is_finite()) {
            return StatsError::NonFinite {
                quantity: "contact normal",
                index,
                value,
            };
        }
        if bad_normal(&n) {
            return StatsError::NotUnitNormal {
                index,
                norm: n.norm(),
            };
        }
    }
    // Only reached if the caller's flag and this search disagree, which the
    // shared `bad_normal` test rules out.
    StatsError::NotUnitNormal {
        index: usize::MAX,
        norm: f64::NAN,
    }
}

/// Partial sum of the fabric kernel.
#[derive(Clone, Copy)]
struct FabricAcc {
    /// xx, xy, xz, yy, yz, zz: the six independent components.
    sum: [f64; 6],
    count: usize,
    bad: bool,
}

impl FabricAcc {
    const ZERO: FabricAcc = FabricAcc {
        sum: [0.0; 6],
        count: 0,
        bad: false,
    };

    #[inline]
    fn add(&mut self, n: &Vector3<f64>) {
        let (x, y, z) = (n.x, n.y, n.z);
        self.sum[0] += x * x;
        self.sum[1] += x * y;
        self.sum[2] += x * z;
        self.sum[3] += y * y;
        self.sum[4] += y * z;
        self.sum[5] += z * z;
    }

    fn matrix(&self) -> Matrix3<f64> {
        let s = &self.sum;
        Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5])
    }
}

impl std::ops::Add for FabricAcc {
    type Output = FabricAcc;
    fn add(self, o: FabricAcc) -> FabricAcc {
        FabricAcc {
            sum: std::array::from_fn(|k| self.sum[k] + o.sum[k]),
            count: self.count + o.count,
            bad: self.bad || o.bad,
        }
    }
}

/// A fabric tensor with its spectral decomposition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fabric {
    /// `F_ab = (1/N_c) sum n_a n_b`, dimensionless, symmetric, trace 1.
    pub tensor: Matrix3<f64>,
    /// Principal values, sorted in decreasing order (they sum to 1).
    pub principal_values: Vector3<f64>,
    /// Principal directions: column `k` is the unit eigenvector of
    /// `principal_values[k]` (sign arbitrary).
    pub principal_directions: Matrix3<f64>,
    /// Number of contacts (normals) in the average.
    pub n_contacts: usize,
}

impl Fabric {
    /// Builds the fabric from unit contact normals (any orientation sign: `n`
    /// and `-n` give the same tensor).
    ///
    /// Deterministic: bitwise the same result for any number of rayon threads.
    ///
    /// # Errors
    /// [`StatsError::TooFew`] for an empty slice, [`StatsError::NonFinite`] for a
    /// NaN component, [`StatsError::NotUnitNormal`] when `| |n| - 1 | >`
    /// [`UNIT_NORMAL_TOLERANCE`].
    pub fn from_normals(normals: &[Vector3<f64>]) -> Result<Self> {
        if normals.is_empty() {
            return Err(StatsError::TooFew {
                what: "contact normals for the fabric tensor",
                min: 1,
                got: 0,
            });
        }
        // One fused pass (validation flag + sum); the slow search for the
        // offending entry runs only when something is wrong.
        let acc = chunked_sum(normals, FabricAcc::ZERO, |chunk| {
            let mut a = FabricAcc::ZERO;
            for n in chunk {
                a.bad |= bad_normal(n);
                a.add(n);
            }
            a.count = chunk.len();
            a
        });
        if acc.bad {
            return Err(first_bad_normal(normals.iter().copied()));
        }
        Ok(Self::from_sum(acc.matrix(), normals.len()))
    }

    /// Builds the fabric from the normals of `contacts`, keeping only the
    /// contacts with `|force| > force_tol` (N) when `force_tol` is `Some`; with
    /// `None` every contact counts (as in the paper's Eq. 15).
    ///
    /// Deterministic: bitwise the same result for any number of rayon threads.
    ///
    /// # Errors
    /// As [`Self::from_normals`]; [`StatsError::TooFew`] also when the filter
    /// leaves no contact; [`StatsError::NonFinite`] for a NaN tolerance or (with
    /// a filter) a NaN force; [`StatsError::NonPositive`] for a negative
    /// tolerance.
    pub fn from_contacts(contacts: &[Contact], force_tol: Option<f64>) -> Result<Self> {
        let tol2 = match force_tol {
            None => None,
            Some(tol) => {
                check_finite("force_tol", tol)?;
                if tol < 0.0 {
                    return Err(StatsError::NonPositive {
                        quantity: "force_tol (must be >= 0)",
                        value: tol,
                    });
                }
                Some(tol * tol)
            }
        };
        let acc = chunked_sum(contacts, FabricAcc::ZERO, |chunk| {
            let mut a = FabricAcc::ZERO;
            for c in chunk {
                if let Some(t2) = tol2 {
                    let f2 = c.force.norm_squared();
                    a.bad |= !f2.is_finite();
                    if f2 <= t2 {
                        continue;
                    }
                }
                a.bad |= bad_normal(&c.normal);
                a.add(&c.normal);
                a.count += 1;
            }
            a
        });
        if acc.bad {
            if tol2.is_some() {
                for (index, c) in contacts.iter().enumerate() {
                    if let Some(&value) = c.force.iter().find(|x| !x.is_finite()) {
                        return Err(StatsError::NonFinite {
                            quantity: "contact force",
                            index,
                            value,
                        });
                    }
                }
            }
            return Err(first_bad_normal(contacts.iter().map(|c| c.normal)));
        }
        if acc.count == 0 {
            return Err(StatsError::TooFew {
                what: "(force-bearing) contacts for the fabric tensor",
                min: 1,
                got: 0,
            });
        }
        Ok(Self::from_sum(acc.matrix(), acc.count))
    }

    fn from_sum(sum: Matrix3<f64>, n: usize) -> Self {
        let tensor = sum / n as f64;
        let eig = tensor.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let principal_values = Vector3::from_fn(|k, _| eig.eigenvalues[order[k]]);
        let principal_directions = Matrix3::from_fn(|r, k| eig.eigenvectors[(r, order[k])]);
        Self {
            tensor,
            principal_values,
            principal_directions,
            n_contacts: n,
        }
    }

    /// Axisymmetric anisotropy `A = 3 (F_aa - F_rr)/(F_aa + 2 F_rr)` about `axis`
    /// (dimensionless; see the module docs for the note on the paper's form).
    pub fn anisotropy(&self, axis: Axis) -> f64 {
        let a = axis.index();
        let [r1, r2] = axis.lateral();
        let faa = self.tensor[(a, a)];
        let frr = 0.5 * (self.tensor[(r1, r1)] + self.tensor[(r2, r2)]);
        // F_aa + 2 F_rr = tr F = 1 for unit normals, never zero.
        3.0 * (faa - frr) / (faa + 2.0 * frr)
    }

    /// Deviatoric part `F - I/3` (dimensionless).
    pub fn deviator(&self) -> Matrix3<f64> {
        self.tensor - Matrix3::identity() * (self.tensor.trace() / 3.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn uniform_normals(n: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                // Archimedes: z uniform in [-1, 1], azimuth uniform.
                let z: f64 = rng.gen_range(-1.0..1.0);
                let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                let s = (1.0 - z * z).sqrt();
                Vector3::new(s * phi.cos(), s * phi.sin(), z)
            })
            .collect()
    }

    #[test]
    fn all_normals_along_z_give_fzz_one_and_anisotropy_three() {
        let normals: Vec<_> = (0..10)
            .map(|k| {
                if k % 2 == 0 {
                    Vector3::z()
                } else {
                    -Vector3::z()
                }
            })
            .collect();
        let f = Fabric::from_normals(&normals).unwrap();
        assert_eq!(f.tensor[(2, 2)], 1.0);
        assert_eq!(f.anisotropy(Axis::Z), 3.0);
        assert_eq!(f.anisotropy(Axis::X), -1.5);
        assert_relative_eq!(
            f.principal_values,
            Vector3::new(1.0, 0.0, 0.0),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            f.principal_directions.column(0).z.abs(),
            1.0,
            epsilon = 1e-15
        );
    }

    /// For i.i.d. uniform normals the sampling distribution of A is known:
    /// with tr F = 1, A = (9/2) F_zz - 3/2, F_zz = mean(n_z^2), and
    /// Var(n_z^2) = 1/5 - 1/9 = 4/45, so sigma_A = sqrt(1.8 / N). Each draw must
    /// be within 5 sigma of 0, and the mean |A| must follow sigma sqrt(2/pi),
    /// which checks the 1/sqrt(N) shrinkage itself.
    #[test]
    fn uniform_normals_give_anisotropy_within_statistical_bound_shrinking_with_n() {
        let mut worst_ratio: f64 = 0.0;
        for (k, n) in [1_000usize, 10_000, 100_000].into_iter().enumerate() {
            let sigma = (1.8 / n as f64).sqrt();
            let mut mean_abs = 0.0;
            let trials = 20;
            for t in 0..trials {
                let f = Fabric::from_normals(&uniform_normals(n, 1000 * k as u64 + t)).unwrap();
                let a = f.anisotropy(Axis::Z);
                assert!(a.abs() < 5.0 * sigma, "N = {n}: A = {a}, sigma = {sigma}");
                worst_ratio = worst_ratio.max(a.abs() / sigma);
                mean_abs += a.abs() / trials as f64;
            }
            let expected = sigma * (2.0 / std::f64::consts::PI).sqrt();
            assert!(
                (mean_abs / expected - 1.0).abs() < 0.5,
                "N = {n}: mean |A| = {mean_abs}, expected {expected}"
            );
        }
        assert!(worst_ratio > 0.0);
    }

    #[test]
    fn fabric_is_invariant_under_normal_sign_flip_and_has_unit_trace() {
        let normals = uniform_normals(5_000, 7);
        let flipped: Vec<_> = normals
            .iter()
            .enumerate()
            .map(|(k, n)| if k % 3 == 0 { -n } else { *n })
            .collect();
        let a = Fabric::from_normals(&normals).unwrap();
        let b = Fabric::from_normals(&flipped).unwrap();
        assert_eq!(a.tensor, b.tensor);
        assert_relative_eq!(a.tensor.trace(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(a.principal_values.sum(), 1.0, epsilon = 1e-12);
        // eigen-decomposition reproduces the tensor
        let d = Matrix3::from_diagonal(&a.principal_values);
        let r = a.principal_directions;
        assert_relative_eq!(r * d * r.transpose(), a.tensor, epsilon = 1e-14);
    }

    #[test]
    fn fabric_bitwise_identical_with_one_or_four_threads() {
        let normals = uniform_normals(50_000, 3);
        let run = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| Fabric::from_normals(&normals).unwrap())
        };
        let a = run(1);
        let b = run(4);
        for (x, y) in a.tensor.iter().zip(b.tensor.iter()) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }

    #[test]
    fn fabric_rejects_non_unit_normal_and_empty_set() {
        let bad = [Vector3::z(), Vector3::new(0.0, 0.0, 2.0)];
        assert!(matches!(
            Fabric::from_normals(&bad),
            Err(StatsError::NotUnitNormal { index: 1, norm }) if norm == 2.0
        ));
        assert!(matches!(
            Fabric::from_normals(&[]),
            Err(StatsError::TooFew { .. })
        ));
    }

    #[test]
    fn force_filter_drops_contacts_without_force() {
        let c = |n: Vector3<f64>, f: f64| Contact {
            i: 0,
            j: 1,
            normal: n,
            branch: n,
            force: n * f,
        };
        let contacts = [c(Vector3::z(), 1.0), c(Vector3::x(), 0.0)];
        let all = Fabric::from_contacts(&contacts, None).unwrap();
        let loaded = Fabric::from_contacts(&contacts, Some(0.0)).unwrap();
        assert_eq!(all.n_contacts, 2);
        assert_eq!(loaded.n_contacts, 1);
        assert_eq!(loaded.anisotropy(Axis::Z), 3.0);
        assert_relative_eq!(all.anisotropy(Axis::Z), 3.0 * (0.5 - 0.25), epsilon = 1e-15);
        // a NaN force must not be silently filtered out
        let mut bad = contacts;
        bad[1].force.z = f64::NAN;
        assert!(matches!(
            Fabric::from_contacts(&bad, Some(0.0)),
            Err(StatsError::NonFinite {
                quantity: "contact force",
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            Fabric::from_contacts(&contacts, Some(10.0)),
            Err(StatsError::TooFew { .. })
        ));
        assert!(Fabric::from_contacts(&contacts, Some(-1.0)).is_err());
    }
}
