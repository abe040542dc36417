//! Constant-volume undrained test helpers (u = sigma_c - sigma_r').

use undrained_biot::constant_volume::{
    constant_volume_lateral_strain, constant_volume_state, equivalent_pore_pressure, radial_stress,
};
use undrained_biot::BiotError;

#[test]
fn equivalent_pore_pressure_is_cell_minus_radial_effective_stress() {
    // Loose sample: radial effective stress drops from 400 to 250 kPa -> u = +150 kPa.
    assert_eq!(equivalent_pore_pressure(400e3, 250e3).unwrap(), 150e3);
    // Dense sample dilating: radial effective stress rises -> negative u.
    assert_eq!(equivalent_pore_pressure(400e3, 520e3).unwrap(), -120e3);
    assert!(matches!(
        equivalent_pore_pressure(f64::NAN, 1.0),
        Err(BiotError::InvalidPressure { .. })
    ));
}

#[test]
fn hand_computed_constant_volume_state() {
    let s = constant_volume_state(400e3, 500e3, 250e3).unwrap();
    assert_eq!(s.excess_pore_pressure, 150e3);
    assert!((s.mean_effective_stress - 1_000e3 / 3.0).abs() < 1e-9);
    assert_eq!(s.deviator_stress, 250e3);
    assert_eq!(s.axial_total_stress, 650e3);
    assert_eq!(
        s.radial_total_stress, 400e3,
        "total radial stress is the cell pressure"
    );
    assert!((s.mean_total_stress - (1_000e3 / 3.0 + 150e3)).abs() < 1e-9);
    // Total and effective deviators agree (u is isotropic).
    assert_eq!(
        s.axial_total_stress - s.radial_total_stress,
        s.deviator_stress
    );
    assert!(constant_volume_state(400e3, f64::INFINITY, 250e3).is_err());
}

#[test]
fn lateral_strain_keeps_volume_exactly_constant() {
    for &ea in &[-0.2, -0.01, 0.0, 1e-6, 0.01, 0.05, 0.3, 0.9] {
        let er = constant_volume_lateral_strain(ea).unwrap();
        let volume_ratio = (1.0 - ea) * (1.0 - er) * (1.0 - er);
        assert!(
            (volume_ratio - 1.0).abs() < 4e-16 / (1.0 - ea),
            "eps_a={ea}: V/V0={volume_ratio}"
        );
        // Compression bulges the sample (negative lateral strain) and vice versa.
        assert!(ea == 0.0 || (er < 0.0) == (ea > 0.0));
    }
    assert!(matches!(
        constant_volume_lateral_strain(1.0),
        Err(BiotError::StrainTooLarge { .. })
    ));
    assert!(constant_volume_lateral_strain(f64::NAN).is_err());
}

#[test]
fn radial_stress_is_mean_of_lateral_walls() {
    assert_eq!(radial_stress(390e3, 410e3).unwrap(), 400e3);
    assert!(radial_stress(1.0, f64::NAN).is_err());
}
