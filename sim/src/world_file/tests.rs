//! Tests of the world file: every key reaches its field, errors, `--set`, the docs table and
//! the example worlds.

use super::*;

fn apply(file: &WorldFile) -> Result<WorldConfig, WorldFileError> {
    file.applied_to(WorldConfig::default())
}

fn u(min: f32, max: f32) -> Draw {
    Draw::Uniform { min, max }
}

/// (key, a non-default in-range value as `--set` writes it, check of the field it must reach).
#[allow(clippy::type_complexity)]
fn cases() -> Vec<(&'static str, &'static str, fn(&WorldConfig) -> bool)> {
    vec![
        ("plant.nominal", "true", |c| {
            c.plant == PlantConfig::nominal()
        }),
        ("plant.mass_kg", "0.03..0.036", |c| {
            c.plant.mass
                == MassModel::Uniform {
                    min_kg: 0.03,
                    max_kg: 0.036,
                }
        }),
        ("plant.inertia_scale", "1.2", |c| {
            c.plant.inertia_scale == Draw::Fixed(1.2)
        }),
        ("plant.motor_tau_up_s", "0.02", |c| {
            c.plant.motor_tau_up_s == Draw::Fixed(0.02)
        }),
        ("plant.motor_tau_down_s", "0.04..0.05", |c| {
            c.plant.motor_tau_down_s == u(0.04, 0.05)
        }),
        ("plant.thrust_scale", "[1, 0.8..0.9, 1, 1]", |c| {
            c.plant.thrust_scale
                == [
                    Draw::Fixed(1.0),
                    u(0.8, 0.9),
                    Draw::Fixed(1.0),
                    Draw::Fixed(1.0),
                ]
        }),
        ("plant.torque_per_thrust_m", "0.007", |c| {
            c.plant.torque_per_thrust_m == Draw::Fixed(0.007)
        }),
        ("plant.com_offset_m", "0.001,-0.002,0", |c| {
            c.plant.com_offset_m == [Draw::Fixed(0.001), Draw::Fixed(-0.002), Draw::Fixed(0.0)]
        }),
        ("plant.arm_length_m", "0.05", |c| {
            c.plant.arm_length_m == Draw::Fixed(0.05)
        }),
        ("imu.accel_noise_m_s2", "0.3", |c| {
            c.imu.accel_noise_m_s2 == 0.3
        }),
        ("imu.accel_bias_max_m_s2", "0.2", |c| {
            c.imu.accel_bias_max_m_s2 == 0.2
        }),
        ("imu.gyro_noise_rad_s", "0.02", |c| {
            c.imu.gyro_noise_rad_s == 0.02
        }),
        ("imu.gyro_bias_max_rad_s", "0.03", |c| {
            c.imu.gyro_bias_max_rad_s == 0.03
        }),
        ("imu.gyro_bias_walk_rad_s2", "0.001", |c| {
            c.imu.gyro_bias_walk_rad_s2 == 0.001
        }),
        ("imu.vibration_m_s2", "2", |c| c.imu.vibration_m_s2 == 2.0),
        ("imu.delay_s", "0.006", |c| c.imu.delay_s == 0.006),
        ("mocap.rate_hz", "500", |c| c.mocap.rate_hz == 500),
        ("mocap.latency_s", "0.02", |c| c.mocap.latency_s == 0.02),
        ("mocap.jitter_s", "0.003", |c| c.mocap.jitter_s == 0.003),
        ("mocap.position_noise_m", "0.002", |c| {
            c.mocap.position_noise_m == 0.002
        }),
        ("mocap.orientation_noise_rad", "0.01", |c| {
            c.mocap.orientation_noise_rad == 0.01
        }),
        ("mocap.dropout_rate_hz", "5", |c| {
            c.mocap.dropout_rate_hz == 5.0
        }),
        ("mocap.dropout_mean_s", "0.1", |c| {
            c.mocap.dropout_mean_s == 0.1
        }),
        ("mocap.outlier_rate_hz", "0.5", |c| {
            c.mocap.outlier_rate_hz == 0.5
        }),
        ("mocap.outlier_m", "0.3", |c| c.mocap.outlier_m == 0.3),
        ("mocap.tilt_deg", "-3", |c| c.mocap.tilt_deg == -3.0),
        ("mocap.tilt_axis", "[0, 1, 0]", |c| {
            c.mocap.tilt_axis == Vec3::Y
        }),
        ("env.wind_m_s", "[1, -0.5, 0]", |c| {
            c.env.wind_m_s == Vec3::new(1.0, -0.5, 0.0)
        }),
        ("env.gust_m_s", "0.4", |c| c.env.gust_m_s == 0.4),
        ("env.ground_effect", "false", |c| !c.env.ground_effect),
        ("env.downwash", "false", |c| !c.env.downwash),
        ("env.rotor_drag", "false", |c| !c.env.rotor_drag),
        ("radio.loss", "0.1", |c| c.radio.loss == 0.1),
        ("radio.latency_s", "0.004", |c| c.radio.latency_s == 0.004),
        ("battery.initial_soc", "0.5", |c| {
            c.battery.initial_soc == 0.5
        }),
        ("battery.capacity_mah", "350", |c| {
            c.battery.capacity_mah == 350.0
        }),
    ]
}

