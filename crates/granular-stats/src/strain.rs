//! Best-fit velocity gradient of a particle set and its time integral, the strain
//! matrix (paper Section 2.3, Eq. 9–11; design §6).
//!
//! # Method
//! Positions and velocities are taken relative to their means (Eq. 9),
//! `x~ = x - x_mean`, `v~ = v - v_mean`. The velocity gradient `L`
//! (`v~_a ≈ L_ab x~_b`, Eq. 10, in s^-1) minimising `sum |v~ - L x~|^2` solves the
//! normal equations (Eq. 11)
//!
//! ```text
//! M L^T = B,   M = sum x~ x~^T (m^2),   B = sum x~ v~^T (m^2/s)
//! ```
//!
//! i.e. one symmetric 3x3 matrix `M`, factorised once (Cholesky), and three
//! right-hand sides (the columns of `B`, one per velocity component). Eq. 11 as
//! printed in the paper has a stray fourth column and a repeated index; the
//! system above is the one its text derives. In symbols, over the `N_p`
//! particles `p`:
//!
//! $$ \tilde x^{(p)} = x^{(p)} - \bar x, \qquad \tilde v^{(p)} = v^{(p)} - \bar v \tag{9} $$
//!
//! $$ L = \arg\min_{L} \sum_{p=1}^{N_p} \left\lvert \tilde v^{(p)} - L \tilde x^{(p)} \right\rvert^2
//! \quad \Longleftrightarrow \quad
//! \sum_{b} \left( \sum_{p} \tilde x_a^{(p)} \tilde x_b^{(p)} \right) L_{cb} =
//! \sum_{p} \tilde v_c^{(p)} \tilde x_a^{(p)} \tag{11} $$
//!
//! for every pair of components `a`, `c`. [`StrainAccumulator`] adds up the symmetric
//! part of the fits `L_k` over the intervals `Delta t_k` it is given (compression
//! positive), and the trace of that strain matrix is the volumetric strain:
//!
//! $$ \varepsilon = -\sum_k \frac{L_k + L_k^{T}}{2} \Delta t_k, \qquad
//! \varepsilon_v = \operatorname{tr} \varepsilon $$
//!
//! The paper calls the fitted matrix the strain-rate tensor; strictly it is the
//! velocity gradient, whose symmetric part `D = (L + L^T)/2` is the rate of
//! deformation and whose antisymmetric part is the spin. Public strain rates and
//! strains of this crate are **compression positive** (design §1):
//! `strain_rate = -D`, `strain = -∫ D dt`, so a shortening sample has a positive
//! axial strain and a contracting one a positive volumetric strain.
//!
//! # Degenerate sets
//! `M` is singular when the particles lie on a plane or a line. The fit computes
//! the eigenvalues of `M` and returns [`StatsError::DegenerateParticleSet`] when
//! `lambda_min / lambda_max < min_eigen_ratio` (default `1e-10`, i.e. a condition
//! number above 1e10, where the solve would lose more than ten of the sixteen
//! digits). The ratio is scale-free; a slab counts as flat when its thickness is
//! below about `sqrt(min_eigen_ratio) = 1e-5` of its width.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_positive, check_vectors, Result, StatsError};
use crate::types::{chunked_sum, chunked_sum2, Axis};

/// Options of the best-fit velocity gradient.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StrainFitConfig {
    /// Smallest accepted ratio lambda_min / lambda_max of the position scatter
    /// matrix `sum x~ x~^T` (dimensionless). Below it the set is reported as
    /// degenerate (coplanar or collinear). Default `1e-10`.
    pub min_eigen_ratio: f64,
}

impl Default for StrainFitConfig {
    fn default() -> Self {
        Self {
            min_eigen_ratio: 1e-10,
        }
    }
}

