//! Speed–accuracy presets: one name for the settings of every knob that trades wall time
//! for accuracy in a test (docs/speed-accuracy.md, "Presets", has the measured cost and
//! error of each against the converged setting, and the table the values below are tested
//! against).
//!
//! A preset sets the **defaults** of its knobs; any knob given explicitly still wins
//! (`--preset fast --inertia 2e-4` runs the fast preset at I = 2e-4). The knobs:
//! - the inertia number I of a monotonic test (the strain rate
//!   `I / (d_mean sqrt(rho / p))`): steps to a given strain scale as 1 / I;
//! - the period of a cyclic test, scaled as 1 / I from the paper preset's
//!   [`PAPER_CYCLIC_PERIOD`] (the same loading rate relative to the paper's);
//! - the time-step safety factor ([`crate::MonotonicConfig::time_step_safety`]): steps
//!   scale as 1 / factor.
//!
//! The sample's preparation is not touched (a preset never forces a new preparation).
//! Nor is the grains' local damping: it changes the quasi-static response itself by several
//! per cent at every inertia number measured, with no damping-free limit that a slower test
//! approaches, so it is a parameter of the model to state with the results, not a knob with
//! a converged value (docs/speed-accuracy.md, "Local damping").
//!
//! ```
//! use triaxial::config::DrainedCompareConfig;
//! use triaxial::Preset;
//! let mut cfg = DrainedCompareConfig::default();
//! Preset::Fast.apply(&mut cfg);
//! let fast = Preset::Fast.values();
//! assert_eq!(cfg.inertia, fast.inertia);
//! assert_eq!(cfg.time_step_safety, Some(fast.time_step_safety));
//! // Fewer steps to the same strain than the paper's setting, by the product of the ratios.
//! let paper = Preset::Paper.values();
//! let speed_up = (fast.inertia / paper.inertia) * (fast.time_step_safety / paper.time_step_safety);
//! assert!(speed_up >= 5.0);
//! ```

use serde::{Deserialize, Serialize};

/// The period of a cyclic test under [`Preset::Paper`] \[s\] (simulated time): the
/// undrained cyclic example's default.
pub const PAPER_CYCLIC_PERIOD: f64 = 0.05;

/// A named setting of every speed–accuracy knob of a test (serde and the command line:
/// `fast`, `paper`, `converged`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// For calibration campaigns: the cheapest setting whose q_peak, phi' at the peak and
    /// eps_v stay within the documented error of [`Preset::Converged`] on the rigid box and
    /// the membrane (docs/speed-accuracy.md, "Presets").
    Fast,
    /// The paper's setting (I = 1e-4, the default safety factor 0.8): what the examples run
    /// without a preset.
    Paper,
    /// The reference of the study: halving any of its knobs changes q_peak by under 1 %
    /// (docs/speed-accuracy.md, "Presets").
    Converged,
}

/// The knob values of a preset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetValues {
    /// Inertia number of a monotonic test \[-\].
    pub inertia: f64,
    /// Time-step safety factor \[-\] (dem-core's estimate times this is the step).
    pub time_step_safety: f64,
}

impl Preset {
    /// Every preset, fastest first.
    pub const ALL: [Preset; 3] = [Preset::Fast, Preset::Paper, Preset::Converged];

    /// The knob values (the table of docs/speed-accuracy.md, "Presets", tested).
    pub fn values(self) -> PresetValues {
        match self {
            Preset::Fast => PresetValues {
                inertia: 3e-4,
                time_step_safety: 1.6,
            },
            Preset::Paper => PresetValues {
                inertia: 1e-4,
                time_step_safety: 0.8,
            },
            Preset::Converged => PresetValues {
                inertia: 5e-5,
                time_step_safety: 0.8,
            },
        }
    }

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Paper => "paper",
            Preset::Converged => "converged",
        }
    }

    /// The period of a cyclic test under this preset \[s\]: [`PAPER_CYCLIC_PERIOD`] scaled as
    /// 1 / I from the paper preset's inertia number.
    ///
    /// Not converged under [`Preset::Fast`]: on the paper-scale loose sample (CSR 0.2,
    /// K_f 8e8) its period of 0.0167 s took 7.04 cycles to r_u 0.95 on the membrane and
    /// 11.67 in the rigid box, against 2.73 and 8.02 at the paper's 0.05 s
    /// (docs/speed-accuracy.md, "Presets"): use `fast` for a cyclic test's trends only.
    pub fn cyclic_period(self) -> f64 {
        PAPER_CYCLIC_PERIOD * Preset::Paper.values().inertia / self.values().inertia
    }

    /// The axial strain rate of this preset's inertia number \[1/s\] for grains of mean
    /// diameter `d_mean` \[m\] and density `rho` \[kg/m^3\] at the mean effective stress `p`
    /// \[Pa\]: `I / (d_mean sqrt(rho / p))`, compression positive.
    pub fn strain_rate(self, d_mean: f64, rho: f64, p: f64) -> f64 {
        self.values().inertia / (d_mean * (rho / p).sqrt())
    }

    /// Writes this preset's knobs into `cfg`.
    pub fn apply<C: PresetTarget + ?Sized>(self, cfg: &mut C) {
        cfg.apply_preset(self);
    }
}

/// A configuration a [`Preset`] applies to: the three experiment examples' configurations
/// ([`crate::config::DrainedCompareConfig`], [`crate::config::UndrainedMonotonicConfig`],
/// [`crate::config::UndrainedCyclicConfig`]). A protocol configuration built by hand takes
/// [`Preset::strain_rate`] (or [`Preset::cyclic_period`]) and
/// [`PresetValues::time_step_safety`] directly.
pub trait PresetTarget {
    /// Sets the knobs the preset names.
    fn apply_preset(&mut self, preset: Preset);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_by_their_lowercase_names_and_unknown_names_are_refused() {
        #[derive(Deserialize)]
        struct F {
            preset: Preset,
        }
        for p in Preset::ALL {
            let f: F = toml::from_str(&format!("preset = \"{}\"", p.name())).unwrap();
            assert_eq!(f.preset, p);
        }
        let e = toml::from_str::<F>("preset = \"quick\"")
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("fast") && e.contains("converged"), "{e}");
    }

    #[test]
    fn presets_are_ordered_by_cost_and_the_cyclic_period_follows_the_rate() {
        let steps = |p: Preset| 1.0 / (p.values().inertia * p.values().time_step_safety);
        assert!(steps(Preset::Fast) < steps(Preset::Paper));
        assert!(steps(Preset::Paper) < steps(Preset::Converged));
        assert_eq!(Preset::Paper.cyclic_period(), PAPER_CYCLIC_PERIOD);
        let ratio = Preset::Converged.cyclic_period() / Preset::Fast.cyclic_period();
        let rate = Preset::Fast.values().inertia / Preset::Converged.values().inertia;
        assert!((ratio / rate - 1.0).abs() < 1e-12);
    }
}
