//! Typed record rows (design §12) and their CSV form.
//!
//! # CSV format
//! One header line of `name[unit]` columns (e.g. `eps_a[-]`, `q[Pa]`, `time[s]`), then one
//! line per record, comma separated. Numbers are written with Rust's shortest round-trip
//! formatting (`{:?}` of `f64`), so [`read_csv`] gives back the same bits (tested by a
//! proptest). Non-finite values are written `NaN`, `inf`, `-inf` and read back as such.
//! Lines starting with `#` are comments (the examples put the run's settings there).

use crate::error::{io_err, Result, TriaxialError};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

macro_rules! record {
    ($( $(#[doc = $doc:literal])* $field:ident : $unit:literal ),* $(,)?) => {
        /// One record of a test (design §12): SI units, **compression positive** for every
        /// stress and strain (design §1), Z axial.
        ///
        /// Stresses `s_a`, `s_r`, `s_x`, `s_y`, `q*` and `p_eff` are **effective** stresses
        /// (what the grains carry, measured by the boundary); the total stresses are these
        /// plus `u`. In a drained test `u = 0` and the two coincide.
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct Record {
            /// World step count at the record \[-\].
            pub step: u64,
            $( $(#[doc = $doc])* pub $field: f64, )*
        }

        /// CSV columns: `(name, unit)` in file order; the first column is `step`.
        pub const COLUMNS: &[(&str, &str)] = &[("step", "-"), $( (stringify!($field), $unit), )*];

        impl Record {
            /// The floating-point fields in column order (everything but `step`).
            pub fn values(&self) -> Vec<f64> {
                vec![$( self.$field, )*]
            }

            /// A record from `step` and the floating-point fields in column order
            /// (missing trailing values are NaN).
            pub fn from_values(step: u64, v: &[f64]) -> Self {
                let mut it = v.iter().copied();
                Self {
                    step,
                    $( $field: it.next().unwrap_or(f64::NAN), )*
                }
            }
        }
    };
}

record! {
    /// Simulated time since the start of the test \[s\].
    time: "s",
    /// Time step of the world at the record \[s\].
    dt: "s",
    /// Axial strain from boundary motion `-dH/H0` \[-\] (shortening positive).
    eps_a: "-",
    /// Volumetric strain from the boundary volume `-dV/V0` \[-\] (contraction positive).
    eps_v: "-",
    /// Lateral strain along X from boundary motion `-dW_x/W_x0` \[-\].
    eps_x: "-",
    /// Lateral strain along Y from boundary motion `-dW_y/W_y0` \[-\].
    eps_y: "-",
    /// Axial strain from the particle strain fit (Eq. 9–11, integrated) \[-\].
    eps_a_fit: "-",
    /// Volumetric strain from the strain fit (trace) \[-\].
    eps_v_fit: "-",
    /// Strain matrix of the fit, component xx \[-\] (compression positive).
    strain_xx: "-",
    /// Strain matrix component xy \[-\].
    strain_xy: "-",
    /// Strain matrix component xz \[-\].
    strain_xz: "-",
    /// Strain matrix component yx \[-\].
    strain_yx: "-",
    /// Strain matrix component yy \[-\].
    strain_yy: "-",
    /// Strain matrix component yz \[-\].
    strain_yz: "-",
    /// Strain matrix component zx \[-\].
    strain_zx: "-",
    /// Strain matrix component zy \[-\].
    strain_zy: "-",
    /// Strain matrix component zz \[-\].
    strain_zz: "-",
    /// Axial effective stress, mean of the two platens \[Pa\].
    s_a: "Pa",
    /// Radial (lateral) effective stress, mean of X and Y \[Pa\].
    s_r: "Pa",
    /// Lateral effective stress along X \[Pa\].
    s_x: "Pa",
    /// Lateral effective stress along Y \[Pa\].
    s_y: "Pa",
    /// Total mean stress `p = p' + u` \[Pa\].
    p: "Pa",
    /// Mean effective stress `p' = (s_a + 2 s_r)/3` \[Pa\].
    p_eff: "Pa",
    /// Deviator `q = s_a - s_r` \[Pa\] (the same for effective and total stresses).
    q: "Pa",
    /// Deviator from the top platen stress `s_a,top - s_r` \[Pa\].
    q_top: "Pa",
    /// Deviator from the bottom platen stress `s_a,bottom - s_r` \[Pa\].
    q_bottom: "Pa",
    /// Excess pore pressure `u` \[Pa\] (> 0 when the sample tends to contract).
    u: "Pa",
    /// Pore pressure ratio `r_u = u / p'_0` \[-\].
    r_u: "-",
    /// Porosity `n` \[-\] from the boundary volume and the grain volume (membrane: the
    /// Eq. 8 volume, which includes the membrane's penetration into the surface voids).
    porosity: "-",
    /// Void ratio `e = n/(1 - n)` \[-\] of `porosity`.
    void_ratio: "-",
    /// Void ratio in the 95 % measurement sphere at the specimen's centre (design §8) \[-\]:
    /// the interior's, without the loose layer along rigid walls or the membrane's
    /// penetration. NaN from [`crate::run_monotonic`] / [`crate::run_cyclic`] on a bare
    /// boundary (the [`crate::PreparedSample`] methods measure it).
    void_ratio_sphere: "-",
    /// Coordination number `Z = 2 N_c / N` \[-\] (particle–particle contacts, rattlers included).
    z: "-",
    /// Mechanical coordination number (rattlers removed, boundary contacts count) \[-\].
    z_mech: "-",
    /// Fabric anisotropy `A = 3 (F_zz - F_rr)/(F_zz + 2 F_rr)` \[-\].
    fabric_a: "-",
    /// Inertia number `I = |d eps_a/dt| d_mean sqrt(rho/p')` \[-\] (infinite when `p' <= 0`
    /// under motion).
    inertia: "-",
    /// Kinetic energy of the particles, translational plus rotational \[J\].
    kinetic_energy: "J",
    /// Cycle number of a cyclic test (completed cycles plus the fraction of the current
    /// one); 0 for monotonic tests \[-\].
    cycle: "-",
    /// Volumetric strain of the convex hull of the grain centres `-dV_hull/V_hull0` \[-\]
    /// (contraction positive; granular-stats' `convex_hull_volume`): the grain skeleton's
    /// outline, which the membrane's sag into the surface voids does not move. Convex, so
    /// it spans a kinked or waisted outline. In a periodic cell, where the cell is the
    /// skeleton and the hull of wrapped centres would be the cell, it is `eps_v`.
    eps_v_hull: "-",
    /// Mean radial effective stress the lateral boundary exerts on the grains \[Pa\]
    /// (boundary-conditions' `lateral_stress_on_grains`): `s_r` for rigid walls and the
    /// periodic cell, which measure it on the grains; for the membrane, `s_r` (its cell
    /// pressure) plus the confinement its hoop tension adds. `s_a - s_r_grains` is the
    /// deviator the grains carry against what confines them.
    s_r_grains: "Pa",
}

/// The CSV header line (no newline): `step[-],time[s],...`.
pub fn csv_header() -> String {
    COLUMNS
        .iter()
        .map(|(n, u)| format!("{n}[{u}]"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Writes `records` as CSV text (header first), with optional `#` comment lines before the
/// header.
pub fn to_csv(records: &[Record], comments: &[String]) -> String {
    let mut s = String::new();
    for c in comments {
        for line in c.lines() {
            s.push_str("# ");
            s.push_str(line);
            s.push('\n');
        }
    }
    s.push_str(&csv_header());
    s.push('\n');
    for r in records {
        s.push_str(&csv_row(r));
    }
    s
}

/// One record as a CSV line of [`to_csv`], newline included (exact: `{:?}` floats).
pub fn csv_row(r: &Record) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = write!(s, "{}", r.step);
    for v in r.values() {
        let _ = write!(s, ",{v:?}");
    }
    s.push('\n');
    s
}

/// Parses CSV text written by [`to_csv`].
///
/// Errors: [`TriaxialError::Parse`] naming the line for a missing or different header, a
/// row with the wrong number of fields, or a field that is not a number.
pub fn read_csv(text: &str) -> Result<Vec<Record>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let (hl, header) = lines.next().ok_or(TriaxialError::Parse {
        line: 0,
        reason: "no header line".into(),
    })?;
    if header.trim_end() != csv_header() {
        return Err(TriaxialError::Parse {
            line: hl + 1,
            reason: format!("header differs from the expected `{}`", csv_header()),
        });
    }
    let mut out = Vec::new();
    for (k, line) in lines {
        let fields: Vec<&str> = line.trim_end().split(',').collect();
        if fields.len() != COLUMNS.len() {
            return Err(TriaxialError::Parse {
                line: k + 1,
                reason: format!("{} fields, expected {}", fields.len(), COLUMNS.len()),
            });
        }
        let step: u64 = fields[0].parse().map_err(|_| TriaxialError::Parse {
            line: k + 1,
            reason: format!("step `{}` is not an unsigned integer", fields[0]),
        })?;
        let mut v = Vec::with_capacity(COLUMNS.len() - 1);
        for (c, f) in fields[1..].iter().enumerate() {
            v.push(f.parse::<f64>().map_err(|_| TriaxialError::Parse {
                line: k + 1,
                reason: format!(
                    "column {} (`{}`): `{f}` is not a number",
                    c + 1,
                    COLUMNS[c + 1].0
                ),
            })?);
        }
        out.push(Record::from_values(step, &v));
    }
    Ok(out)
}

/// Writes `records` to `path` as CSV (creating parent folders; a temporary file renamed into
/// place, so the file is never left half written).
///
/// Errors: [`TriaxialError::Io`].
pub fn write_csv_file(path: &Path, records: &[Record], comments: &[String]) -> Result<()> {
    crate::files::write_atomic(path, to_csv(records, comments).as_bytes())
}

/// Reads a CSV file written by [`write_csv_file`].
///
/// Errors: [`TriaxialError::Io`], [`TriaxialError::Parse`].
pub fn read_csv_file(path: &Path) -> Result<Vec<Record>> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    read_csv(&text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn same_bits(a: &Record, b: &Record) -> bool {
        a.step == b.step
            && a.values()
                .iter()
                .zip(b.values())
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    }

    proptest! {
        #[test]
        fn csv_round_trip_gives_the_same_bits(
            recs in prop::collection::vec(crate::strategies::record(), 0..6)
        ) {
            let text = to_csv(&recs, &["run settings\nsecond line".to_string()]);
            let back = read_csv(&text).unwrap();
            prop_assert_eq!(back.len(), recs.len());
            for (a, b) in recs.iter().zip(&back) {
                prop_assert!(same_bits(a, b), "{:?} != {:?}", a, b);
            }
        }
    }

    #[test]
    fn header_carries_units_for_every_column() {
        let h = csv_header();
        assert!(h.starts_with("step[-],time[s],dt[s],eps_a[-]"));
        for needle in [
            "q[Pa]",
            "p_eff[Pa]",
            "u[Pa]",
            "kinetic_energy[J]",
            "inertia[-]",
        ] {
            assert!(h.contains(needle), "{needle} missing in {h}");
        }
        assert_eq!(h.split(',').count(), COLUMNS.len());
        assert_eq!(Record::default().values().len() + 1, COLUMNS.len());
    }

    #[test]
    fn malformed_csv_is_an_error_naming_the_line() {
        let good = to_csv(&[Record::default()], &[]);
        let bad_num = good.replacen(",0.0", ",abc", 1);
        match read_csv(&bad_num) {
            Err(TriaxialError::Parse { line: 2, reason }) => assert!(reason.contains("abc")),
            other => panic!("{other:?}"),
        }
        let short = format!("{}\n1,2\n", csv_header());
        assert!(matches!(
            read_csv(&short),
            Err(TriaxialError::Parse { line: 2, .. })
        ));
        assert!(matches!(
            read_csv("a,b\n"),
            Err(TriaxialError::Parse { line: 1, .. })
        ));
        assert!(matches!(
            read_csv(""),
            Err(TriaxialError::Parse { line: 0, .. })
        ));
    }
}