/// Result of [`fit_velocity_gradient`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityGradientFit {
    /// Best-fit velocity gradient `L_ab = d v_a / d x_b`, s^-1, in the continuum
    /// (extension-positive) sign: `v~ ≈ L x~`. Use [`Self::strain_rate`] for the
    /// compression-positive strain rate.
    pub velocity_gradient: Matrix3<f64>,
    /// Mean particle position, m.
    pub mean_position: Vector3<f64>,
    /// Mean particle velocity, m/s.
    pub mean_velocity: Vector3<f64>,
    /// Root-mean-square misfit `sqrt(sum |v~ - L x~|^2 / N)`, m/s: zero for an
    /// exactly affine velocity field.
    pub residual_rms: f64,
    /// lambda_min / lambda_max of the position scatter matrix (dimensionless; 1
    /// for an isotropic cloud, small for flat sets).
    pub eigen_ratio: f64,
    /// Number of particles in the fit.
    pub n_particles: usize,
}

impl VelocityGradientFit {
    /// Compression-positive strain rate `-(L + L^T)/2`, s^-1: positive
    /// components for shortening.
    pub fn strain_rate(&self) -> Matrix3<f64> {
        -(self.velocity_gradient + self.velocity_gradient.transpose()) * 0.5
    }

    /// Spin `(L - L^T)/2`, rad/s (antisymmetric; `W_ab` with `w = (W_zy, W_xz,
    /// W_yx)` the rigid angular velocity).
    pub fn spin(&self) -> Matrix3<f64> {
        (self.velocity_gradient - self.velocity_gradient.transpose()) * 0.5
    }

    /// Compression-positive volumetric strain rate `-tr(L)`, s^-1 (contraction
    /// positive).
    pub fn volumetric_strain_rate(&self) -> f64 {
        -self.velocity_gradient.trace()
    }
}

/// Best-fit velocity gradient of a set of particles (Eq. 9–11, see the module
/// docs): `positions` in m and `velocities` in m/s, one per particle.
///
/// Deterministic: bitwise the same result for any number of rayon threads.
///
/// # Errors
/// [`StatsError::LengthMismatch`] if the slices differ in length,
/// [`StatsError::TooFew`] for fewer than 4 particles,
/// [`StatsError::NonFinite`] for a NaN/infinite coordinate,
/// [`StatsError::DegenerateParticleSet`] for coplanar/collinear/coincident
/// positions, [`StatsError::NonPositive`] for a non-positive threshold.
///
/// # Example
/// ```
/// use granular_stats::{fit_velocity_gradient, StrainFitConfig};
/// use nalgebra::{Matrix3, Vector3};
/// let l = Matrix3::new(-1e-3, 0.0, 0.0, 0.0, 5e-4, 0.0, 0.0, 0.0, 5e-4);
/// let x: Vec<Vector3<f64>> = (0..8)
///     .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, (k >> 2) as f64))
///     .collect();
/// let v: Vec<Vector3<f64>> = x.iter().map(|p| l * p).collect();
/// let fit = fit_velocity_gradient(&x, &v, &StrainFitConfig::default())?;
/// assert!((fit.velocity_gradient - l).norm() < 1e-15);
/// assert!((fit.strain_rate()[(0, 0)] - 1e-3).abs() < 1e-15); // shortening along x
/// # Ok::<(), granular_stats::StatsError>(())
/// ```
pub fn fit_velocity_gradient(
    positions: &[Vector3<f64>],
    velocities: &[Vector3<f64>],
    config: &StrainFitConfig,
) -> Result<VelocityGradientFit> {
    check_positive("min_eigen_ratio", config.min_eigen_ratio)?;
    if positions.len() != velocities.len() {
        return Err(StatsError::LengthMismatch {
            what: "positions vs velocities",
            left: positions.len(),
            right: velocities.len(),
        });
    }
    let n = positions.len();
    if n < 4 {
        return Err(StatsError::TooFew {
            what: "particles for the velocity-gradient fit",
            min: 4,
            got: n,
        });
    }
    check_vectors("positions", positions)?;
    check_vectors("velocities", velocities)?;

    // Two passes (means, then centred moments) rather than raw moments: samples
    // sit far from the origin compared with their size, and raw second moments
    // would cancel catastrophically.
    let inv_n = 1.0 / n as f64;
    let sum_x = chunked_sum(positions, Vector3::zeros(), |c| c.iter().sum());
    let sum_v = chunked_sum(velocities, Vector3::zeros(), |c| c.iter().sum());
    let xm = sum_x * inv_n;
    let vm = sum_v * inv_n;

    let Pair(m, b) = chunked_sum2(
        positions,
        velocities,
        Pair(Matrix3::zeros(), Matrix3::zeros()),
        |xs, vs| {
            let mut m = Matrix3::zeros();
            let mut b = Matrix3::zeros();
            for (x, v) in xs.iter().zip(vs) {
                let xt = x - xm;
                let vt = v - vm;
                m += xt * xt.transpose();
                b += xt * vt.transpose();
            }
            Pair(m, b)
        },
    );

    let eig = m.symmetric_eigen();
    let lmax = eig.eigenvalues.max();
    let lmin = eig.eigenvalues.min();
    let eigen_ratio = if lmax > 0.0 {
        (lmin / lmax).max(0.0)
    } else {
        0.0
    };
    check_finite("eigenvalue ratio", eigen_ratio)?;
    if eigen_ratio < config.min_eigen_ratio {
        return Err(StatsError::DegenerateParticleSet {
            eigen_ratio,
            threshold: config.min_eigen_ratio,
        });
    }
    let chol = m.cholesky().ok_or(StatsError::DegenerateParticleSet {
        eigen_ratio,
        threshold: config.min_eigen_ratio,
    })?;
    let lt = chol.solve(&b);
    let l = lt.transpose();

    let rss = chunked_sum2(positions, velocities, 0.0, |xs, vs| {
        xs.iter()
            .zip(vs)
            .map(|(x, v)| ((v - vm) - l * (x - xm)).norm_squared())
            .sum::<f64>()
    });

    Ok(VelocityGradientFit {
        velocity_gradient: l,
        mean_position: xm,
        mean_velocity: vm,
        residual_rms: (rss * inv_n).sqrt(),
        eigen_ratio,
        n_particles: n,
    })
}

