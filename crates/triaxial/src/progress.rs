//! A progress line for long runs: strain (or cycle) reached and estimated time left, on
//! stderr, at most once per `interval` of wall-clock time. No dependency.

use std::time::{Duration, Instant};

/// Rate-limited progress reporter.
///
/// The estimate of the time left is linear in the progress measure: `elapsed * (target -
/// reached) / (reached - from)`, which is what a strain-controlled test at constant rate
/// follows; `from` is where this process started (0, or the strain of a resumed
/// checkpoint, see [`Progress::starting_from`]).
#[derive(Debug, Clone)]
pub struct Progress {
    label: String,
    target: f64,
    from: f64,
    unit: &'static str,
    start: Instant,
    last: Option<Instant>,
    interval: Duration,
    enabled: bool,
}

impl Progress {
    /// A reporter for a run that goes from 0 to `target` (e.g. the target axial strain
    /// \[-\], or the cycle count), printing at most once per `interval`. `unit` labels the
    /// measure (`"eps_a"`, `"cycles"`).
    pub fn new(label: &str, target: f64, unit: &'static str, interval: Duration) -> Self {
        Self {
            label: label.to_string(),
            target,
            from: 0.0,
            unit,
            start: Instant::now(),
            last: None,
            interval,
            enabled: true,
        }
    }

    /// The same reporter for a run that resumes at `reached` (a checkpoint's strain or
    /// cycle count): the time left is estimated from the progress made since, not from 0.
    pub fn starting_from(mut self, reached: f64) -> Self {
        self.from = reached;
        self
    }

    /// A reporter that never prints (for tests and library use).
    pub fn silent() -> Self {
        let mut p = Self::new("", 1.0, "", Duration::MAX);
        p.enabled = false;
        p
    }

    /// The progress line for `reached` after `elapsed` of wall time.
    pub fn message(&self, reached: f64, elapsed: Duration) -> String {
        let frac = if self.target != 0.0 {
            (reached / self.target).abs()
        } else {
            0.0
        };
        let secs = elapsed.as_secs_f64();
        let done = if self.target != 0.0 {
            ((reached - self.from) / self.target).abs()
        } else {
            0.0
        };
        let left = if done > 0.0 && done.is_finite() {
            let t = secs * (1.0 - frac).max(0.0) / done;
            format!("~{} left", format_duration(t))
        } else {
            "time left unknown".to_string()
        };
        format!(
            "{}: {} = {:.4} of {:.4} ({:.1} %), {} elapsed, {}",
            self.label,
            self.unit,
            reached,
            self.target,
            100.0 * frac.min(1.0),
            format_duration(secs),
            left
        )
    }

    /// Prints the line to stderr if `interval` has passed since the last print (or nothing
    /// was printed yet). Returns whether it printed.
    pub fn update(&mut self, reached: f64) -> bool {
        if !self.enabled {
            return false;
        }
        let now = Instant::now();
        if let Some(last) = self.last {
            if now.duration_since(last) < self.interval {
                return false;
            }
        }
        self.last = Some(now);
        eprintln!("{}", self.message(reached, now.duration_since(self.start)));
        true
    }
}

/// `h:mm:ss` or `m:ss` or `12.3 s`.
fn format_duration(secs: f64) -> String {
    if !secs.is_finite() {
        return "?".into();
    }
    if secs < 60.0 {
        return format!("{secs:.1} s");
    }
    let s = secs.round() as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}:{m:02}:{s:02}")
    } else {
        format!("{m}:{s:02}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_left_is_linear_in_the_progress_measure() {
        let p = Progress::new("drained", 0.1, "eps_a", Duration::from_secs(1));
        // A quarter done after 30 s: 90 s left.
        let m = p.message(0.025, Duration::from_secs(30));
        assert!(m.contains("25.0 %"), "{m}");
        assert!(m.contains("30.0 s elapsed"), "{m}");
        assert!(m.contains("~1:30 left"), "{m}");
        assert!(p.message(0.0, Duration::from_secs(3)).contains("unknown"));
    }

    #[test]
    fn a_resumed_run_estimates_the_time_left_from_the_progress_since_it_resumed() {
        // Resumed at 60 %, at 70 % after 10 s: 30 % left at 10 % per 10 s.
        let p = Progress::new("drained", 0.15, "eps_a", Duration::from_secs(1)).starting_from(0.09);
        let m = p.message(0.105, Duration::from_secs(10));
        assert!(m.contains("70.0 %"), "{m}");
        assert!(m.contains("~30.0 s left"), "{m}");
        assert!(p.message(0.09, Duration::from_secs(3)).contains("unknown"));
    }

    #[test]
    fn printing_is_rate_limited() {
        let mut p = Progress::new("t", 1.0, "x", Duration::from_secs(3600));
        assert!(p.update(0.1));
        assert!(!p.update(0.2), "second line within the interval");
        assert!(!Progress::silent().update(0.5));
    }
}
