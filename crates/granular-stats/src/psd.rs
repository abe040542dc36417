//! Particle size distributions by mass: grading of a set of radii, characteristic
//! diameters, and reproducible generation of radii that follow a target grading
//! (design §8, §4.9; paper Section 3.1 and Fig. 3).
//!
//! # Conventions
//! - A [`Psd`] is a table of diameters (m, strictly increasing) and cumulative
//!   percent passing **by mass** (0–100, non-decreasing, last row exactly 100),
//!   as a sieve analysis gives it. All grains have the same density, so mass is
//!   proportional to `d^3`.
//! - Between rows, percent passing is interpolated linearly in `ln d` (the
//!   semi-log axis a grading curve is drawn and read on). The characteristic
//!   diameters D10, D30, D50, D60 are read the same way.
//! - A first row with non-zero passing means that mass fraction sits exactly at
//!   the first diameter (an empirical PSD built from radii has this form).
//!
//! # Generation by mass
//! The table gives mass fractions, and sampling diameters directly from the mass
//! CDF would over-represent coarse grains by number (a grain twice as large
//! weighs eight times as much). [`Psd::generate_radii`] therefore samples the
//! **number** distribution implied by the mass table: within a segment whose
//! mass density per unit `ln d` is the constant `c`, the number density is
//! `c d^-3`, so the segment's number weight is `c (d_a^-3 - d_b^-3) / 3` and a
//! diameter inside it is drawn by inverting `d^-3 = d_a^-3 - u (d_a^-3 - d_b^-3)`.
//! The N uniforms are stratified (`u_k = (k + U_k)/N`) so each number quantile is
//! hit exactly once, then the radii are shuffled with the same generator so
//! that their order carries no size trend. Everything comes from one
//! `ChaCha8Rng` seeded with the caller's `u64`: the same seed gives the same bits.
//!
//! # Toyoura sand
//! [`Psd::toyoura`] is the grading of Toyoura sand digitised from Yang & Sze
//! (2011), *Géotechnique* 61(1) (0.100–0.499 mm), as tabulated in the project's
//! `reference/toyoura.md`; with specific gravity 2.65 and limit void ratios
//! 0.977 / 0.597 from Verdugo & Ishihara (1996), *Soils and Foundations*
//! 36(2):81–91. The paper scales this grading to 4–20 mm spheres (size ratio 5,
//! like 0.1–0.5 mm): `Psd::toyoura().scaled_to_range(4e-3, 20e-3)`.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_positive, Result, StatsError};
use crate::porosity::check_radii;

/// Specific gravity of Toyoura sand grains, Gs (Verdugo & Ishihara 1996).
pub const TOYOURA_SPECIFIC_GRAVITY: f64 = 2.65;
/// Grain density of Toyoura sand, kg/m^3 (Gs 2.65 times 1000 kg/m^3).
pub const TOYOURA_GRAIN_DENSITY: f64 = 2650.0;
/// Maximum void ratio of Toyoura sand (Verdugo & Ishihara 1996).
pub const TOYOURA_E_MAX: f64 = 0.977;
/// Minimum void ratio of Toyoura sand (Verdugo & Ishihara 1996).
pub const TOYOURA_E_MIN: f64 = 0.597;

/// Toyoura grading rows: diameter in mm, percent passing by mass
/// (Yang & Sze 2011, via reference/toyoura.md).
// 0.318 mm is a sieve reading, not 1/pi.
#[allow(clippy::approx_constant)]
const TOYOURA_MM: [(f64, f64); 18] = [
    (0.100, 0.0),
    (0.116, 0.9),
    (0.137, 3.4),
    (0.157, 7.2),
    (0.173, 16.1),
    (0.183, 25.6),
    (0.189, 36.0),
    (0.199, 47.9),
    (0.210, 59.8),
    (0.218, 67.3),
    (0.231, 73.8),
    (0.241, 78.2),
    (0.258, 83.1),
    (0.281, 88.3),
    (0.318, 93.6),
    (0.358, 96.7),
    (0.408, 99.9),
    (0.499, 100.0),
];

/// Plain serialised form of a [`Psd`] (validated on deserialisation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsdTable {
    /// Diameters, m, strictly increasing.
    pub diameters: Vec<f64>,
    /// Cumulative percent passing by mass at each diameter, 0–100.
    pub percent_passing: Vec<f64>,
}