/// Engineering axial strain from the specimen height (design §1):
/// `eps_a = -(H - H0) / H0`, dimensionless, shortening positive. `h0` and `h`
/// in m. This is the boundary-motion strain compared with the particle fit
/// (design §6); for homogeneous shortening the fit's accumulated (logarithmic)
/// strain equals `-ln(1 - eps_a)`.
///
/// # Errors
/// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a height <= 0 or
/// NaN.
pub fn axial_strain_from_height(h0: f64, h: f64) -> Result<f64> {
    check_positive("initial height H0", h0)?;
    check_positive("height H", h)?;
    Ok(-(h - h0) / h0)
}

/// Engineering volumetric strain from the specimen volume (design §1):
/// `eps_v = -(V - V0) / V0`, dimensionless, contraction positive; volumes in
/// m^3 (e.g. the membrane volume of Eq. 8).
///
/// # Errors
/// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a volume <= 0 or
/// NaN.
pub fn volumetric_strain_from_volume(v0: f64, v: f64) -> Result<f64> {
    check_positive("initial volume V0", v0)?;
    check_positive("volume V", v)?;
    Ok(-(v - v0) / v0)
}

/// Two partial sums (scatter matrix, position–velocity moment) added together
/// by [`chunked_sum2`].
#[derive(Clone, Copy)]
struct Pair(Matrix3<f64>, Matrix3<f64>);

impl std::ops::Add for Pair {
    type Output = Pair;
    fn add(self, o: Pair) -> Pair {
        Pair(self.0 + o.0, self.1 + o.1)
    }
}

/// Integrates compression-positive strain rates over time into the strain
/// matrix (design §6: "integrated over time; eps_v = trace").
///
/// Each call adds `rate * dt` (rectangle rule). With a leapfrog integrator the
/// particle velocities live at half steps, so feeding the fit of those
/// velocities gives the midpoint rule, second order in `dt`. Because the rate is
/// taken in the current configuration, the accumulated axial strain is the
/// logarithmic (natural) strain `ln(H0/H)` for a homogeneous axial shortening,
/// not the engineering strain `-dH/H0` (they differ by about `eps^2/2`, e.g.
/// 0.0513 vs 0.0500 at 5 %). The accumulated matrix is not rotated with the
/// spin: adequate for triaxial tests, whose principal axes stay on the lab axes.
///
/// Serde-serialisable so that a checkpoint can resume it bitwise.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StrainAccumulator {
    strain: Matrix3<f64>,
    elapsed: f64,
    increments: u64,
}

