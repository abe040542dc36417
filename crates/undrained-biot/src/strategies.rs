//! proptest strategies for pore-pressure inputs, reusable by other crates' tests
//! (enable the `proptest` feature).

use proptest::prelude::*;

use crate::fluid::{ConstantModulus, QuasiSaturated, QuasiSaturatedConfig};

/// Porosity n \[-\] of a sand sample, uniform in \[0.2, 0.6\].
pub fn porosity() -> impl Strategy<Value = f64> {
    0.2f64..0.6
}

/// One volumetric strain increment \[-\] of a DEM step or record interval, in \[-1e-4, 1e-4\]
/// (either sign: contraction positive).
pub fn strain_increment() -> impl Strategy<Value = f64> {
    -1e-4f64..1e-4
}

/// A sequence of `len` strain increments (see [`strain_increment`]).
pub fn strain_increments(len: std::ops::Range<usize>) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(strain_increment(), len)
}

/// A constant fluid law with K_f log-uniform in \[1e6, 1e10\] Pa.
pub fn constant_modulus() -> impl Strategy<Value = ConstantModulus> {
    (6.0f64..10.0).prop_map(|e| {
        ConstantModulus::new(10f64.powf(e)).expect("10^6..10^10 Pa is a valid modulus")
    })
}

/// A quasi-saturated law: S_r0 in \[0.8, 1\], K_w in \[2e9, 2.3e9\] Pa, reference pressure in
/// \[5e4, 1e6\] Pa absolute, Henry coefficient 0 or in \[0, 0.03\].
pub fn quasi_saturated() -> impl Strategy<Value = QuasiSaturated> {
    (
        0.8f64..=1.0,
        2.0e9f64..2.3e9,
        5.0e4f64..1.0e6,
        prop_oneof![Just(0.0), 0.0f64..0.03],
    )
        .prop_map(|(s, kw, pr, h)| {
            QuasiSaturated::new(QuasiSaturatedConfig {
                water_bulk_modulus: kw,
                saturation: s,
                reference_pressure: pr,
                henry_coefficient: h,
            })
            .expect("the strategy's ranges are valid parameters")
        })
}
