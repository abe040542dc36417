//! The same bits in every build profile: a preparation and a short drained test on each
//! boundary, reduced to a digest of their records, equal recorded digests. `cargo test`
//! runs this in the dev profile and `.ci/run` again with `--release` (thin LTO, one codegen
//! unit), so an operation whose bits depend on the optimisation (as `powi` did: folded at
//! compile time to the correctly rounded power, multiplied out at run time) fails here.
//!
//! When a change alters results on purpose, the digests change in both profiles alike:
//! print them with `cargo test -p triaxial --test profiles -- --nocapture`, check that the
//! release build prints the same, and record the new values.

use boundary_conditions::BoundaryKind;
use triaxial::*;

const P0: f64 = 100e3;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn digest(kind: BoundaryKind, n: usize) -> u64 {
    let shape = match kind {
        BoundaryKind::FlexibleMembrane => SpecimenShape::Cylinder {
            diameter: 0.04,
            height: 0.06,
        },
        _ => SpecimenShape::Box {
            width_x: 0.04,
            width_y: 0.04,
            height: 0.06,
        },
    };
    let mut spec = SampleSpec::new(kind, shape, n, P0);
    spec.preparation_friction = 0.3;
    spec.shear_law = spec.shear_law.with_friction(0.5);
    spec.shear_law = spec.shear_law.with_rolling_friction(0.1);
    spec.seed = 17;
    let s = prepare(&spec).unwrap();
    let p = s.world.particles();
    let d = p.mean_diameter();
    let mut c = MonotonicConfig::drained(P0, 1e-3 / (d * (2650.0f64 / P0).sqrt()), 0.003);
    c.records.interval = 100;
    c.quasi_static.max_inertia_number = 1e-2;
    let r = s.run_monotonic(&c).unwrap();
    let h = fnv1a(to_csv(&r.records, &[]).as_bytes());
    println!(
        "{kind:?}: {} records, digest {h:016x} ({} profile)",
        r.records.len(),
        if cfg!(debug_assertions) {
            "dev"
        } else {
            "release"
        }
    );
    h
}

#[test]
fn preparation_and_shearing_give_the_recorded_bits_in_every_build_profile() {
    let got = [
        digest(BoundaryKind::RigidBox, 150),
        digest(BoundaryKind::PeriodicCell, 200),
        digest(BoundaryKind::FlexibleMembrane, 150),
    ];
    let recorded: [u64; 3] = [0x6abe428f1fd360c1, 0xbade635d767de543, 0xad3f17d18ca6d47d];
    assert_eq!(
        got.map(|h| format!("{h:016x}")),
        recorded.map(|h| format!("{h:016x}"))
    );
}
