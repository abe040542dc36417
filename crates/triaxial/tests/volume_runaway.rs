//! The drained test's volume-runaway check (`triaxial::membrane::volume_runaway`) over
//! random monotonic volume curves: silent while the volume moves at most a few times the
//! axial strain, and it finds a fold injected anywhere, at its start.

use proptest::prelude::*;
use triaxial::membrane::{volume_runaway, VOLUME_RUNAWAY_RATIO, VOLUME_RUNAWAY_WINDOW};

/// A monotonic test's axial strains (increments 0.02-0.2 %) and a volume curve whose
/// increments are `slope` times the axial ones, each slope in [-3, 3] (dilating or
/// contracting, as fast as a membrane's seating).
fn curve() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    prop::collection::vec((2e-4f64..2e-3, -3.0f64..3.0), 20..200).prop_map(|steps| {
        let (mut a, mut v) = (vec![0.0], vec![0.0]);
        for (da, slope) in steps {
            a.push(a.last().unwrap() + da);
            v.push(v.last().unwrap() + slope * da);
        }
        (a, v)
    })
}

proptest! {
    #[test]
    fn a_volume_that_moves_at_most_three_times_the_axial_strain_is_not_a_runaway(
        (a, v) in curve()
    ) {
        prop_assert!(volume_runaway(&a, &v).is_none());
    }

    #[test]
    fn a_fold_injected_anywhere_is_found_where_it_starts(
        (a, v) in curve(),
        at in 0.0f64..1.0,
        slope in 15.0f64..200.0,
    ) {
        let end = *a.last().unwrap();
        prop_assume!(end > 3.0 * VOLUME_RUNAWAY_WINDOW);
        // The fold starts at `start` and runs to the end, at `slope` times the axial strain.
        let start = at * (end - 2.0 * VOLUME_RUNAWAY_WINDOW);
        let folded: Vec<f64> = a
            .iter()
            .zip(&v)
            .map(|(e, v)| v + slope * (e - start).max(0.0))
            .collect();
        let r = volume_runaway(&a, &folded).expect("the fold is found");
        prop_assert!(r.ratio > VOLUME_RUNAWAY_RATIO);
        // Its first window over the limit reaches into the fold and starts before its end.
        prop_assert!(r.to_axial_strain > start, "{r:?} start {start}");
        prop_assert!(r.from_axial_strain <= start + VOLUME_RUNAWAY_WINDOW, "{r:?} start {start}");
    }
}
