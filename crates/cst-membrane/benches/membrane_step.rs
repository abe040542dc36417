//! Cost of one membrane step (internal forces + follower pressure + external forces +
//! central-difference update + stability and divergence checks) on the triaxial cylinder
//! (R = 0.1 m, H = 0.3 m, latex defaults) of about 2,000, 10,000 and 50,000 triangles,
//! with 1 and 2 rayon threads.
//!
//! Run: `cargo bench -p cst-membrane --bench membrane_step`
//! (the groups are configured short: 10 samples, 1 s warm-up, 3 s measurement).
//!
//! Two groups: `membrane_step` measures wall-clock time (1 and 2 threads);
//! `membrane_step_cpu` measures the process CPU time (user + system, from
//! `/proc/self/stat`, 10 ms ticks; flat sampling keeps each sample at hundreds of ms) with
//! 1 thread. On a shared machine the CPU time does not count the time spent waiting for a
//! core, so it stays meaningful when other jobs load the machine; wall-clock does not.

// criterion_group! generates an undocumented pub fn.
#![allow(missing_docs)]

use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{
    criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneConfig};
use nalgebra::Vector3;

/// splitmix64: a seeded generator for the external forces (no extra dependency).
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

fn setup(n_circ: usize) -> (Membrane, Vec<Vector3<f64>>, f64) {
    let c = cylinder(&CylinderSpec::square_cells(0.1, 0.3, 0.0, n_circ)).expect("valid spec");
    let cfg = MembraneConfig {
        damping: 100.0,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(c.mesh, cfg).expect("valid config");
    m.set_pressure(1e3).expect("finite");
    m.prescribe_velocity(&c.bottom_ring, Vector3::zeros())
        .expect("ring nodes exist");
    m.prescribe_velocity(&c.top_ring, Vector3::zeros())
        .expect("ring nodes exist");
    let mut seed = 42u64;
    let ext = (0..m.n_nodes())
        .map(|_| {
            Vector3::new(
                splitmix(&mut seed),
                splitmix(&mut seed),
                splitmix(&mut seed),
            ) * 1e-6
        })
        .collect();
    let dt = 0.5 * m.critical_time_step().dt;
    (m, ext, dt)
}

/// Process CPU time (utime + stime) in seconds, from `/proc/self/stat`, assuming the
/// Linux USER_HZ of 100 ticks per second. NaN where unavailable.
fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let Some(rest) = stat.rfind(')').map(|i| &stat[i + 2..]) else {
        return f64::NAN;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| fields.get(k).and_then(|f| f.parse::<f64>().ok());
    match (tick(11), tick(12)) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => f64::NAN,
    }
}

/// Criterion measurement of process CPU time, in nanoseconds.
struct CpuTime;

struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns (cpu)")
        } else if typical < 1e6 {
            (1e-3, "us (cpu)")
        } else {
            (1e-6, "ms (cpu)")
        };
        for v in values {
            *v *= factor;
        }
        unit
    }

    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        // Report CPU ns per element (triangle).
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n,
        } as f64;
        for v in values {
            *v /= n;
        }
        "ns (cpu)/triangle"
    }

    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for CpuTime {
    type Intermediate = f64;
    type Value = f64;

    fn start(&self) -> f64 {
        process_cpu_seconds()
    }

    fn end(&self, start: f64) -> f64 {
        (process_cpu_seconds() - start) * 1e9
    }

    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }

    fn zero(&self) -> f64 {
        0.0
    }

    fn to_f64(&self, v: &f64) -> f64 {
        *v
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

fn bench_step_cpu(c: &mut Criterion<CpuTime>) {
    let mut group = c.benchmark_group("membrane_step_cpu");
    group.sampling_mode(SamplingMode::Flat);
    for n_circ in [46usize, 102, 228] {
        let (mut m, ext, dt) = setup(n_circ);
        let tris = m.n_triangles();
        group.throughput(Throughput::Elements(tris as u64));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("thread pool");
        group.bench_with_input(BenchmarkId::new("1thr", tris), &tris, |b, _| {
            pool.install(|| {
                b.iter(|| m.step(dt, &ext).expect("stable step"));
            })
        });
    }
    group.finish();
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("membrane_step");
    for n_circ in [46usize, 102, 228] {
        for threads in [1usize, 2] {
            let (mut m, ext, dt) = setup(n_circ);
            let tris = m.n_triangles();
            group.throughput(Throughput::Elements(tris as u64));
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            group.bench_with_input(
                BenchmarkId::new(format!("{threads}thr"), tris),
                &tris,
                |b, _| {
                    pool.install(|| {
                        b.iter(|| m.step(dt, &ext).expect("stable step"));
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = bench_step
}
criterion_group! {
    name = benches_cpu;
    config = Criterion::default()
        .with_measurement(CpuTime)
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = bench_step_cpu
}
criterion_main!(benches, benches_cpu);
