//! Where a prepared sample's coordination number comes from: the grains that touch the
//! boundary against the others (claim T2 of docs/paper-reproduction.md).
//!
//! For each saved sample (the `--samples` files of the examples) it prints the void ratio the
//! preparation reached, Z of Eq. 14 (grain–grain contacts over all grains, the records'
//! `z`), the share of grains touching a wall, platen or the membrane, Z with those
//! boundary contacts counted as well, and Z of the grains that touch no boundary
//! (their grain–grain contacts over their count). The periodic cell has no boundary
//! contacts, so its three figures are equal.
//!
//! `cargo run --release -p triaxial --example coordination_probe -- SAMPLE.json...`
use boundary_conditions::particle_contacts;
use std::path::Path;
use triaxial::{config::load_saved_sample, TriaxialError};

fn main() -> Result<(), TriaxialError> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        return Err(TriaxialError::Cli {
            option: "SAMPLE.json".into(),
            reason: "name one or more saved samples".into(),
        });
    }
    println!("boundary          e0 (sphere)      Z  touching %  Z with boundary  Z untouched");
    for p in &paths {
        let s = load_saved_sample(Path::new(p))?;
        let n = s.world.particles().len();
        let mut grain = vec![0usize; n];
        for c in particle_contacts(&s.world) {
            grain[c.i] += 1;
            grain[c.j] += 1;
        }
        let mut wall = vec![0usize; n];
        for c in s.boundary.as_dyn().boundary_contacts() {
            wall[c.i] += 1;
        }
        let sum = |v: &[usize]| v.iter().sum::<usize>() as f64;
        let touching = wall.iter().filter(|&&k| k > 0).count();
        let untouched: Vec<usize> = (0..n).filter(|&i| wall[i] == 0).collect();
        let z_untouched =
            untouched.iter().map(|&i| grain[i]).sum::<usize>() as f64 / untouched.len() as f64;
        println!(
            "{:<16} {:>12.3} {:>6.3} {:>11.1} {:>16.3} {:>12.3}",
            format!("{:?}", s.spec.boundary),
            s.report.void_ratio,
            sum(&grain) / n as f64,
            100.0 * touching as f64 / n as f64,
            (sum(&grain) + sum(&wall)) / n as f64,
            z_untouched,
        );
    }
    Ok(())
}
