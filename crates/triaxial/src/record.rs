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

/// The records thinned to the first record at or past each multiple of `step` of axial
/// strain \[-\] (and the first and the last record), as the shipped results in
/// `docs/results/` are: two runs recorded at different intervals compare on the same
/// grid. Idempotent. An empty slice, or a `step` that is not positive and finite, gives the
/// records unchanged.
pub fn thin_by_axial_strain(records: &[Record], step: f64) -> Vec<Record> {
    if records.is_empty() || !(step > 0.0 && step.is_finite()) {
        return records.to_vec();
    }
    let mut out = vec![records[0]];
    let mut next = ((records[0].eps_a / step).floor() + 1.0) * step;
    for r in &records[1..] {
        if r.eps_a >= next {
            out.push(*r);
            next = ((r.eps_a / step).floor() + 1.0) * step;
        }
    }
    let last = records[records.len() - 1];
    if out.last().map(|r| r.step) != Some(last.step) {
        out.push(last);
    }
    out
}

/// The figures a drained or undrained monotonic test is read by: its start, its peak and
/// its end (SI units, compression positive, `eps_v > 0` contracting).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Void ratio in the 95 % measurement sphere at the start \[-\].
    pub e0: f64,
    /// Coordination number at the start \[-\].
    pub z0: f64,
    /// Fabric anisotropy at the start \[-\].
    pub a0: f64,
    /// The largest deviator \[Pa\].
    pub q_peak: f64,
    /// Axial strain at the largest deviator \[-\].
    pub eps_a_peak: f64,
    /// Fabric anisotropy at the largest deviator \[-\].
    pub a_peak: f64,
    /// The largest mobilised friction angle `asin((s_a - s_rg)/(s_a + s_rg))` over the test,
    /// with the lateral stress the grains carry `s_r_grains` \[deg\].
    pub phi_peak_deg: f64,
    /// Axial strain of the last record \[-\].
    pub eps_a_end: f64,
    /// Deviator at the last record \[Pa\].
    pub q_end: f64,
    /// Volumetric strain (the boundary's volume) at the last record \[-\].
    pub eps_v_end: f64,
    /// Mean effective stress at the last record \[Pa\].
    pub p_eff_end: f64,
    /// Excess pore pressure at the last record \[Pa\].
    pub u_end: f64,
}

impl Summary {
    /// The summary of `records` in test order; `None` for no record.
    pub fn of(records: &[Record]) -> Option<Self> {
        let (first, last) = (records.first()?, records.last()?);
        let peak = records.iter().max_by(|a, b| a.q.total_cmp(&b.q))?;
        let phi = records
            .iter()
            .filter(|x| x.s_a + x.s_r_grains > 0.0)
            .map(|x| ((x.s_a - x.s_r_grains) / (x.s_a + x.s_r_grains)).asin())
            .fold(f64::NEG_INFINITY, f64::max)
            .to_degrees();
        Some(Self {
            e0: first.void_ratio_sphere,
            z0: first.z,
            a0: first.fabric_a,
            q_peak: peak.q,
            eps_a_peak: peak.eps_a,
            a_peak: peak.fabric_a,
            phi_peak_deg: phi,
            eps_a_end: last.eps_a,
            q_end: last.q,
            eps_v_end: last.eps_v,
            p_eff_end: last.p_eff,
            u_end: last.u,
        })
    }
}

/// How far one run's figures are from a reference run's, as the speed–accuracy study
/// reports them (docs/speed-accuracy.md): q_peak relative, the rest absolute; strains in
/// percent (eps_v > 0 contracting), angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// `(q_peak - q_peak_ref) / q_peak_ref` \[%\].
    pub q_peak_pct: f64,
    /// Axial strain at the peak, run minus reference \[% of axial strain\].
    pub eps_a_peak: f64,
    /// Largest mobilised friction angle, run minus reference \[deg\].
    pub phi_peak_deg: f64,
    /// Fabric anisotropy at the peak, run minus reference \[-\].
    pub a_peak: f64,
    /// eps_v at 5 % axial strain, run minus reference \[%\] (`NaN` if either run stops
    /// before it).
    pub eps_v_5pct: f64,
    /// eps_v at 10 % axial strain, run minus reference \[%\] (`NaN` likewise).
    pub eps_v_10pct: f64,
    /// eps_v at the smaller of the two runs' last axial strains, run minus reference \[%\]
    /// (a run that stopped early is compared where it stopped: see its
    /// [`Summary::eps_a_end`]).
    pub eps_v_end: f64,
}

impl Comparison {
    /// `run` against `reference` (records in test order, on any record grid: the eps_v
    /// values are interpolated at the axial strains); `None` if either has no record.
    pub fn of(reference: &[Record], run: &[Record]) -> Option<Self> {
        let (a, b) = (Summary::of(reference)?, Summary::of(run)?);
        let eps_v = |eps: f64| {
            let d = at_axial_strain(run, eps, |x| x.eps_v)?
                - at_axial_strain(reference, eps, |x| x.eps_v)?;
            Some(100.0 * d)
        };
        Some(Self {
            q_peak_pct: 100.0 * (b.q_peak - a.q_peak) / a.q_peak,
            eps_a_peak: 100.0 * (b.eps_a_peak - a.eps_a_peak),
            phi_peak_deg: b.phi_peak_deg - a.phi_peak_deg,
            a_peak: b.a_peak - a.a_peak,
            eps_v_5pct: eps_v(0.05).unwrap_or(f64::NAN),
            eps_v_10pct: eps_v(0.10).unwrap_or(f64::NAN),
            eps_v_end: eps_v(a.eps_a_end.min(b.eps_a_end)).unwrap_or(f64::NAN),
        })
    }
}

