//! Saved samples read back from damaged or hand-edited files: every inconsistency is an
//! error on load, never a panic later (proptest over mutations of a real sample file).

use boundary_conditions::BoundaryKind;
use proptest::prelude::*;
use serde_json::Value;
use std::sync::OnceLock;
use triaxial::*;

/// A small rigid-box sample as JSON text.
fn saved() -> &'static (String, usize) {
    static S: OnceLock<(String, usize)> = OnceLock::new();
    S.get_or_init(|| {
        let shape = SpecimenShape::Box {
            width_x: 0.03,
            width_y: 0.03,
            height: 0.045,
        };
        let mut spec = SampleSpec::new(BoundaryKind::RigidBox, shape, 60, 100e3);
        spec.shear_law = spec.shear_law.with_rolling_friction(0.0);
        let s = prepare(&spec).unwrap();
        let n = s.world.particles().len();
        (serde_json::to_string(&s).unwrap(), n)
    })
}

const ARRAYS: [&str; 11] = [
    "id",
    "position",
    "velocity",
    "angular_velocity",
    "force",
    "torque",
    "radius",
    "mass",
    "inertia",
    "fixed",
    "prescribed_velocity",
];

/// One way a file can be damaged.
#[derive(Debug, Clone)]
enum Mutation {
    /// A particle array loses entries at its end.
    ShortArray { array: usize, lose: usize },
    /// A contact-list entry names a grain that does not exist.
    PairOutOfRange {
        pair: usize,
        second: bool,
        beyond: u64,
    },
    /// A radius or mass not finite and > 0.
    BadScalar {
        mass: bool,
        particle: usize,
        value: f64,
    },
    /// A contact-list offset table loses entries.
    ShortOffsets { j: bool, lose: usize },
    /// A table of one entry per pair loses its last.
    ShortPairTable { history: bool },
    /// The file is cut off.
    Truncated { fraction: f64 },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0..ARRAYS.len(), 1usize..5).prop_map(|(array, lose)| Mutation::ShortArray { array, lose }),
        (any::<usize>(), any::<bool>(), 0u64..1_000_000).prop_map(|(pair, second, beyond)| {
            Mutation::PairOutOfRange {
                pair,
                second,
                beyond,
            }
        }),
        (
            any::<bool>(),
            any::<usize>(),
            prop_oneof![Just(0.0), Just(-1e-3), -1e3..0.0f64]
        )
            .prop_map(|(mass, particle, value)| Mutation::BadScalar {
                mass,
                particle,
                value
            }),
        (any::<bool>(), 1usize..5).prop_map(|(j, lose)| Mutation::ShortOffsets { j, lose }),
        any::<bool>().prop_map(|history| Mutation::ShortPairTable { history }),
        (0.0..0.999f64).prop_map(|fraction| Mutation::Truncated { fraction }),
    ]
}

fn apply(text: &str, n: usize, m: &Mutation) -> String {
    if let Mutation::Truncated { fraction } = m {
        return text[..(text.len() as f64 * fraction) as usize].to_string();
    }
    let mut v: Value = serde_json::from_str(text).unwrap();
    let w = &mut v["world"];
    match *m {
        Mutation::ShortArray { array, lose } => {
            let a = w["particles"][ARRAYS[array]].as_array_mut().unwrap();
            a.truncate(a.len() - lose);
        }
        Mutation::PairOutOfRange {
            pair,
            second,
            beyond,
        } => {
            let pairs = w["pairs"].as_array_mut().unwrap();
            let k = pair % pairs.len();
            pairs[k][if second { "j" } else { "i" }] = Value::from(n as u64 + beyond);
        }
        Mutation::BadScalar {
            mass,
            particle,
            value,
        } => {
            let a = w["particles"][if mass { "mass" } else { "radius" }]
                .as_array_mut()
                .unwrap();
            a[particle % n] = Value::from(value);
        }
        Mutation::ShortOffsets { j, lose } => {
            let a = w[if j { "j_start" } else { "i_start" }]
                .as_array_mut()
                .unwrap();
            a.truncate(a.len().saturating_sub(lose));
        }
        Mutation::ShortPairTable { history } => {
            let a = w[if history { "history" } else { "j_list" }]
                .as_array_mut()
                .unwrap();
            a.pop();
        }
        Mutation::Truncated { .. } => unreachable!(),
    }
    serde_json::to_string(&v).unwrap()
}

#[test]
fn the_saved_sample_itself_loads() {
    let (text, _) = saved();
    let path = std::env::temp_dir().join(format!("triaxial-load-ok-{}.json", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let s = PreparedSample::load(&path).unwrap();
    assert_eq!(serde_json::to_string(&s).unwrap(), *text);
    std::fs::remove_file(&path).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn a_damaged_sample_file_is_an_error_on_load_never_a_panic(m in mutation()) {
        let (text, n) = saved();
        let damaged = apply(text, *n, &m);
        let path = std::env::temp_dir().join(format!(
            "triaxial-load-{}-{:x}.json",
            std::process::id(),
            damaged.len()
        ));
        std::fs::write(&path, &damaged).unwrap();
        let r = PreparedSample::load(&path);
        std::fs::remove_file(&path).unwrap();
        match r {
            Ok(_) => prop_assert!(false, "{m:?} was accepted"),
            Err(e) => {
                let text = e.to_string();
                prop_assert!(!text.is_empty());
            }
        }
    }
}
