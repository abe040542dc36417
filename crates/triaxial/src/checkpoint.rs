//! Long tests that survive their process: records streamed to CSV as they are made, and
//! checkpoints a killed test resumes from to the same bits.
//!
//! [`PreparedSample::run_monotonic_with`] and [`PreparedSample::run_cyclic_with`] run a test
//! like [`PreparedSample::run_monotonic`] (same records, same bits) and, as [`RunOptions`]
//! asks:
//! - append every record to a CSV file the moment it is made (flushed), so a run stopped by
//!   an error, a kill or a power cut leaves every record up to the stop; at the end the file
//!   is rewritten whole (temporary file renamed into place) with the stop reason in its
//!   header, and after an error the stream ends with a `# stopped by error:` line;
//! - write a [`Checkpoint`] (the world, the boundary, the protocol's own state, the test
//!   configuration and the sample's spec) every N records or M seconds of wall time,
//!   always to a temporary file renamed into place, so a kill while it is written leaves
//!   the previous one.
//!
//! [`Checkpoint::load`] then [`Checkpoint::resume`] continue the test from the last
//! checkpoint: the resumed run's records, result and final state are **bitwise identical**
//! to the uninterrupted run's (tested by killing a running test with SIGKILL, on the rigid
//! box, the periodic cell and the membrane, drained, undrained and cyclic:
//! `crates/triaxial/tests/resume.rs`), and its CSV is the uninterrupted run's CSV.
//! Writing checkpoints reads the state and changes nothing in it, so a run's bits do not
//! depend on when (or whether) checkpoints were written.
//!
//! Cost: a checkpoint is the sample file plus the records, about the size of the saved
//! sample, and takes a fraction of a second to write even at paper scale (measured:
//! docs/performance.md, "Checkpoint and resume"); the examples write one every 10 minutes
//! by default.
//!
//! ```no_run
//! use std::path::PathBuf;
//! use triaxial::checkpoint::{Checkpoint, CheckpointConfig, RunOptions};
//! use triaxial::{MonotonicConfig, PreparedSample};
//!
//! let sample = PreparedSample::load("out/samples/rigid_box.json".as_ref())?;
//! let opts = RunOptions {
//!     csv: Some(PathBuf::from("out/run.csv")),
//!     checkpoint: Some(CheckpointConfig::every_minutes("out/run.checkpoint.json", 10.0)),
//!     ..RunOptions::default()
//! };
//! let cfg = MonotonicConfig::drained(400e3, 0.05, 0.15);
//! let result = match Checkpoint::load("out/run.checkpoint.json".as_ref()) {
//!     Ok(cp) => cp.resume(&opts)?,              // killed before: go on from the checkpoint
//!     Err(_) => sample.run_monotonic_with(&cfg, &opts)?,
//! };
//! println!("{} records, stop {:?}", result.records.len(), result.stop);
//! # Ok::<(), triaxial::TriaxialError>(())
//! ```

use crate::error::{io_err, Result, TriaxialError};
use crate::files::write_atomic;
use crate::protocol::{CyclicConfig, MonotonicConfig, Observer, ProtocolState, StateRef};
use crate::record::{csv_row, Record};
use crate::sample::{Law, PreparationReport, PreparedSample, SampleBoundary, SampleSpec};
use crate::TestResult;
use dem_core::World;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The test a checkpoint belongs to, with its whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TestPlan {
    /// [`crate::run_monotonic`].
    Monotonic(MonotonicConfig),
    /// [`crate::run_cyclic`].
    Cyclic(CyclicConfig),
}

/// When to write checkpoints, and where.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointConfig {
    /// The checkpoint file (JSON; replaced by each new checkpoint).
    pub path: PathBuf,
    /// Write one every this many records (0: not by count).
    pub every_records: u64,
    /// Write one when this much wall time \[s\] has passed since the last one (or the start)
    /// at a record (0: not by time).
    pub every_seconds: f64,
    /// Remove the file when the test ends (default true: a finished test has nothing to
    /// resume).
    pub remove_when_done: bool,
}

impl CheckpointConfig {
    /// A checkpoint at `path` every `minutes` of wall time.
    pub fn every_minutes(path: impl Into<PathBuf>, minutes: f64) -> Self {
        Self {
            path: path.into(),
            every_records: 0,
            every_seconds: 60.0 * minutes,
            remove_when_done: true,
        }
    }