/// A validated particle size distribution by mass (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PsdTable", into = "PsdTable")]
pub struct Psd {
    diameters: Vec<f64>,
    passing: Vec<f64>,
}

impl TryFrom<PsdTable> for Psd {
    type Error = StatsError;
    fn try_from(t: PsdTable) -> Result<Self> {
        Psd::new(t.diameters, t.percent_passing)
    }
}

impl From<Psd> for PsdTable {
    fn from(p: Psd) -> Self {
        PsdTable {
            diameters: p.diameters,
            percent_passing: p.passing,
        }
    }
}

/// Characteristic diameters and coefficients of a grading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grading {
    /// Diameter with 10 % of the mass finer, m.
    pub d10: f64,
    /// Diameter with 30 % of the mass finer, m.
    pub d30: f64,
    /// Median diameter by mass, m.
    pub d50: f64,
    /// Diameter with 60 % of the mass finer, m.
    pub d60: f64,
    /// Coefficient of uniformity Cu = D60 / D10.
    pub cu: f64,
    /// Coefficient of curvature Cc = D30^2 / (D10 D60).
    pub cc: f64,
}

impl Psd {
    /// Builds a PSD from diameters (m) and cumulative percent passing by mass.
    ///
    /// # Errors
    /// [`StatsError::LengthMismatch`] for slices of different length,
    /// [`StatsError::InvalidPsd`] naming the row for: fewer than 2 rows, a
    /// non-finite or non-positive diameter, diameters not strictly increasing,
    /// passing outside [0, 100] or decreasing, last passing not exactly 100.
    pub fn new(diameters: Vec<f64>, percent_passing: Vec<f64>) -> Result<Self> {
        if diameters.len() != percent_passing.len() {
            return Err(StatsError::LengthMismatch {
                what: "PSD diameters vs percent passing",
                left: diameters.len(),
                right: percent_passing.len(),
            });
        }
        let n = diameters.len();
        if n < 2 {
            return Err(StatsError::InvalidPsd {
                row: n,
                reason: "a PSD needs at least two rows",
            });
        }
        for row in 0..n {
            let (d, p) = (diameters[row], percent_passing[row]);
            if !(d.is_finite() && d > 0.0) {
                return Err(StatsError::InvalidPsd {
                    row,
                    reason: "diameter must be finite and > 0 (m)",
                });
            }
            if !(p.is_finite() && (0.0..=100.0).contains(&p)) {
                return Err(StatsError::InvalidPsd {
                    row,
                    reason: "percent passing must be in [0, 100]",
                });
            }
            if row > 0 {
                if d <= diameters[row - 1] {
                    return Err(StatsError::InvalidPsd {
                        row,
                        reason: "diameters must be strictly increasing",
                    });
                }
                if p < percent_passing[row - 1] {
                    return Err(StatsError::InvalidPsd {
                        row,
                        reason: "percent passing must not decrease",
                    });
                }
            }
        }
        if percent_passing[n - 1] != 100.0 {
            return Err(StatsError::InvalidPsd {
                row: n - 1,
                reason: "last row must pass exactly 100 %",
            });
        }
        Ok(Self {
            diameters,
            passing: percent_passing,
        })
    }

    /// Builds a PSD from `(diameter m, percent passing)` rows.
    ///
    /// # Errors
    /// As [`Self::new`].
    pub fn from_rows(rows: &[(f64, f64)]) -> Result<Self> {
        Self::new(
            rows.iter().map(|r| r.0).collect(),
            rows.iter().map(|r| r.1).collect(),
        )
    }

    /// Toyoura sand, 0.100–0.499 mm (source in the module docs), in metres.
    pub fn toyoura() -> Self {
        Self {
            diameters: TOYOURA_MM.iter().map(|r| r.0 * 1e-3).collect(),
            passing: TOYOURA_MM.iter().map(|r| r.1).collect(),
        }
    }