impl StrainAccumulator {
    /// A zero strain at time zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `strain_rate * dt`; `strain_rate` is compression positive, s^-1
    /// (e.g. [`VelocityGradientFit::strain_rate`]), `dt` in s.
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] for `dt <= 0`, [`StatsError::NonFinite`] for a
    /// NaN/infinite `dt` or rate component; the accumulator is unchanged on error.
    pub fn add_rate(&mut self, strain_rate: &Matrix3<f64>, dt: f64) -> Result<()> {
        check_positive("dt", dt)?;
        if let Some(&value) = strain_rate.iter().find(|x| !x.is_finite()) {
            return Err(StatsError::NonFinite {
                quantity: "strain rate",
                index: 0,
                value,
            });
        }
        self.strain += strain_rate * dt;
        self.elapsed += dt;
        self.increments += 1;
        Ok(())
    }

    /// Adds the strain rate of a velocity-gradient fit over `dt` seconds.
    ///
    /// # Errors
    /// As [`Self::add_rate`].
    pub fn add_fit(&mut self, fit: &VelocityGradientFit, dt: f64) -> Result<()> {
        self.add_rate(&fit.strain_rate(), dt)
    }

    /// Fits the velocity gradient of `positions`/`velocities` and adds its strain
    /// rate over `dt`; returns the fit.
    ///
    /// # Errors
    /// As [`fit_velocity_gradient`] and [`Self::add_rate`].
    pub fn add_particles(
        &mut self,
        positions: &[Vector3<f64>],
        velocities: &[Vector3<f64>],
        dt: f64,
        config: &StrainFitConfig,
    ) -> Result<VelocityGradientFit> {
        check_positive("dt", dt)?;
        let fit = fit_velocity_gradient(positions, velocities, config)?;
        self.add_fit(&fit, dt)?;
        Ok(fit)
    }

    /// Accumulated strain matrix, compression positive, dimensionless.
    pub fn strain(&self) -> Matrix3<f64> {
        self.strain
    }

    /// Volumetric strain `tr(strain)`, contraction positive.
    pub fn volumetric_strain(&self) -> f64 {
        self.strain.trace()
    }

    /// Axial strain along `axis`, shortening positive.
    pub fn axial_strain(&self, axis: Axis) -> f64 {
        let a = axis.index();
        self.strain[(a, a)]
    }

    /// Total integrated time, s.
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// Number of increments added.
    pub fn increments(&self) -> u64 {
        self.increments
    }
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // tolerances only, not results
mod tests {
    use super::*;
    use crate::strategies::{affine_velocity_field, point_cloud};
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn scatter_inverse(x: &[Vector3<f64>]) -> (Vector3<f64>, Matrix3<f64>) {
        let mean = x.iter().sum::<Vector3<f64>>() / x.len() as f64;
        let m = x.iter().fold(Matrix3::zeros(), |a, p| {
            a + (p - mean) * (p - mean).transpose()
        });
        (mean, m.try_inverse().unwrap())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Any affine field is recovered to round-off. The error bound: the
        /// velocities carry a relative rounding error of ~1e-16 of their largest
        /// magnitude |v|max; the centring and the solve amplify it by at most
        /// the condition number 1/ratio of the scatter matrix over the extent h.
        #[test]
        fn affine_velocity_field_is_recovered_to_round_off(
            x in point_cloud(4..200, 0.1, 10.0),
            field in affine_velocity_field(1.0, 1.0),
        ) {
            let v: Vec<_> = x.iter().map(|p| field.velocity_at(p)).collect();
            let fit = fit_velocity_gradient(&x, &v, &StrainFitConfig::default()).unwrap();
            let vmax = v.iter().map(|w| w.amax()).fold(0.0, f64::max);
            let tol = 8.0 * f64::EPSILON * vmax / (0.1 * fit.eigen_ratio);
            let err = (fit.velocity_gradient - field.gradient).amax();
            prop_assert!(err <= tol, "err {err:e} > tol {tol:e}");
            // The exact gradient leaves only the rounding of the centred data,
            // |v| eps and |L| |x| eps per component; the computed fit, a
            // least-squares minimiser up to its own rounding, cannot do worse
            // by more than a few of those.
            let xmax = x.iter().map(|p| p.amax()).fold(0.0, f64::max);
            let res_tol = 32.0 * f64::EPSILON * (vmax + field.gradient.amax() * xmax);
            prop_assert!(
                fit.residual_rms <= res_tol,
                "residual {:e} > {res_tol:e} (ratio {:e})", fit.residual_rms, fit.eigen_ratio
            );
            let sym = -(field.gradient + field.gradient.transpose()) * 0.5;
            prop_assert!((fit.strain_rate() - sym).amax() <= tol);
        }

        /// With velocity noise bounded by |e| <= a per component, the error of
        /// each fitted component obeys the exact worst-case bound
        /// |dL_ik| <= a sum_p |(M^-1 x~_p)_k| (the fit is linear in the data and
        /// the mean of the noise drops out because sum_p x~_p = 0).
        #[test]
        fn noisy_fit_error_is_within_worst_case_noise_bound(
            x in point_cloud(8..300, 0.05, 1.0),
            field in affine_velocity_field(0.1, 0.01),
            a in 1e-6f64..1e-2,
            seed in any::<u64>(),
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let v: Vec<_> = x
                .iter()
                .map(|p| field.velocity_at(p) + Vector3::from_fn(|_, _| rng.gen_range(-a..=a)))
                .collect();
            let fit = fit_velocity_gradient(&x, &v, &StrainFitConfig::default()).unwrap();
            let (mean, minv) = scatter_inverse(&x);
            let mut bound = Vector3::zeros();
            for p in &x {
                bound += (minv * (p - mean)).abs();
            }
            let err = fit.velocity_gradient - field.gradient;
            for i in 0..3 {
                for k in 0..3 {
                    let b = a * bound[k] * (1.0 + 1e-9) + 1e-12;
                    prop_assert!(err[(i, k)].abs() <= b, "({i},{k}): {} > {b}", err[(i, k)]);
                }
            }
        }
    }