    /// A checkpoint at `path` every `records` records.
    pub fn every_records(path: impl Into<PathBuf>, records: u64) -> Self {
        Self {
            path: path.into(),
            every_records: records,
            every_seconds: 0.0,
            remove_when_done: true,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.every_seconds.is_finite() && self.every_seconds >= 0.0) {
            return Err(TriaxialError::InvalidParameter {
                name: "checkpoint.every_seconds",
                value: self.every_seconds,
                reason: "must be finite and >= 0 [s] (0: not by time)",
            });
        }
        if self.every_records == 0 && self.every_seconds == 0.0 {
            return Err(TriaxialError::InvalidParameter {
                name: "checkpoint.every_records / checkpoint.every_seconds",
                value: 0.0,
                reason: "one of them must be > 0 (or give no checkpoint at all)",
            });
        }
        crate::files::check_writable_parent(&self.path)
    }
}

/// What a test writes while it runs (all optional; the default writes nothing and the run
/// is [`PreparedSample::run_monotonic`]).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stream the records to this CSV file ([`crate::to_csv`] format), flushed at each
    /// record; rewritten whole at the end with the stop reason in its header.
    pub csv: Option<PathBuf>,
    /// `#` comment lines of that CSV's header.
    pub csv_comments: Vec<String>,
    /// Checkpoints.
    pub checkpoint: Option<CheckpointConfig>,
    /// A label kept in each checkpoint (the examples name the test with it, so `--resume`
    /// knows which of their tests a checkpoint continues).
    pub label: String,
    /// Save the sample as it is at the end of the test (world and boundary after the last
    /// step, the spec and preparation report unchanged) to this file, a
    /// [`PreparedSample`] file: another test can continue from the sheared state, and a
    /// resumed test's file equals the uninterrupted test's byte for byte.
    pub final_sample: Option<PathBuf>,
}

impl RunOptions {
    /// Checks that every file asked for can be written, before any work.
    ///
    /// Errors: [`TriaxialError::Io`] naming a folder that cannot be created or written;
    /// [`TriaxialError::InvalidParameter`] for a checkpoint interval.
    pub fn validate(&self) -> Result<()> {
        if let Some(c) = &self.csv {
            crate::files::check_writable_parent(c)?;
        }
        if let Some(c) = &self.checkpoint {
            c.validate()?;
        }
        if let Some(f) = &self.final_sample {
            crate::files::check_writable_parent(f)?;
        }
        Ok(())
    }
}

/// A running test saved between two steps: everything it needs to continue to the same
/// bits ([module docs](self)). Written by the `*_with` runs of [`PreparedSample`]; read with
/// [`Checkpoint::load`], which checks it for consistency.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    format: u32,
    label: String,
    csv_comments: Vec<String>,
    plan: TestPlan,
    spec: SampleSpec,
    report: PreparationReport,
    world: World<Law>,
    boundary: SampleBoundary,
    state: ProtocolState,
}

/// The checkpoint format this version writes and reads.
const FORMAT: u32 = 1;

/// A borrowed [`Checkpoint`], written without copying the world.
#[derive(Serialize)]
struct CheckpointRef<'a> {
    format: u32,
    label: &'a str,
    csv_comments: &'a [String],
    plan: &'a TestPlan,
    spec: &'a SampleSpec,
    report: &'a PreparationReport,
    world: &'a World<Law>,
    boundary: &'a SampleBoundary,
    state: StateRef<'a>,
}

impl Checkpoint {
    /// Reads and checks a checkpoint: its format, then the consistency of the world
    /// ([`PreparedSample::validate`]: array lengths, pair indices, finite state).
    ///
    /// Errors: [`TriaxialError::Io`], [`TriaxialError::Parse`] (not a checkpoint, or
    /// truncated), [`TriaxialError::Checkpoint`] (another format, inconsistent state).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        let cp: Checkpoint = serde_json::from_str(&text).map_err(|e| TriaxialError::Parse {
            line: e.line(),
            reason: format!("{}: not a checkpoint of this version ({e})", path.display()),
        })?;
        let bad = |reason: String| TriaxialError::Checkpoint {
            path: path.display().to_string(),
            reason,
        };
        if cp.format != FORMAT {
            return Err(bad(format!(
                "format {} (this version reads {FORMAT})",
                cp.format
            )));
        }
        crate::sample::validate_state(&cp.world, &cp.boundary).map_err(|e| bad(e.to_string()))?;
        Ok(cp)
    }

    /// The label the run was given ([`RunOptions::label`]).
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The CSV comments of the run that wrote it ([`RunOptions::csv_comments`]).
    pub fn csv_comments(&self) -> &[String] {
        &self.csv_comments
    }

    /// The test and its configuration.
    pub fn plan(&self) -> &TestPlan {
        &self.plan
    }

    /// The spec of the sample under test.
    pub fn spec(&self) -> &SampleSpec {
        &self.spec
    }

    /// What the sample's preparation reached.
    pub fn report(&self) -> &PreparationReport {
        &self.report
    }

    /// The records made up to the checkpoint.
    pub fn records(&self) -> &[Record] {
        self.state.records()
    }

    /// The world's step count at the checkpoint.
    pub fn step(&self) -> u64 {
        self.world.step_count()
    }

    /// Continues the test to its end, writing as `opts` asks (its CSV gets the
    /// checkpoint's records first; later checkpoints replace the file). The records,
    /// result and final state are those of the run that was never stopped.
    ///
    /// Errors: as the test's run function.
    pub fn resume(self, opts: &RunOptions) -> Result<TestResult> {
        opts.validate()?;
        let Checkpoint {
            plan,
            spec,
            report,
            mut world,
            mut boundary,
            state,
            ..
        } = self;
        let ctx = Context {
            plan: &plan,
            spec: &spec,
            report: &report,
        };
        drive(&mut world, &mut boundary, ctx, opts, Some(state))
    }
}