    /// The empirical PSD by mass of a set of spheres of radii `radii` (m): one
    /// row per distinct diameter, with the cumulative mass fraction of the grains
    /// of that diameter or smaller.
    ///
    /// # Errors
    /// [`StatsError::TooFew`] for an empty slice, [`StatsError::NonFinite`] /
    /// [`StatsError::NonPositiveRadius`] for a bad radius,
    /// [`StatsError::InvalidPsd`] when all grains have the same size (a PSD
    /// needs two distinct diameters).
    pub fn from_radii(radii: &[f64]) -> Result<Self> {
        if radii.is_empty() {
            return Err(StatsError::TooFew {
                what: "radii for a PSD",
                min: 1,
                got: 0,
            });
        }
        check_radii(radii)?;
        let mut d: Vec<f64> = radii.iter().map(|r| 2.0 * r).collect();
        d.sort_by(f64::total_cmp);
        let total: f64 = d.iter().map(|x| x * x * x).sum();
        let mut diameters = Vec::new();
        let mut passing = Vec::new();
        let mut cum = 0.0;
        for (k, &x) in d.iter().enumerate() {
            cum += x * x * x;
            if k + 1 < d.len() && d[k + 1] == x {
                continue;
            }
            diameters.push(x);
            passing.push(100.0 * cum / total);
        }
        if let Some(last) = passing.last_mut() {
            *last = 100.0;
        }
        Self::new(diameters, passing)
    }

    /// Diameters of the rows, m.
    pub fn diameters(&self) -> &[f64] {
        &self.diameters
    }

    /// Percent passing by mass of the rows (0–100).
    pub fn percent_passing(&self) -> &[f64] {
        &self.passing
    }

    /// Smallest diameter, m.
    pub fn d_min(&self) -> f64 {
        self.diameters[0]
    }

    /// Largest diameter, m.
    pub fn d_max(&self) -> f64 {
        self.diameters[self.diameters.len() - 1]
    }

    /// Percent passing by mass at diameter `d` (m): 0 below the first row, 100
    /// at and above the last, linear in `ln d` in between.
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad `d`.
    pub fn percent_passing_at(&self, d: f64) -> Result<f64> {
        check_positive("diameter", d)?;
        let ds = &self.diameters;
        if d < ds[0] {
            return Ok(0.0);
        }
        if d >= self.d_max() {
            return Ok(100.0);
        }
        // first row with diameter > d
        let k = ds.partition_point(|&x| x <= d);
        let (a, b) = (k - 1, k);
        let t = (d / ds[a]).ln() / (ds[b] / ds[a]).ln();
        Ok(self.passing[a] + t * (self.passing[b] - self.passing[a]))
    }

    /// Diameter (m) with `percent` of the mass finer, e.g. `diameter_at_percent(10.0)`
    /// = D10; read on the same semi-log interpolation. For a percentage covered
    /// by a flat part of the curve, the smallest such diameter.
    ///
    /// # Errors
    /// [`StatsError::PercentOutOfRange`] outside [0, 100],
    /// [`StatsError::NonFinite`] for NaN.
    pub fn diameter_at_percent(&self, percent: f64) -> Result<f64> {
        check_finite("percent", percent)?;
        if !(0.0..=100.0).contains(&percent) {
            return Err(StatsError::PercentOutOfRange { value: percent });
        }
        let k = self.passing.partition_point(|&p| p < percent);
        if k == 0 {
            return Ok(self.diameters[0]);
        }
        let (a, b) = (k - 1, k);
        let (pa, pb) = (self.passing[a], self.passing[b]);
        let t = (percent - pa) / (pb - pa);
        Ok(self.diameters[a] * (self.diameters[b] / self.diameters[a]).powf(t))
    }

    /// D10, D30, D50, D60 (m), Cu and Cc.
    pub fn grading(&self) -> Grading {
        // percentages are constants in range: cannot fail
        let at = |p: f64| {
            self.diameter_at_percent(p)
                .expect("constant percentage within [0, 100]")
        };
        let (d10, d30, d50, d60) = (at(10.0), at(30.0), at(50.0), at(60.0));
        Grading {
            d10,
            d30,
            d50,
            d60,
            cu: d60 / d10,
            cc: d30 * d30 / (d10 * d60),
        }
    }

    /// Multiplies every diameter by `factor` (the grading shape is unchanged).
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad factor.
    pub fn scaled_by(&self, factor: f64) -> Result<Self> {
        check_positive("scale factor", factor)?;
        Self::new(
            self.diameters.iter().map(|d| d * factor).collect(),
            self.passing.clone(),
        )
    }