    /// Least squares with i.i.d. noise of variance s^2 gives
    /// E[dL_ik^2] = s^2 (M^-1)_kk. Over 400 seeded trials the normalised mean
    /// square error must be 1 within 0.1 (its standard error is ~0.03 here).
    #[test]
    fn noisy_fit_error_variance_matches_least_squares_theory() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 100;
        let x: Vec<Vector3<f64>> = (0..n)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-0.05..0.05)))
            .collect();
        let (_, minv) = scatter_inverse(&x);
        let l = Matrix3::new(-1e-2, 2e-3, 0.0, 0.0, 5e-3, 0.0, 1e-3, 0.0, 5e-3);
        let a = 1e-4;
        let s2 = a * a / 3.0;
        let trials = 400;
        let mut acc = 0.0;
        for _ in 0..trials {
            let v: Vec<_> = x
                .iter()
                .map(|p| l * p + Vector3::from_fn(|_, _| rng.gen_range(-a..a)))
                .collect();
            let fit = fit_velocity_gradient(&x, &v, &StrainFitConfig::default()).unwrap();
            let e = fit.velocity_gradient - l;
            for i in 0..3 {
                for k in 0..3 {
                    acc += e[(i, k)].powi(2) / (s2 * minv[(k, k)]);
                }
            }
        }
        let ratio = acc / (9 * trials) as f64;
        println!("normalised MSE {ratio}");
        assert!((ratio - 1.0).abs() < 0.1, "normalised MSE {ratio}");
    }

    #[test]
    fn rigid_rotation_has_zero_strain_rate_and_recovers_spin() {
        let w = Vector3::new(0.3, -1.2, 0.7);
        let x: Vec<Vector3<f64>> = (0..27)
            .map(|k| {
                Vector3::new((k % 3) as f64, ((k / 3) % 3) as f64, (k / 9) as f64)
                    + Vector3::repeat(5.0)
            })
            .collect();
        let v: Vec<_> = x
            .iter()
            .map(|p| w.cross(p) + Vector3::new(1.0, 2.0, 3.0))
            .collect();
        let fit = fit_velocity_gradient(&x, &v, &StrainFitConfig::default()).unwrap();
        assert!(fit.strain_rate().amax() < 1e-14);
        let s = fit.spin();
        assert_relative_eq!(
            Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]),
            w,
            epsilon = 1e-14
        );
        assert_relative_eq!(
            fit.mean_velocity,
            w.cross(&fit.mean_position) + Vector3::new(1.0, 2.0, 3.0),
            epsilon = 1e-13
        );
    }

    #[test]
    fn degenerate_particle_sets_are_errors() {
        let cfg = StrainFitConfig::default();
        let v = vec![Vector3::zeros(); 6];
        // coplanar, on a tilted plane (exact zero eigenvalue is not required)
        let n = Vector3::new(1.0, 2.0, 3.0).normalize();
        let e1 = n.cross(&Vector3::x()).normalize();
        let e2 = n.cross(&e1);
        let plane: Vec<_> = (0..6)
            .map(|k| {
                e1 * (k as f64).sin() * 3.0 + e2 * (k as f64 * 0.7).cos() + Vector3::repeat(10.0)
            })
            .collect();
        assert!(matches!(
            fit_velocity_gradient(&plane, &v, &cfg),
            Err(StatsError::DegenerateParticleSet { eigen_ratio, threshold })
                if eigen_ratio < 1e-20 && threshold == 1e-10
        ));
        let line: Vec<_> = (0..6).map(|k| n * k as f64).collect();
        assert!(matches!(
            fit_velocity_gradient(&line, &v, &cfg),
            Err(StatsError::DegenerateParticleSet { .. })
        ));
        let same = vec![Vector3::new(1.0, 1.0, 1.0); 6];
        assert!(matches!(
            fit_velocity_gradient(&same, &v, &cfg),
            Err(StatsError::DegenerateParticleSet { eigen_ratio, .. }) if eigen_ratio == 0.0
        ));
        assert!(matches!(
            fit_velocity_gradient(&plane[..3], &v[..3], &cfg),
            Err(StatsError::TooFew { min: 4, got: 3, .. })
        ));
        assert!(matches!(
            fit_velocity_gradient(&plane, &v[..5], &cfg),
            Err(StatsError::LengthMismatch { .. })
        ));
        // a slab 1e-6 thick is flat for the default threshold, accepted with a lower one
        let slab: Vec<_> = (0..8)
            .map(|k| {
                Vector3::new(
                    (k & 1) as f64,
                    ((k >> 1) & 1) as f64,
                    1e-6 * (k >> 2) as f64,
                )
            })
            .collect();
        let v8 = vec![Vector3::zeros(); 8];
        assert!(fit_velocity_gradient(&slab, &v8, &cfg).is_err());
        assert!(fit_velocity_gradient(
            &slab,
            &v8,
            &StrainFitConfig {
                min_eigen_ratio: 1e-14
            }
        )
        .is_ok());
        let mut nan = plane.clone();
        nan[2].y = f64::NAN;
        assert!(matches!(
            fit_velocity_gradient(&nan, &v, &cfg),
            Err(StatsError::NonFinite {
                quantity: "positions",
                index: 2,
                ..
            })
        ));
    }

    /// Isochoric homogeneous axial shortening at constant platen speed V:
    /// H(t) = H0 - V t, lateral stretch sqrt(H0/H). Fitting the mid-step
    /// velocities of the particles and accumulating over the step gives the
    /// logarithmic strain ln(H0/H) (midpoint rule, error O(dt^2)), zero
    /// volumetric strain, and lateral strains -ln(H0/H)/2.
    #[test]
    fn accumulated_strain_of_homogeneous_shortening_is_log_strain() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let x0: Vec<Vector3<f64>> = (0..500)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(-0.1..0.1),
                    rng.gen_range(-0.1..0.1),
                    rng.gen_range(0.0..0.3),
                )
            })
            .collect();
        let (h0, speed) = (0.3, 0.03);
        let steps = 1000;
        let t_end = 1.0; // H_end = 0.27: 10 % engineering axial strain
        let dt = t_end / steps as f64;
        let mut acc = StrainAccumulator::new();
        let cfg = StrainFitConfig::default();
        for k in 0..steps {
            let t = (k as f64 + 0.5) * dt;
            let h = h0 - speed * t;
            let lat = (h0 / h).sqrt();
            let x: Vec<_> = x0
                .iter()
                .map(|p| Vector3::new(p.x * lat, p.y * lat, p.z * h / h0))
                .collect();
            let v: Vec<_> = x0
                .iter()
                .map(|p| {
                    let dlat = 0.5 * speed / h * lat;
                    Vector3::new(p.x * dlat, p.y * dlat, -p.z * speed / h0)
                })
                .collect();
            acc.add_particles(&x, &v, dt, &cfg).unwrap();
        }
        let h_end = h0 - speed * t_end;
        let log_strain = (h0 / h_end).ln();
        assert_relative_eq!(acc.axial_strain(Axis::Z), log_strain, max_relative = 1e-6);
        // not the engineering strain, but its logarithmic transform
        let eng = axial_strain_from_height(h0, h_end).unwrap();
        assert_relative_eq!(eng, 0.1, max_relative = 1e-12);
        assert!((acc.axial_strain(Axis::Z) - eng).abs() > 5e-3);
        assert_relative_eq!(
            acc.axial_strain(Axis::Z),
            -(1.0 - eng).ln(),
            max_relative = 1e-6
        );
        // isochoric: the volume-based engineering strain is zero too
        let v = |h: f64| h * (h0 / h); // cross-section grows as H0/H
        assert!(
            volumetric_strain_from_volume(v(h0), v(h_end))
                .unwrap()
                .abs()
                < 1e-15
        );
        assert!(axial_strain_from_height(0.0, 1.0).is_err());
        assert_relative_eq!(acc.strain()[(0, 0)], -0.5 * log_strain, max_relative = 1e-6);
        assert!(acc.volumetric_strain().abs() < 1e-12);
        assert_relative_eq!(acc.elapsed(), t_end, max_relative = 1e-12);
        assert_eq!(acc.increments(), steps as u64);
    }

    #[test]
    fn accumulator_rejects_bad_time_step_and_stays_unchanged() {
        let mut acc = StrainAccumulator::new();
        acc.add_rate(&Matrix3::identity(), 0.5).unwrap();
        let before = acc;
        assert!(matches!(
            acc.add_rate(&Matrix3::identity(), 0.0),
            Err(StatsError::NonPositive { .. })
        ));
        assert!(matches!(
            acc.add_rate(&Matrix3::identity(), f64::NAN),
            Err(StatsError::NonFinite { .. })
        ));
        let mut bad = Matrix3::identity();
        bad[(1, 2)] = f64::INFINITY;
        assert!(acc.add_rate(&bad, 1.0).is_err());
        assert_eq!(acc, before);
        assert_eq!(acc.volumetric_strain(), 1.5);
        // round trip through serde for checkpoints
        let json = serde_json::to_string(&acc).unwrap();
        let back: StrainAccumulator = serde_json::from_str(&json).unwrap();
        assert_eq!(back, acc);
    }

    #[test]
    fn fit_is_bitwise_identical_with_one_or_four_threads() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let x: Vec<Vector3<f64>> = (0..30_000)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(0.0..0.2)))
            .collect();
        let v: Vec<Vector3<f64>> = (0..30_000)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-1e-3..1e-3)))
            .collect();
        let run = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| fit_velocity_gradient(&x, &v, &StrainFitConfig::default()).unwrap())
        };
        let (a, b) = (run(1), run(4));
        for (p, q) in a.velocity_gradient.iter().zip(b.velocity_gradient.iter()) {
            assert_eq!(p.to_bits(), q.to_bits());
        }
        assert_eq!(a.residual_rms.to_bits(), b.residual_rms.to_bits());
    }
}