/// What a checkpoint holds beside the moving state.
#[derive(Clone, Copy)]
struct Context<'a> {
    plan: &'a TestPlan,
    spec: &'a SampleSpec,
    report: &'a PreparationReport,
}

fn drive(
    world: &mut World<Law>,
    boundary: &mut SampleBoundary,
    ctx: Context<'_>,
    opts: &RunOptions,
    state: Option<ProtocolState>,
) -> Result<TestResult> {
    let mut sink = Sink::new(ctx, opts, state.as_ref().map_or(&[], |s| s.records()))?;
    let out = match (ctx.plan, state) {
        (TestPlan::Monotonic(cfg), None) => {
            crate::protocol::monotonic(world, boundary, cfg, &mut sink, None)
        }
        (TestPlan::Monotonic(cfg), Some(ProtocolState::Monotonic(s))) => {
            crate::protocol::monotonic(world, boundary, cfg, &mut sink, Some(s))
        }
        (TestPlan::Cyclic(cfg), None) => {
            crate::protocol::cyclic(world, boundary, cfg, &mut sink, None)
        }
        (TestPlan::Cyclic(cfg), Some(ProtocolState::Cyclic(s))) => {
            crate::protocol::cyclic(world, boundary, cfg, &mut sink, Some(s))
        }
        _ => {
            return Err(TriaxialError::Checkpoint {
                path: String::new(),
                reason: "the protocol state is not that of the checkpoint's test".into(),
            })
        }
    };
    let out = sink.finish(opts, out)?;
    if let Some(path) = &opts.final_sample {
        let s = SampleRef {
            spec: ctx.spec,
            world,
            boundary,
            report: ctx.report,
        };
        let text = serde_json::to_string(&s).map_err(|e| TriaxialError::Parse {
            line: 0,
            reason: format!("final sample: {e}"),
        })?;
        write_atomic(path, text.as_bytes())?;
    }
    Ok(out)
}

/// A borrowed [`PreparedSample`] (the same fields, so it loads as one).
#[derive(Serialize)]
struct SampleRef<'a> {
    spec: &'a SampleSpec,
    world: &'a World<Law>,
    boundary: &'a SampleBoundary,
    report: &'a PreparationReport,
}

/// The observer of a `*_with` run: the CSV stream and the checkpoints.
struct Sink<'a> {
    ctx: Context<'a>,
    label: &'a str,
    csv_comments: &'a [String],
    csv: Option<(PathBuf, std::io::BufWriter<std::fs::File>)>,
    checkpoint: Option<&'a CheckpointConfig>,
    records_since: u64,
    since: Instant,
}

impl<'a> Sink<'a> {
    fn new(ctx: Context<'a>, opts: &'a RunOptions, done: &[Record]) -> Result<Self> {
        let csv = match &opts.csv {
            None => None,
            Some(path) => {
                crate::files::check_writable_parent(path)?;
                let f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
                let mut w = std::io::BufWriter::new(f);
                let mut comments = opts.csv_comments.clone();
                comments.push(
                    "running: records are appended as they are made; the header is rewritten at the end"
                        .into(),
                );
                // The header and the records a resumed state already holds.
                w.write_all(crate::to_csv(done, &comments).as_bytes())
                    .and_then(|_| w.flush())
                    .map_err(|e| io_err(path, e))?;
                Some((path.clone(), w))
            }
        };
        Ok(Self {
            ctx,
            label: &opts.label,
            csv_comments: &opts.csv_comments,
            csv,
            checkpoint: opts.checkpoint.as_ref(),
            records_since: 0,
            since: Instant::now(),
        })
    }