    /// Maps the diameters onto `[d_min, d_max]` (m) affinely in `ln d`, so the
    /// first row goes to `d_min`, the last to `d_max`, and the curve keeps its
    /// shape on the semi-log axis. When `d_max/d_min` equals the table's own
    /// size ratio this is a pure scaling (the paper's "scaling factor").
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad bound,
    /// [`StatsError::InvalidSizeRange`] for `d_min >= d_max`.
    pub fn scaled_to_range(&self, d_min: f64, d_max: f64) -> Result<Self> {
        check_positive("d_min", d_min)?;
        check_positive("d_max", d_max)?;
        if d_min >= d_max {
            return Err(StatsError::InvalidSizeRange { d_min, d_max });
        }
        let (l0, l1) = (self.d_min().ln(), self.d_max().ln());
        let slope = (d_max / d_min).ln() / (l1 - l0);
        let n = self.diameters.len();
        let diameters = self
            .diameters
            .iter()
            .enumerate()
            .map(|(k, &d)| {
                if k == 0 {
                    d_min
                } else if k == n - 1 {
                    d_max
                } else {
                    d_min * ((d.ln() - l0) * slope).exp()
                }
            })
            .collect();
        Self::new(diameters, self.passing.clone())
    }

    /// Generates `n` radii (m) whose grading by mass follows this PSD,
    /// reproducibly from `seed` (see the module docs for the method).
    ///
    /// # Errors
    /// [`StatsError::TooFew`] for `n == 0`.
    pub fn generate_radii(&self, n: usize, seed: u64) -> Result<Vec<f64>> {
        if n == 0 {
            return Err(StatsError::TooFew {
                what: "radii to generate",
                min: 1,
                got: 0,
            });
        }
        let sampler = NumberSampler::new(self);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut radii: Vec<f64> = (0..n)
            .map(|k| {
                let u = (k as f64 + rng.gen::<f64>()) / n as f64;
                0.5 * sampler.diameter(u)
            })
            .collect();
        radii.shuffle(&mut rng);
        Ok(radii)
    }

    /// Number-weighted mean of `d^3` implied by this mass grading, m^3, so that
    /// N grains drawn from it have an expected solid volume
    /// `N (pi/6) mean_cube_diameter()`.
    pub fn mean_cube_diameter(&self) -> f64 {
        NumberSampler::new(self).mean_cube()
    }

    /// Scales the grading (a pure factor, shape unchanged) so that `n_particles`
    /// grains fill `volume` (m^3) at solid fraction `solid_fraction` (= 1 - n):
    /// the paper's "the real PSD of the sand is scaled to fit this specified
    /// number of particles and the size of the specimen" (Section 3.1). Use the
    /// solid fraction of the (loose) initial cloud for sample preparation.
    ///
    /// Note: for the paper's cylinder (200 x 300 mm) at e = 0.668 (solid
    /// fraction 0.6), 7,500 grains with the Toyoura shape need diameters of
    /// 5.9–29.3 mm; with the paper's 4–20 mm range the same volume takes about
    /// 24,000 grains. The paper gives both "7500+ spheres" and "4–20 mm"; it
    /// does not say which one yields.
    ///
    /// # Errors
    /// [`StatsError::TooFew`] for `n_particles == 0`;
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad volume;
    /// [`StatsError::NonPositive`] for a solid fraction outside (0, 1).
    pub fn scaled_to_fill(
        &self,
        n_particles: usize,
        volume: f64,
        solid_fraction: f64,
    ) -> Result<Self> {
        if n_particles == 0 {
            return Err(StatsError::TooFew {
                what: "particles to fill a volume",
                min: 1,
                got: 0,
            });
        }
        check_positive("volume", volume)?;
        check_positive("solid fraction", solid_fraction)?;
        if solid_fraction >= 1.0 {
            return Err(StatsError::NonPositive {
                quantity: "1 - solid fraction (solid fraction must be < 1)",
                value: 1.0 - solid_fraction,
            });
        }
        let per_grain = solid_fraction * volume / n_particles as f64;
        let cube = per_grain / (std::f64::consts::PI / 6.0 * self.mean_cube_diameter());
        self.scaled_by(cube.cbrt())
    }

    /// Fraction of the grains **by number** finer than or equal to `d` (m), in
    /// percent, implied by this mass grading (see the module docs); the
    /// number-weighted counterpart of [`Self::percent_passing_at`].
    ///
    /// # Errors
    /// [`StatsError::NonPositive`] / [`StatsError::NonFinite`] for a bad `d`.
    pub fn percent_by_number_at(&self, d: f64) -> Result<f64> {
        check_positive("diameter", d)?;
        Ok(100.0 * NumberSampler::new(self).cdf(d))
    }
}