#[test]
fn every_key_reaches_its_field_and_only_it() {
    let cases = cases();
    let names: Vec<&str> = cases.iter().map(|c| c.0).collect();
    let table: Vec<&str> = keys().iter().map(|k| k.name).collect();
    assert_eq!(names, table, "the test covers every key, in table order");
    let default = WorldConfig::default();
    for (name, value, check) in cases {
        assert!(
            !check(&default),
            "{name}: the test value must differ from the default"
        );
        let mut file = WorldFile::new();
        file.set(&format!("{name}={value}")).unwrap();
        let c = apply(&file).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(check(&c), "{name}={value} did not reach its field");
        if name == "plant.nominal" {
            assert_eq!(c.imu, default.imu);
            continue;
        }
        for other in keys()
            .iter()
            .filter(|k| k.name != name && k.name != "plant.nominal")
        {
            assert_eq!(
                other.value_in(&c),
                other.value_in(&default),
                "{name} changed {}",
                other.name
            );
        }
        // The same value from a file lands in the same place.
        let (section, field) = name.split_once('.').unwrap();
        let toml_value = match parse_set_value(value).unwrap() {
            toml::Value::Table(t) => format!("{{ min = {}, max = {} }}", t["min"], t["max"]),
            v => v.to_string(),
        };
        let text = format!("[{section}]\n{field} = {toml_value}\n");
        let from_file = WorldFile::from_toml_str(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(apply(&from_file).unwrap(), c, "{text}");
    }
}

#[test]
fn a_file_with_sections_and_draw_tables() {
    let text = r#"
        [plant]
        nominal = true
        mass_kg = { min = 0.030, max = 0.036 }
        thrust_scale = [1.0, 1.0, { min = 0.85, max = 0.9 }, 1.0]
        [env]
        wind_m_s = [0.5, 0, 0]
        downwash = true
    "#;
    let file = WorldFile::from_toml_str(text).unwrap();
    let c = apply(&file).unwrap();
    assert_eq!(
        c.plant.mass,
        MassModel::Uniform {
            min_kg: 0.030,
            max_kg: 0.036
        }
    );
    assert_eq!(c.plant.thrust_scale[2], u(0.85, 0.9));
    assert_eq!(c.plant.thrust_scale[0], Draw::Fixed(1.0));
    // nominal applies first, the other plant keys override it.
    assert_eq!(c.plant.arm_length_m, PlantConfig::nominal().arm_length_m);
    assert_eq!(c.env.wind_m_s, Vec3::new(0.5, 0.0, 0.0));
    assert!(c.env.downwash);
}

#[test]
fn set_overrides_the_file_but_not_itself() {
    let mut file = WorldFile::from_toml_str("[env]\ngust_m_s = 0.5\n").unwrap();
    file.set("env.gust_m_s=1.5").unwrap();
    assert_eq!(apply(&file).unwrap().env.gust_m_s, 1.5);
    let err = file.set("env.gust_m_s = 2").unwrap_err();
    assert!(
        matches!(err, WorldFileError::DuplicateKey("env.gust_m_s")),
        "{err}"
    );
    // The failed set changed nothing.
    assert_eq!(apply(&file).unwrap().env.gust_m_s, 1.5);
}

#[test]
fn unknown_keys_suggest_the_closest() {
    let err = WorldFile::from_toml_str("[plant]\nmas_kg = 0.03\n").unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown world key `plant.mas_kg` (did you mean `plant.mass_kg`?)"
    );
    let err = WorldFile::new().set("env.gust=1").unwrap_err();
    assert!(err.to_string().contains("env.gust_m_s"), "{err}");
    let err = WorldFile::from_toml_str("seed = 3\n").unwrap_err();
    assert!(matches!(err, WorldFileError::UnknownKey { .. }), "{err}");
    let err = WorldFile::from_toml_str("[weather]\nrain = 1\n").unwrap_err();
    assert!(matches!(err, WorldFileError::UnknownKey { .. }), "{err}");
}