    /// The final CSV (whole, renamed into place) or, after an error, the stream's last
    /// line; the checkpoint removed after a finished test.
    fn finish(mut self, opts: &RunOptions, out: Result<TestResult>) -> Result<TestResult> {
        match (&out, self.csv.take()) {
            (Ok(r), Some((path, w))) => {
                drop(w);
                let mut comments = opts.csv_comments.clone();
                comments.push(format!("stop: {:?}", r.stop));
                crate::write_csv_file(&path, &r.records, &comments)?;
            }
            (Err(e), Some((path, mut w))) => {
                let line = format!("# stopped by error: {}\n", e.root());
                w.write_all(line.as_bytes())
                    .and_then(|_| w.flush())
                    .map_err(|e| io_err(&path, e))?;
            }
            (_, None) => {}
        }
        if let (Ok(_), Some(c)) = (&out, self.checkpoint) {
            if c.remove_when_done && c.path.exists() {
                std::fs::remove_file(&c.path).map_err(|e| io_err(&c.path, e))?;
            }
        }
        out
    }
}

impl Observer<Law, SampleBoundary> for Sink<'_> {
    fn record(&mut self, r: &Record) -> Result<()> {
        self.records_since += 1;
        if let Some((path, w)) = &mut self.csv {
            w.write_all(csv_row(r).as_bytes())
                .and_then(|_| w.flush())
                .map_err(|e| io_err(path, e))?;
        }
        Ok(())
    }

    fn between(
        &mut self,
        world: &World<Law>,
        boundary: &SampleBoundary,
        state: StateRef<'_>,
    ) -> Result<()> {
        let Some(c) = self.checkpoint else {
            return Ok(());
        };
        let by_count = c.every_records > 0 && self.records_since >= c.every_records;
        let by_time =
            c.every_seconds > 0.0 && self.since.elapsed().as_secs_f64() >= c.every_seconds;
        if !(by_count || by_time) {
            return Ok(());
        }
        let cp = CheckpointRef {
            format: FORMAT,
            label: self.label,
            csv_comments: self.csv_comments,
            plan: self.ctx.plan,
            spec: self.ctx.spec,
            report: self.ctx.report,
            world,
            boundary,
            state,
        };
        let text = serde_json::to_string(&cp).map_err(|e| TriaxialError::Parse {
            line: 0,
            reason: format!("checkpoint: {e}"),
        })?;
        write_atomic(&c.path, text.as_bytes())?;
        self.records_since = 0;
        self.since = Instant::now();
        Ok(())
    }
}

impl PreparedSample {
    /// [`PreparedSample::run_monotonic`] with its records streamed to CSV and checkpoints
    /// written as `opts` asks ([module docs](self)); the same records and result.
    ///
    /// Errors: those of [`crate::run_monotonic`]; [`TriaxialError::Io`] for an output that
    /// cannot be written (checked before the first step).
    pub fn run_monotonic_with(
        &self,
        cfg: &MonotonicConfig,
        opts: &RunOptions,
    ) -> Result<TestResult> {
        self.run_with(&TestPlan::Monotonic(cfg.clone()), opts)
    }

    /// [`PreparedSample::run_cyclic`] with its records streamed and checkpoints written as
    /// `opts` asks. Errors: as [`PreparedSample::run_monotonic_with`].
    pub fn run_cyclic_with(&self, cfg: &CyclicConfig, opts: &RunOptions) -> Result<TestResult> {
        self.run_with(&TestPlan::Cyclic(cfg.clone()), opts)
    }

    /// Runs the test `plan` on a copy of this sample, writing as `opts` asks
    /// ([`PreparedSample::run_monotonic_with`], [`PreparedSample::run_cyclic_with`]).
    pub fn run_with(&self, plan: &TestPlan, opts: &RunOptions) -> Result<TestResult> {
        opts.validate()?;
        match plan {
            TestPlan::Monotonic(c) => {
                self.check_cell_pressure(c.cell_pressure, c.other_cell_pressure)?
            }
            TestPlan::Cyclic(c) => {
                self.check_cell_pressure(c.cell_pressure, c.other_cell_pressure)?
            }
        }
        let mut world = self.world.clone();
        let mut b = self.boundary.clone();
        let ctx = Context {
            plan,
            spec: &self.spec,
            report: &self.report,
        };
        drive(&mut world, &mut b, ctx, opts, None)
    }
}
