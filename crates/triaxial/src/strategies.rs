//! proptest strategies for other crates' tests: random [`Record`] rows (including NaN,
//! infinities and signed zeros) for anything that reads or writes records.

use crate::record::{Record, COLUMNS};
use proptest::prelude::*;

/// Any `f64`, with NaN, +inf, -0.0 and ordinary magnitudes over-represented.
pub fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-0.0),
        2 => -1e6..1e6f64,
    ]
}

/// A record with every field drawn from [`any_value`] and any step.
pub fn record() -> impl Strategy<Value = Record> {
    (
        any::<u64>(),
        prop::collection::vec(any_value(), COLUMNS.len() - 1),
    )
        .prop_map(|(s, v)| Record::from_values(s, &v))
}