/// A column of the records at axial strain `eps_a` \[-\], interpolated linearly between the
/// two records around it (records in increasing axial strain); `None` outside their range.
pub fn at_axial_strain(records: &[Record], eps_a: f64, column: fn(&Record) -> f64) -> Option<f64> {
    let k = records
        .windows(2)
        .position(|w| w[0].eps_a <= eps_a && eps_a <= w[1].eps_a)?;
    let (a, b) = (&records[k], &records[k + 1]);
    let t = if b.eps_a > a.eps_a {
        (eps_a - a.eps_a) / (b.eps_a - a.eps_a)
    } else {
        0.0
    };
    Some(column(a) + t * (column(b) - column(a)))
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

    fn ramp(n: u64, d_eps: f64) -> Vec<Record> {
        (0..n)
            .map(|k| {
                let e = d_eps * k as f64;
                Record {
                    step: 100 * k,
                    eps_a: e,
                    // A peak of 2 MPa at eps_a = 0.02, a straight eps_v.
                    q: 2e6 - 1e9 * (e - 0.02) * (e - 0.02),
                    eps_v: -0.5 * e,
                    s_a: 4e5 + 2e6 - 1e9 * (e - 0.02) * (e - 0.02),
                    s_r_grains: 4e5,
                    fabric_a: e,
                    ..Default::default()
                }
            })
            .collect()
    }

    #[test]
    fn thinning_keeps_the_first_record_past_each_strain_step_and_is_idempotent() {
        let recs = ramp(1001, 1.37e-4); // to 0.137
        let thin = thin_by_axial_strain(&recs, 1e-3);
        assert_eq!(thin.first(), recs.first());
        assert_eq!(thin.last(), recs.last());
        // The first, then one record per 0.1 % step passed (0.001 .. 0.136), then the last
        // (at 0.137, the 137th step or just short of it).
        assert_eq!(thin.len(), 1 + 136 + 1);
        for w in thin.windows(2).take(thin.len() - 2) {
            let (a, b) = ((w[0].eps_a / 1e-3).floor(), (w[1].eps_a / 1e-3).floor());
            assert_eq!(b, a + 1.0, "{} then {}", w[0].eps_a, w[1].eps_a);
        }
        assert_eq!(thin_by_axial_strain(&thin, 1e-3), thin);
        assert_eq!(thin_by_axial_strain(&recs, f64::NAN), recs);
    }

    #[test]
    fn summary_finds_the_peak_and_the_friction_angle_and_interpolates_between_records() {
        let recs = ramp(401, 1e-4); // to 0.04, the peak at 0.02
        let s = Summary::of(&recs).unwrap();
        assert_eq!((s.q_peak, s.eps_a_peak), (2e6, recs[200].eps_a));
        // sin(phi) = q / (s_a + s_r) = 2 / 2.8 at the peak.
        assert!((s.phi_peak_deg - (2.0f64 / 2.8).asin().to_degrees()).abs() < 1e-12);
        assert_eq!(
            (s.eps_a_end, s.eps_v_end),
            (recs[400].eps_a, recs[400].eps_v)
        );
        let v = at_axial_strain(&recs, 0.03005, |r| r.eps_v).unwrap();
        assert!((v + 0.5 * 0.03005).abs() < 1e-15);
        assert_eq!(at_axial_strain(&recs, 0.05, |r| r.eps_v), None);
        assert_eq!(Summary::of(&[]), None);
    }

    #[test]
    fn a_run_against_itself_has_no_error_and_a_scaled_run_the_scale() {
        let reference = ramp(1201, 1e-4); // to 0.12
        let zero = Comparison::of(&reference, &reference).unwrap();
        for x in [
            zero.q_peak_pct,
            zero.eps_a_peak,
            zero.phi_peak_deg,
            zero.a_peak,
            zero.eps_v_5pct,
            zero.eps_v_10pct,
            zero.eps_v_end,
        ] {
            assert_eq!(x, 0.0);
        }
        // 10 % more deviator everywhere, 0.2 % (absolute) more contraction, on a coarser grid
        // that stops at 11 %: the ends are compared there.
        let run: Vec<Record> = thin_by_axial_strain(&reference, 1e-3)
            .into_iter()
            .filter(|r| r.eps_a <= 0.11)
            .map(|r| Record {
                q: 1.1 * r.q,
                eps_v: r.eps_v + 0.002,
                ..r
            })
            .collect();
        let c = Comparison::of(&reference, &run).unwrap();
        assert!((c.q_peak_pct - 10.0).abs() < 1e-9, "{c:?}");
        assert!((c.eps_v_5pct - 0.2).abs() < 1e-9 && (c.eps_v_10pct - 0.2).abs() < 1e-9);
        assert!((c.eps_v_end - 0.2).abs() < 1e-9 && c.eps_a_peak.abs() < 0.1 + 1e-12);
        assert_eq!(Comparison::of(&[], &run), None);
    }
}
