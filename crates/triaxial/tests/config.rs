//! The examples' configurations: shipped TOML files, command-line parsing, sample specs.

use boundary_conditions::BoundaryKind;
use std::path::PathBuf;
use triaxial::config::*;
use triaxial::{generate_cloud, TriaxialError, VoidRatioTarget, VolumeSource};

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/configs")
        .join(name)
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

#[test]
fn each_shipped_config_file_parses_and_equals_the_built_in_default() {
    let d: DrainedCompareConfig = load(&shipped("drained_compare.toml")).unwrap();
    assert_eq!(d, DrainedCompareConfig::default());
    let m: UndrainedMonotonicConfig = load(&shipped("undrained_monotonic.toml")).unwrap();
    assert_eq!(m, UndrainedMonotonicConfig::default());
    let c: UndrainedCyclicConfig = load(&shipped("undrained_cyclic.toml")).unwrap();
    assert_eq!(c, UndrainedCyclicConfig::default());
    // And the TOML the examples write beside their output reads back to the same value.
    let back: UndrainedCyclicConfig = parse(&to_toml(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn options_override_the_file_in_order_and_unknown_or_bad_options_are_errors_naming_them() {
    let file = shipped("undrained_monotonic.toml");
    let out = temp_out("override");
    let a = args(&[
        "--config",
        file.to_str().unwrap(),
        "--out",
        &out,
        "--n",
        "300",
        "--paper-scale",
        "--fluid-moduli",
        "1e9, 3e9",
        "--membrane.edge-diameters",
        "0.75",
        "--boundary",
        "PeriodicCell",
        "--volume_source",
        "StrainFit",
        "--strain",
        "0.02",
        "--strain",
        "0.03",
    ]);
    let Cli::Run(c) = from_args::<UndrainedMonotonicConfig>(&a, "u").unwrap() else {
        panic!("not a run")
    };
    let mut expect = UndrainedMonotonicConfig {
        out: out.clone(),
        n: Some(300),
        paper_scale: true,
        fluid_moduli: vec![1e9, 3e9],
        boundary: BoundaryKind::PeriodicCell,
        volume_source: VolumeSource::StrainFit,
        strain: 0.03,
        ..Default::default()
    };
    expect.membrane.edge_diameters = 0.75;
    assert_eq!(c, expect);

    let err = |a: &[&str]| from_args::<UndrainedMonotonicConfig>(&args(a), "u").unwrap_err();
    let e = err(&["--strian", "0.1"]);
    assert!(
        matches!(e, TriaxialError::Cli { .. }) && e.to_string().contains("strian"),
        "{e}"
    );
    let e = err(&["--strain"]);
    assert!(
        matches!(&e, TriaxialError::Cli { option, .. } if option == "--strain"),
        "{e}"
    );
    let e = err(&["--seed", "1.5"]);
    assert!(
        matches!(&e, TriaxialError::Cli { option, .. } if option == "--seed"),
        "{e}"
    );
    let e = err(&["--boundary", "Sphere"]);
    assert!(matches!(e, TriaxialError::Cli { .. }), "{e}");
    let e = err(&["--config", "/nonexistent/x.toml"]);
    assert!(matches!(e, TriaxialError::Io { .. }), "{e}");
    let Cli::Help(h) = from_args::<UndrainedCyclicConfig>(&args(&["--help"]), "usage").unwrap()
    else {
        panic!("no help")
    };
    assert!(h.starts_with("usage") && h.contains("csr = 0.2"), "{h}");
}

#[test]
fn drained_compare_gives_the_three_boundaries_the_same_volume_and_the_same_grains() {
    let c = DrainedCompareConfig::default();
    let specs: Vec<_> = [
        BoundaryKind::RigidBox,
        BoundaryKind::PeriodicCell,
        BoundaryKind::FlexibleMembrane,
    ]
    .iter()
    .map(|&k| c.spec(k))
    .collect();
    let v0 = specs[0].shape.volume();
    let r0 = generate_cloud(&specs[0]).unwrap().radii;
    for s in &specs[1..] {
        assert!((s.shape.volume() - v0).abs() <= 1e-15 * v0);
        assert_eq!(generate_cloud(s).unwrap().radii, r0, "{:?}", s.boundary);
    }
    assert_eq!(r0.len(), DRAINED_COMPARE_GRAINS);
}

#[test]
fn a_saved_sample_is_reused_only_for_the_same_spec_and_target_and_shears_to_the_same_bits() {
    use triaxial::{MonotonicConfig, SampleSpec, SpecimenShape};
    let shape = SpecimenShape::Box {
        width_x: 0.03,
        width_y: 0.03,
        height: 0.045,
    };
    let mut spec = SampleSpec::new(BoundaryKind::RigidBox, shape, 60, 100e3);
    spec.shear_law = spec.shear_law.with_rolling_friction(0.0);
    let dir = std::env::temp_dir().join(format!("triaxial-samples-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |spec: &SampleSpec, target: f64| {
        prepare_or_reuse(
            spec,
            &VoidRatioTarget::new(target, 0.05, 0.1, 0.5, 2),
            false,
            true,
            Some(&dir),
        )
        .unwrap()
    };
    let file_of = |note: &str, how: &str| -> PathBuf {
        let (_, path) = note
            .split_once(how)
            .unwrap_or_else(|| panic!("{how}: {note}"));
        PathBuf::from(path)
    };
    let (fresh, note) = run(&spec, 0.7);
    let file = file_of(&note, "; saved to ");
    assert!(file.starts_with(&dir) && file.exists(), "{note}");
    let (again, note) = run(&spec, 0.7);
    assert_eq!(file_of(&note, "; loaded from "), file);
    assert_eq!(again.world.particles(), fresh.world.particles());
    assert_eq!(again.report, fresh.report);
    assert_eq!(again.spec, fresh.spec);
    // The file read on its own holds the same sample.
    let loaded = triaxial::config::load_saved_sample(&file).unwrap();
    assert_eq!(loaded.world.particles(), fresh.world.particles());
    assert_eq!(loaded.report, fresh.report);
    // A test on the reloaded sample gives the same bits as on the fresh one.
    let cfg = MonotonicConfig::drained(100e3, 2.0, 0.002);
    let (a, b) = (
        fresh.run_monotonic(&cfg).unwrap(),
        again.run_monotonic(&cfg).unwrap(),
    );
    assert_eq!(a.records, b.records);
    // Another target or another spec is another sample, in another file; the first stays.
    let (_, note) = run(&spec, 0.75);
    let other_target = file_of(&note, "; saved to ");
    assert_ne!(other_target, file);
    let mut other = spec.clone();
    other.seed += 1;
    let (s, note) = run(&other, 0.7);
    assert_ne!(file_of(&note, "; saved to "), file);
    assert_ne!(s.world.particles(), fresh.world.particles());
    let (_, note) = run(&spec, 0.7);
    assert_eq!(file_of(&note, "; loaded from "), file);
    // A file of that name that is not a saved sample is an error naming it, left alone.
    std::fs::write(&file, "{}").unwrap();
    match prepare_or_reuse(
        &spec,
        &VoidRatioTarget::new(0.7, 0.05, 0.1, 0.5, 2),
        false,
        true,
        Some(&dir),
    ) {
        Err(TriaxialError::Parse { reason, .. }) => {
            assert!(reason.contains(&file.display().to_string()), "{reason}")
        }
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("a broken file was accepted"),
    }
    match triaxial::config::load_saved_sample(&file) {
        Err(TriaxialError::Parse { reason, .. }) => {
            assert!(reason.contains(&file.display().to_string()), "{reason}")
        }
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("a broken file was loaded"),
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "{}");
    // The sample of another spec under this spec's name (a hash collision) is refused.
    std::fs::copy(&other_target, &file).unwrap();
    match prepare_or_reuse(
        &spec,
        &VoidRatioTarget::new(0.7, 0.05, 0.1, 0.5, 2),
        false,
        true,
        Some(&dir),
    ) {
        Err(TriaxialError::Parse { reason, .. }) => {
            assert!(reason.contains("another spec or search"), "{reason}")
        }
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("another spec's sample was accepted"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn temp_out(name: &str) -> String {
    std::env::temp_dir()
        .join(format!("triaxial-config-{name}-{}", std::process::id()))
        .display()
        .to_string()
}

#[test]
fn every_bad_value_fails_before_any_work_naming_its_key_and_range() {
    let out = temp_out("bad");
    let run = |a: &[&str]| {
        let mut v = args(&["--out", &out]);
        v.extend(args(a));
        v
    };
    let param = |e: TriaxialError| match e {
        TriaxialError::InvalidParameter { name, reason, .. } => (name, reason),
        e => panic!("expected InvalidParameter, got {e}"),
    };
    let mono = |a: &[&str]| from_args::<UndrainedMonotonicConfig>(&run(a), "u").unwrap_err();
    let cyc = |a: &[&str]| from_args::<UndrainedCyclicConfig>(&run(a), "c").unwrap_err();
    let dc = |a: &[&str]| from_args::<DrainedCompareConfig>(&run(a), "d").unwrap_err();
    assert_eq!(param(dc(&["--strain", "-0.005"])).0, "strain");
    assert_eq!(param(dc(&["--inertia", "0"])).0, "inertia");
    assert_eq!(param(dc(&["--e0", "-1"])).0, "e0");
    assert_eq!(param(dc(&["--cell-pressure", "0"])).0, "cell_pressure");
    assert_eq!(param(dc(&["--n", "5"])).0, "sizing.n");
    assert_eq!(param(dc(&["--record-interval", "0"])).0, "record_interval");
    assert_eq!(param(dc(&["--fit-interval", "0"])).0, "fit_interval");
    let (name, reason) = param(mono(&["--fluid-moduli", "8e8,0"]));
    assert!(
        name == "fluid_moduli" && reason.contains("drained"),
        "{reason}"
    );
    assert_eq!(param(mono(&["--fluid-moduli", "-8e8"])).0, "fluid_moduli");
    assert_eq!(param(mono(&["--back-pressure", "-2e5"])).0, "back_pressure");
    assert_eq!(param(mono(&["--fit-interval", "0"])).0, "fit_interval");
    assert_eq!(param(cyc(&["--csr", "0"])).0, "csr");
    assert_eq!(param(cyc(&["--period", "0"])).0, "period");
    assert_eq!(param(cyc(&["--cycles", "-1"])).0, "cycles");
    assert_eq!(
        param(cyc(&["--checkpoint-minutes", "-1"])).0,
        "checkpoint_minutes"
    );
    // Sizes that cannot fit in memory, before any allocation.
    let (name, _) = param(dc(&["--n", "1000000000"]));
    assert!(name.starts_with("n /"), "{name}");
    let (name, _) = param(mono(&["--membrane.edge-diameters", "1e-7"]));
    assert!(name.starts_with("n /"), "{name}");
    // Folders that cannot be written, and empty names.
    for key in ["--out", "--samples"] {
        match dc(&[key, "/proc/x"]) {
            TriaxialError::Io { path, .. } => assert!(path.starts_with("/proc"), "{path}"),
            e => panic!("{key}: expected Io, got {e}"),
        }
        match dc(&[key, ""]) {
            TriaxialError::Cli { option, .. } => assert_eq!(option, key),
            e => panic!("{key}: expected Cli, got {e}"),
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn config_files_apply_in_order_flags_take_false_key_equals_value_and_comma_lists_work() {
    let out = temp_out("order");
    let dir = std::path::PathBuf::from(&out);
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("a.toml"), dir.join("b.toml"));
    std::fs::write(&a, "n = 300\nstrain = 0.02\npaper_scale = true\n").unwrap();
    std::fs::write(&b, "strain = 0.03\n[membrane]\nedge_diameters = 0.75\n").unwrap();
    let Cli::Run(c) = from_args::<DrainedCompareConfig>(
        &args(&[
            &format!("--out={out}"),
            "--config",
            a.to_str().unwrap(),
            "--seed=7",
            "--config",
            b.to_str().unwrap(),
            "--paper-scale",
            "false",
            "--nearest",
        ]),
        "d",
    )
    .unwrap() else {
        panic!("not a run")
    };
    let mut expect = DrainedCompareConfig {
        out: out.clone(),
        n: Some(300),
        strain: 0.03,
        paper_scale: false,
        seed: 7,
        nearest: true,
        ..Default::default()
    };
    expect.membrane.edge_diameters = 0.75;
    assert_eq!(c, expect);
    // A later file overrides an earlier option too: options and files apply in order.
    let Cli::Run(c) = from_args::<DrainedCompareConfig>(
        &args(&[
            "--out",
            &out,
            "--strain",
            "0.01",
            "--config",
            b.to_str().unwrap(),
        ]),
        "d",
    )
    .unwrap() else {
        panic!("not a run")
    };
    assert_eq!(c.strain, 0.03);
    // A list absent from the defaults takes its values comma separated, as the help says.
    let Cli::Run(c) =
        from_args::<DrainedCompareConfig>(&args(&["--out", &out, "--vtk-at", "0, 0.03,0.05"]), "d")
            .unwrap()
    else {
        panic!("not a run")
    };
    assert_eq!(c.vtk_at, Some(vec![0.0, 0.03, 0.05]));
    // A bad key in the second file names the file.
    std::fs::write(&b, "strian = 0.03\n").unwrap();
    let e = from_args::<DrainedCompareConfig>(
        &args(&[
            "--out",
            &out,
            "--config",
            a.to_str().unwrap(),
            "--config",
            b.to_str().unwrap(),
        ]),
        "d",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("b.toml") && e.to_string().contains("strian"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_preset_sets_the_defaults_of_its_knobs_and_options_given_explicitly_win() {
    use triaxial::Preset;
    let out = temp_out("preset");
    let run = |a: &[&str]| {
        let mut v = vec!["--out", out.as_str()];
        v.extend_from_slice(a);
        args(&v)
    };
    for p in Preset::ALL {
        let v = p.values();
        let Cli::Run(d) =
            from_args::<DrainedCompareConfig>(&run(&["--preset", p.name()]), "d").unwrap()
        else {
            panic!("not a run")
        };
        assert_eq!(d.preset, Some(p));
        assert_eq!(
            (d.inertia, d.time_step_safety),
            (v.inertia, Some(v.time_step_safety))
        );
        let Cli::Run(c) =
            from_args::<UndrainedCyclicConfig>(&run(&["--preset", p.name()]), "c").unwrap()
        else {
            panic!("not a run")
        };
        assert_eq!(c.period, p.cyclic_period());
        assert_eq!(c.time_step_safety, Some(v.time_step_safety));
    }
    // An explicit key wins whether it comes before or after the preset.
    for a in [
        ["--inertia", "2e-4", "--preset", "fast"],
        ["--preset", "fast", "--inertia", "2e-4"],
    ] {
        let Cli::Run(m) = from_args::<UndrainedMonotonicConfig>(&run(&a), "m").unwrap() else {
            panic!("not a run")
        };
        assert_eq!(m.inertia, 2e-4);
        assert_eq!(
            m.time_step_safety,
            Some(Preset::Fast.values().time_step_safety)
        );
    }
    // No preset: the paper's setting, which the Paper preset names.
    let Cli::Run(d) = from_args::<DrainedCompareConfig>(&run(&[]), "d").unwrap() else {
        panic!("not a run")
    };
    assert_eq!(d.inertia, Preset::Paper.values().inertia);
    let e = from_args::<DrainedCompareConfig>(&run(&["--preset", "quick"]), "d").unwrap_err();
    assert!(
        matches!(&e, TriaxialError::Cli { option, .. } if option == "--preset"),
        "{e}"
    );
}

#[test]
fn every_knob_past_its_measured_stability_edge_is_refused_naming_the_knob_and_its_limit() {
    let out = temp_out("edges");
    let err = |a: &[&str]| {
        let mut v = vec!["--out", out.as_str()];
        v.extend_from_slice(a);
        match from_args::<DrainedCompareConfig>(&args(&v), "d") {
            Err(TriaxialError::InvalidParameter { name, reason, .. }) => (name, reason),
            Err(e) => panic!("{a:?}: expected InvalidParameter, got {e}"),
            Ok(_) => panic!("{a:?}: accepted"),
        }
    };
    // (option, a value past the edge, the key named, the limit the message gives)
    let edges = [
        ("--inertia", "1.1e-3", "inertia", "1e-3"),
        ("--time-step-safety", "2.5", "time_step_safety", "2.4"),
        ("--time-step-safety", "0", "time_step_safety", "2.4"),
        ("--local-damping", "1.0", "local_damping", "[0, 1)"),
        ("--skin-radii", "0", "skin_radii", "> 0"),
        (
            "--membrane.edge-diameters",
            "1.0",
            "membrane.edge_diameters",
            "(0, 1)",
        ),
        (
            "--membrane.inertia.QuasiStatic.damping_ratio",
            "1.5",
            "membrane.damping_ratio",
            "[0, 1]",
        ),
    ];
    for (opt, bad, key, limit) in edges {
        let (name, reason) = err(&[opt, bad]);
        assert_eq!(name, key, "{opt} {bad}");
        assert!(reason.contains(limit), "{opt} {bad}: {reason}");
    }
    // At the edges themselves: accepted.
    for a in [
        ["--inertia", "1e-3"],
        ["--time-step-safety", "2.4"],
        ["--membrane.edge-diameters", "0.99"],
    ] {
        let mut v = vec!["--out", out.as_str()];
        v.extend_from_slice(&a);
        assert!(
            from_args::<DrainedCompareConfig>(&args(&v), "d").is_ok(),
            "{a:?}"
        );
    }
}

#[test]
fn the_presets_equal_the_table_of_the_speed_accuracy_docs() {
    use triaxial::Preset;
    let doc = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/speed-accuracy.md"),
    )
    .unwrap();
    let section = doc.split("\n## Presets").nth(1).expect("a Presets section");
    for p in Preset::ALL {
        let row = section
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.name())))
            .unwrap_or_else(|| panic!("no row for {}", p.name()));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let num = |k: usize| -> f64 {
            cells[k]
                .parse()
                .unwrap_or_else(|_| panic!("{}: cell {k} '{}'", p.name(), cells[k]))
        };
        let v = p.values();
        assert_eq!(num(2), v.inertia, "{row}");
        assert_eq!(num(3), v.time_step_safety, "{row}");
        assert!((num(4) - p.cyclic_period()).abs() < 5e-5, "{row}");
    }
}
