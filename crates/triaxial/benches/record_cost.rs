//! Cost of recording (design §13 knob "record/strain-fit interval"): 200 drained steps on a
//! seeded 300-grain periodic sample, with a record every 200 steps or every step, and a
//! strain fit every 10 steps or every step.
//!
//! `cargo bench -p triaxial --bench record_cost -- --warm-up-time 1 --measurement-time 3`

use boundary_conditions::BoundaryKind;
use criterion::{criterion_main, Criterion};
use triaxial::{prepare, MonotonicConfig, SampleSpec, SpecimenShape};

fn bench(c: &mut Criterion) {
    let shape = SpecimenShape::Box {
        width_x: 0.04,
        width_y: 0.04,
        height: 0.06,
    };
    let mut spec = SampleSpec::new(BoundaryKind::PeriodicCell, shape, 300, 100e3);
    spec.preparation_friction = 0.3;
    spec.shear_law = spec.shear_law.with_friction(0.5);
    spec.shear_law = spec.shear_law.with_rolling_friction(0.0);
    spec.seed = 3;
    let sample = prepare(&spec).expect("sample");
    let mut group = c.benchmark_group("drained_200_steps_300_grains");
    group.sample_size(10);
    for (name, record, fit) in [
        ("record_every_200_fit_every_10", 200, 10),
        ("record_every_200_fit_every_1", 200, 1),
        ("record_every_1_fit_every_10", 1, 10),
    ] {
        let mut cfg = MonotonicConfig::drained(100e3, 0.5, 0.9);
        cfg.quasi_static.max_inertia_number = 1.0;
        cfg.records.interval = record;
        cfg.records.fit_interval = fit;
        cfg.max_steps = 200;
        group.bench_function(name, |b| {
            b.iter(|| {
                // The step budget ends the run after 200 steps (reported as an error).
                let r = sample.run_monotonic(&cfg);
                assert!(matches!(r, Err(triaxial::TriaxialError::StepBudget { .. })));
            })
        });
    }
    group.finish();
}

// criterion's macro defines an undocumented function.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::bench);
}
criterion_main!(group::benches);