/// Inverse-CDF sampler of the number distribution implied by a mass PSD.
struct NumberSampler<'a> {
    psd: &'a Psd,
    /// Cumulative number weight (normalised to 1) at the end of each segment;
    /// index 0 is the atom at the first diameter.
    cum: Vec<f64>,
    /// `(d_ref / d)^3` at each row, with `d_ref` the largest diameter (keeps the
    /// numbers near 1 whatever the units).
    inv3: Vec<f64>,
    /// Sum of the unnormalised number weights, E_mass[(d_ref / d)^3].
    total: f64,
}

impl<'a> NumberSampler<'a> {
    fn new(psd: &'a Psd) -> Self {
        let d_ref = psd.d_max();
        let inv3: Vec<f64> = psd.diameters.iter().map(|d| cube(d_ref / d)).collect();
        let m = psd.diameters.len();
        let mut w = vec![0.0; m];
        w[0] = psd.passing[0] / 100.0 * inv3[0];
        for k in 1..m {
            let mass = (psd.passing[k] - psd.passing[k - 1]) / 100.0;
            let du = (psd.diameters[k] / psd.diameters[k - 1]).ln();
            w[k] = mass / du * (inv3[k - 1] - inv3[k]) / 3.0;
        }
        let total: f64 = w.iter().sum();
        let mut cum = Vec::with_capacity(m);
        let mut acc = 0.0;
        for k in 0..m {
            acc += w[k];
            cum.push(acc / total);
        }
        cum[m - 1] = 1.0;
        Self {
            psd,
            cum,
            inv3,
            total,
        }
    }

    /// Number mean of d^3, m^3: the number weights sum to E_mass[(d_ref/d)^3]
    /// (mass fractions sum to 1), and E_number[d^3] = 1 / E_mass[d^-3].
    fn mean_cube(&self) -> f64 {
        cube(self.psd.d_max()) / self.total
    }

    /// Diameter (m) at number quantile `u` in [0, 1).
    fn diameter(&self, u: f64) -> f64 {
        let k = self
            .cum
            .partition_point(|&c| c <= u)
            .min(self.cum.len() - 1);
        if k == 0 {
            return self.psd.diameters[0];
        }
        let (lo, hi) = (self.cum[k - 1], self.cum[k]);
        let t = ((u - lo) / (hi - lo)).clamp(0.0, 1.0);
        let x = self.inv3[k - 1] - t * (self.inv3[k - 1] - self.inv3[k]);
        self.psd.d_max() / x.cbrt()
    }

    /// Number CDF at diameter `d` (m), in [0, 1].
    fn cdf(&self, d: f64) -> f64 {
        let ds = &self.psd.diameters;
        if d < ds[0] {
            return 0.0;
        }
        if d >= self.psd.d_max() {
            return 1.0;
        }
        let k = ds.partition_point(|&x| x <= d);
        let x = cube(self.psd.d_max() / d);
        let t = (self.inv3[k - 1] - x) / (self.inv3[k - 1] - self.inv3[k]);
        self.cum[k - 1] + t * (self.cum[k] - self.cum[k - 1])
    }
}

/// Percent of the total mass of spheres `radii` (m) with diameter <= each of
/// `sieve_diameters` (m): a numerical sieve analysis (equal grain density).
///
/// # Errors
/// [`StatsError::TooFew`] for no radii, [`StatsError::NonFinite`] /
/// [`StatsError::NonPositiveRadius`] for a bad radius, [`StatsError::NonPositive`]
/// for a bad sieve size.
pub fn percent_passing_by_mass(radii: &[f64], sieve_diameters: &[f64]) -> Result<Vec<f64>> {
    if radii.is_empty() {
        return Err(StatsError::TooFew {
            what: "radii for a sieve analysis",
            min: 1,
            got: 0,
        });
    }
    check_radii(radii)?;
    for &s in sieve_diameters {
        check_positive("sieve diameter", s)?;
    }
    let mut d: Vec<f64> = radii.iter().map(|r| 2.0 * r).collect();
    d.sort_by(f64::total_cmp);
    // prefix sums of d^3 in ascending order: the same sum for every sieve
    let mut prefix = Vec::with_capacity(d.len() + 1);
    prefix.push(0.0);
    let mut acc = 0.0;
    for x in &d {
        acc += x * x * x;
        prefix.push(acc);
    }
    Ok(sieve_diameters
        .iter()
        .map(|&s| 100.0 * prefix[d.partition_point(|&x| x <= s)] / acc)
        .collect())
}