#[test]
fn out_of_range_names_key_value_range_and_unit() {
    let err = WorldFile::new().set("plant.mass_kg=2").unwrap_err();
    assert_eq!(
        err.to_string(),
        "world key `plant.mass_kg` = 2: out of range 0.005 to 1 (unit kg)"
    );
    for bad in [
        "radio.loss=1.5",
        "imu.delay_s=-0.001",
        "mocap.tilt_deg=91",
        "env.wind_m_s=[0,0,25]",
        "plant.thrust_scale=[1,1,1,0..3]",
        "mocap.rate_hz=0",
        "env.gust_m_s=nan",
        "env.gust_m_s=inf",
    ] {
        let err = WorldFile::new().set(bad).unwrap_err();
        assert!(
            matches!(err, WorldFileError::OutOfRange { .. }),
            "{bad}: {err}"
        );
    }
    let err = WorldFile::new()
        .set("plant.arm_length_m=0.1..0.05")
        .unwrap_err();
    assert!(matches!(err, WorldFileError::MinAboveMax { .. }), "{err}");
}

#[test]
fn wrong_types_and_arities() {
    for bad in [
        "env.downwash=1",
        "env.gust_m_s=true",
        "env.gust_m_s=\"x\"",
        "mocap.rate_hz=250.5",
        "env.wind_m_s=1",
        "imu.delay_s=0.0..0.01",
        "plant.com_offset_m=0.01",
        "env.gust_m_s=abc",
    ] {
        let err = WorldFile::new().set(bad).unwrap_err();
        assert!(
            matches!(err, WorldFileError::WrongType { .. }),
            "{bad}: {err}"
        );
    }
    for bad in [
        "env.wind_m_s=[1,2]",
        "plant.thrust_scale=[1,1,1]",
        "mocap.tilt_axis=1,0,0,0",
    ] {
        let err = WorldFile::new().set(bad).unwrap_err();
        assert!(
            matches!(err, WorldFileError::WrongArity { .. }),
            "{bad}: {err}"
        );
    }
    let err =
        WorldFile::from_toml_str("[plant]\nmass_kg = { lo = 0.03, max = 0.04 }\n").unwrap_err();
    assert!(matches!(err, WorldFileError::WrongType { .. }), "{err}");
    let err = WorldFile::from_toml_str("[plant\n").unwrap_err();
    assert!(matches!(err, WorldFileError::Toml(_)), "{err}");
    assert!(!err.to_string().contains('\n'), "{err}");
    // A key twice in a file is refused by TOML itself.
    let err = WorldFile::from_toml_str("[env]\ngust_m_s = 1\ngust_m_s = 2\n").unwrap_err();
    assert!(matches!(err, WorldFileError::Toml(_)), "{err}");
}

#[test]
fn malformed_set() {
    for bad in ["env.gust_m_s", "=1", "env.gust_m_s="] {
        let err = WorldFile::new().set(bad).unwrap_err();
        assert!(matches!(err, WorldFileError::BadSet(_)), "{bad}: {err}");
    }
}

#[test]
fn values_refused_together_name_the_key_and_change_nothing() {
    let mut file = WorldFile::new();
    file.set("mocap.rate_hz=300").unwrap();
    let mut c = WorldConfig::default();
    let err = file.apply(&mut c).unwrap_err();
    assert!(
        err.to_string().starts_with("world key `mocap.rate_hz`"),
        "{err}"
    );
    assert_eq!(c, WorldConfig::default());
    let mut file = WorldFile::new();
    file.set("mocap.tilt_axis=0,0,1").unwrap();
    let err = file.apply(&mut c).unwrap_err();
    assert!(
        err.to_string().starts_with("world key `mocap.tilt_axis`"),
        "{err}"
    );
}

fn repo_path(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

#[test]
fn the_docs_list_exactly_the_keys() {
    let text = std::fs::read_to_string(repo_path("docs/world-file.md")).unwrap();
    let documented: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`').map(|(k, _)| k))
        .collect();
    let table: Vec<&str> = keys().iter().map(|k| k.name).collect();
    assert_eq!(documented, table, "docs/world-file.md's key table");
    // Ranges and defaults too: the table in the docs is the generated one, row for row
    // (`cargo test -p swarmdeck-sim --lib print_markdown -- --ignored --nocapture` prints it).
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| `")).collect();
    let generated = keys_markdown();
    let expected: Vec<&str> = generated.lines().filter(|l| l.starts_with("| `")).collect();
    for (doc, row) in rows.iter().zip(&expected) {
        assert_eq!(doc, row, "docs/world-file.md row is stale");
    }
}

#[test]
fn the_example_worlds_parse_and_apply() {
    let dir = repo_path("examples/worlds");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let file = WorldFile::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
            let c = apply(&file).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_ne!(c, WorldConfig::default(), "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 2, "at least two example worlds");
}

#[test]
fn help_lists_every_key() {
    let help = keys_help();
    for k in keys() {
        assert!(help.contains(k.name), "{}", k.name);
    }
}

#[test]
#[ignore = "prints the key table for docs/world-file.md"]
fn print_markdown() {
    print!("{}", keys_markdown());
}