/// Number-mean diameter `2 mean(r)` of spheres `radii` (m), m.
///
/// # Errors
/// [`StatsError::TooFew`] for no radii, [`StatsError::NonFinite`] /
/// [`StatsError::NonPositiveRadius`] for a bad radius.
pub fn mean_diameter(radii: &[f64]) -> Result<f64> {
    if radii.is_empty() {
        return Err(StatsError::TooFew {
            what: "radii for a mean diameter",
            min: 1,
            got: 0,
        });
    }
    check_radii(radii)?;
    Ok(2.0 * radii.iter().sum::<f64>() / radii.len() as f64)
}

/// `x^3` by multiplication: `powi` is folded at compile time to the correctly rounded power
/// when its argument is a constant, and evaluated by repeated multiplication otherwise, so
/// its bits would depend on the build profile (docs/performance.md, "Same bits in every
/// build profile").
#[inline]
fn cube(x: f64) -> f64 {
    x * x * x
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn toyoura_grading_matches_reference_d_values_cu_cc() {
        let g = Psd::toyoura().grading();
        // reference/toyoura.md: 0.162 / 0.186 / 0.201 / 0.210 mm, Cu 1.30, Cc 1.01
        for (got, want) in [
            (g.d10, 0.162),
            (g.d30, 0.186),
            (g.d50, 0.201),
            (g.d60, 0.210),
        ] {
            assert!(
                (got * 1e3 - want).abs() <= 5e-4,
                "got {} mm, want {want} mm",
                got * 1e3
            );
        }
        assert!((g.cu - 1.30).abs() <= 5e-3, "Cu {}", g.cu);
        assert!((g.cc - 1.01).abs() <= 5e-3, "Cc {}", g.cc);
    }

    #[test]
    fn interpolation_is_semilog_and_inverts() {
        let p = Psd::toyoura();
        for (d, pass) in p.diameters().iter().zip(p.percent_passing()) {
            assert_relative_eq!(p.percent_passing_at(*d).unwrap(), *pass, epsilon = 1e-12);
        }
        // geometric mean of two rows is half way in passing
        let d = (0.173e-3f64 * 0.183e-3).sqrt();
        assert_relative_eq!(
            p.percent_passing_at(d).unwrap(),
            0.5 * (16.1 + 25.6),
            epsilon = 1e-9
        );
        for pct in [0.5, 10.0, 33.3, 50.0, 99.95] {
            let d = p.diameter_at_percent(pct).unwrap();
            assert_relative_eq!(p.percent_passing_at(d).unwrap(), pct, epsilon = 1e-9);
        }
        assert_eq!(p.percent_passing_at(0.05e-3).unwrap(), 0.0);
        assert_eq!(p.percent_passing_at(1e-3).unwrap(), 100.0);
    }

    /// The required check: N = 7,500 radii from the Toyoura preset (scaled to
    /// the paper's 4-20 mm) reproduce the table's percent passing by mass at
    /// every table diameter. Measured worst deviation is printed; the bound is
    /// 0.5 percentage points.
    #[test]
    fn toyoura_radii_reproduce_percent_passing_by_mass_for_7500() {
        let psd = Psd::toyoura().scaled_to_range(4e-3, 20e-3).unwrap();
        let radii = psd.generate_radii(7_500, 2024).unwrap();
        assert_eq!(radii.len(), 7_500);
        let got = percent_passing_by_mass(&radii, psd.diameters()).unwrap();
        let worst = got
            .iter()
            .zip(psd.percent_passing())
            .map(|(g, w)| (g - w).abs())
            .fold(0.0, f64::max);
        println!("worst |passing - table| = {worst:.3} percentage points");
        assert!(worst < 0.5, "got {got:?}");
        // all radii inside the scaled range
        assert!(radii.iter().all(|&r| (2e-3..=10e-3).contains(&r)));
        // a sampler that ignored the mass-to-number conversion would put the
        // mass median far too high: the number median is well below D50
        let d50 = psd.grading().d50;
        let finer_by_number = radii.iter().filter(|&&r| 2.0 * r <= d50).count() as f64 / 7_500.0;
        assert!(finer_by_number > 0.6, "{finer_by_number}");
        assert_relative_eq!(
            finer_by_number * 100.0,
            psd.percent_by_number_at(d50).unwrap(),
            epsilon = 100.0 / 7_500.0 + 1e-9
        );
    }

    /// Stratified sampling puts exactly one sample in each number quantile, so
    /// the empirical number CDF is within 1/N of the implied one everywhere.
    #[test]
    fn generated_number_distribution_within_one_over_n_of_implied_cdf() {
        let psd = Psd::toyoura();
        let n = 2_000;
        let mut d: Vec<f64> = psd
            .generate_radii(n, 7)
            .unwrap()
            .iter()
            .map(|r| 2.0 * r)
            .collect();
        d.sort_by(f64::total_cmp);
        for (k, &x) in d.iter().enumerate() {
            let f = psd.percent_by_number_at(x).unwrap() / 100.0;
            assert!(
                f >= k as f64 / n as f64 - 1e-9 && f <= (k + 1) as f64 / n as f64 + 1e-9,
                "k {k}: F = {f}"
            );
        }
    }

    /// The bound holds for every seed, not one lucky one: 100 seeds, worst
    /// deviation below 0.5 percentage points (the measured maximum:
    /// docs/performance.md, "Figures moved from the API docs (issue 18)").
    #[test]
    fn toyoura_reproduction_holds_across_seeds() {
        let psd = Psd::toyoura().scaled_to_range(4e-3, 20e-3).unwrap();
        let mut all = vec![];
        for seed in 0..100 {
            let radii = psd.generate_radii(7_500, seed).unwrap();
            let got = percent_passing_by_mass(&radii, psd.diameters()).unwrap();
            let worst = got
                .iter()
                .zip(psd.percent_passing())
                .map(|(g, w)| (g - w).abs())
                .fold(0.0, f64::max);
            all.push(worst);
        }
        all.sort_by(f64::total_cmp);
        println!(
            "worst deviation: median {:.3}, max {:.3} points",
            all[50], all[99]
        );
        assert!(all[99] < 0.5);
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_radii() {
        let psd = Psd::toyoura().scaled_by(40.0).unwrap();
        let a = psd.generate_radii(7_500, 1).unwrap();
        let b = psd.generate_radii(7_500, 1).unwrap();
        let c = psd.generate_radii(7_500, 2).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_ne!(a, c);
        // shuffled: no size trend along the index
        let half = a.len() / 2;
        let m1: f64 = a[..half].iter().sum::<f64>() / half as f64;
        let m2: f64 = a[half..].iter().sum::<f64>() / half as f64;
        assert!((m1 / m2 - 1.0).abs() < 0.02);
    }

    /// Paper scale: 7,500 grains filling the 200 x 300 mm cylinder at a solid
    /// fraction of 0.6 (e = 0.668). The generated solid volume matches the
    /// target and a two-size hand case checks E_number[d^3] exactly.
    #[test]
    fn scaled_to_fill_gives_the_requested_solid_volume() {
        let volume = std::f64::consts::PI * 0.1 * 0.1 * 0.3;
        let n = 7_500;
        let psd = Psd::toyoura().scaled_to_fill(n, volume, 0.6).unwrap();
        let radii = psd.generate_radii(n, 3).unwrap();
        let solid: f64 = radii.iter().map(|&r| crate::sphere_volume(r)).sum();
        println!(
            "solid {solid:e} vs {:e}; d range {:?} mm",
            0.6 * volume,
            (psd.d_min() * 1e3, psd.d_max() * 1e3)
        );
        // measured: 0.07 % off
        assert_relative_eq!(solid, 0.6 * volume, max_relative = 2e-3);
        // 7,500 Toyoura-shaped grains need 5.9-29.3 mm here, not the paper's 4-20 mm
        assert!((psd.d_min() - 5.88e-3).abs() < 0.01e-3);
        // the grading shape is kept (pure scaling)
        let ratio = psd.d_max() / psd.d_min();
        assert_relative_eq!(ratio, 4.99, max_relative = 1e-12);
        // Hand case: half the mass at exactly d = 1 (atom), half spread
        // log-uniformly on [1, 2]: E_mass[d^-3] = 1/2 + 1/2 (1 - 1/8) / (3 ln 2).
        let hand = Psd::from_rows(&[(1.0, 50.0), (2.0, 100.0)]).unwrap();
        let e_inv3 = 0.5 + 0.5 * (1.0 - 0.125) / (3.0 * 2f64.ln());
        assert_relative_eq!(
            hand.mean_cube_diameter(),
            1.0 / e_inv3,
            max_relative = 1e-14
        );
        assert!(Psd::toyoura().scaled_to_fill(n, volume, 1.0).is_err());
    }

    #[test]
    fn sieve_analysis_by_mass_of_hand_set() {
        // radii 1 and 2 m: masses in ratio 1 : 8
        let p = percent_passing_by_mass(&[2.0, 1.0], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(p[0], 0.0);
        assert_relative_eq!(p[1], 100.0 / 9.0, epsilon = 1e-12);
        assert_relative_eq!(p[2], 100.0 / 9.0, epsilon = 1e-12);
        assert_eq!(p[3], 100.0);
        let e = Psd::from_radii(&[1.0, 2.0, 1.0]).unwrap();
        assert_eq!(e.diameters(), &[2.0, 4.0]);
        assert_relative_eq!(e.percent_passing()[0], 200.0 / 10.0, epsilon = 1e-12);
        assert_eq!(mean_diameter(&[1.0, 2.0]).unwrap(), 3.0);
    }

    #[test]
    fn range_scaling_is_pure_scaling_when_size_ratio_matches() {
        let t = Psd::toyoura();
        let a = t
            .scaled_to_range(t.d_min() * 40.0, t.d_max() * 40.0)
            .unwrap();
        let b = t.scaled_by(40.0).unwrap();
        for (x, y) in a.diameters().iter().zip(b.diameters()) {
            assert_relative_eq!(x, y, max_relative = 1e-13);
        }
        let c = t.scaled_to_range(4e-3, 20e-3).unwrap();
        assert_eq!((c.d_min(), c.d_max()), (4e-3, 20e-3));
        assert!(matches!(
            t.scaled_to_range(2e-3, 1e-3),
            Err(StatsError::InvalidSizeRange { .. })
        ));
    }

    #[test]
    fn invalid_tables_are_rejected_with_the_row() {
        let bad = |rows: &[(f64, f64)]| Psd::from_rows(rows).unwrap_err();
        assert!(matches!(
            bad(&[(1e-3, 100.0)]),
            StatsError::InvalidPsd { .. }
        ));
        assert!(matches!(
            bad(&[(1e-3, 0.0), (1e-3, 100.0)]),
            StatsError::InvalidPsd { row: 1, .. }
        ));
        assert!(matches!(
            bad(&[(1e-3, 50.0), (2e-3, 40.0), (3e-3, 100.0)]),
            StatsError::InvalidPsd { row: 1, .. }
        ));
        assert!(matches!(
            bad(&[(1e-3, 0.0), (2e-3, 99.0)]),
            StatsError::InvalidPsd { row: 1, .. }
        ));
        assert!(matches!(
            bad(&[(-1e-3, 0.0), (2e-3, 100.0)]),
            StatsError::InvalidPsd { row: 0, .. }
        ));
        assert!(matches!(
            bad(&[(1e-3, f64::NAN), (2e-3, 100.0)]),
            StatsError::InvalidPsd { row: 0, .. }
        ));
        assert!(matches!(
            Psd::toyoura().diameter_at_percent(101.0),
            Err(StatsError::PercentOutOfRange { .. })
        ));
        assert!(Psd::toyoura().generate_radii(0, 1).is_err());
    }

    #[test]
    fn serde_round_trip_and_validation_on_deserialise() {
        let t = Psd::toyoura();
        let json = serde_json::to_string(&t).unwrap();
        let back: Psd = serde_json::from_str(&json).unwrap();
        // serde_json's default float parser may differ from the shortest
        // representation in the last bit
        for (x, y) in back.diameters().iter().zip(t.diameters()) {
            assert_relative_eq!(x, y, max_relative = 1e-15);
        }
        assert_eq!(back.percent_passing(), t.percent_passing());
        let bad = r#"{"diameters":[0.001,0.0005],"percent_passing":[0.0,100.0]}"#;
        assert!(serde_json::from_str::<Psd>(bad).is_err());
    }
}
