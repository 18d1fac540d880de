//! World files: a TOML file of `[plant]`, `[imu]`, `[mocap]`, `[env]`, `[radio]` and
//! `[battery]` settings, plus `--set KEY=VALUE` overrides, written into a [`WorldConfig`].
//!
//! One table of keys ([`keys`]) drives parsing, range checks, `--set`, the CLI help and the
//! docs (`docs/world-file.md`, checked against the table by a test). A bad file or key is a
//! [`WorldFileError`]; nothing is applied then.
//!
//! ```
//! use swarmdeck_sim::world_file::WorldFile;
//! use swarmdeck_sim::WorldConfig;
//!
//! let mut file = WorldFile::from_toml_str("[env]\ngust_m_s = 0.5\n").unwrap();
//! file.set("plant.mass_kg=0.030..0.036").unwrap();
//! let mut world = WorldConfig::default();
//! file.apply(&mut world).unwrap();
//! assert_eq!(world.env.gust_m_s, 0.5);
//! ```

use std::path::Path;

use crate::config::{ConfigError, Draw, MassModel, PlantConfig, WorldConfig};
use swarmdeck_firmware::math::Vec3;

/// What kind of value a key takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyKind {
    /// A number.
    F32,
    /// `true` or `false`.
    Bool,
    /// A whole number.
    U32,
    /// A vector of this many numbers.
    Vector(usize),
    /// A plant quantity: a number (every drone) or `{ min, max }` (drawn per drone); with a
    /// count above 1, an array of that many.
    Draw(usize),
}

impl KeyKind {
    /// How the kind is written in the docs and the help.
    pub fn describe(self) -> String {
        match self {
            Self::F32 => "number".into(),
            Self::Bool => "bool".into(),
            Self::U32 => "integer".into(),
            Self::Vector(n) => format!("{n} numbers"),
            Self::Draw(1) => "draw".into(),
            Self::Draw(n) => format!("{n} draws"),
        }
    }
}

/// Where a key writes into the [`WorldConfig`].
#[derive(Clone, Copy)]
enum Target {
    F32(fn(&mut WorldConfig) -> &mut f32),
    Bool(fn(&mut WorldConfig) -> &mut bool),
    U32(fn(&mut WorldConfig) -> &mut u32),
    Vec3(fn(&mut WorldConfig) -> &mut Vec3),
    Draw(fn(&mut WorldConfig) -> &mut Draw),
    Draw3(fn(&mut WorldConfig) -> &mut [Draw; 3]),
    Draw4(fn(&mut WorldConfig) -> &mut [Draw; 4]),
    /// `plant.mass_kg` (a [`MassModel`]).
    Mass,
    /// `plant.nominal`: `true` resets the whole plant to [`PlantConfig::nominal`].
    Nominal,
}

/// One key of a world file.
#[derive(Clone, Copy)]
pub struct Key {
    /// Dotted name, `section.field` (the file's `[section]` and `field`).
    pub name: &'static str,
    /// Unit (`-` for a ratio or a flag).
    pub unit: &'static str,
    /// Smallest allowed value (each component, each end of a draw).
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// What it means.
    pub doc: &'static str,
    target: Target,
}

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Key").field("name", &self.name).finish()
    }
}

impl Key {
    /// The kind of value it takes.
    pub fn kind(&self) -> KeyKind {
        match self.target {
            Target::F32(_) => KeyKind::F32,
            Target::Bool(_) | Target::Nominal => KeyKind::Bool,
            Target::U32(_) => KeyKind::U32,
            Target::Vec3(_) => KeyKind::Vector(3),
            Target::Draw(_) | Target::Mass => KeyKind::Draw(1),
            Target::Draw3(_) => KeyKind::Draw(3),
            Target::Draw4(_) => KeyKind::Draw(4),
        }
    }

    /// The allowed range as text, e.g. `0 to 10`.
    pub fn range(&self) -> String {
        match self.kind() {
            KeyKind::Bool => "true, false".into(),
            _ => format!("{} to {}", self.min, self.max),
        }
    }

    /// The key's value in `config`, as a file would write it.
    pub fn value_in(&self, config: &WorldConfig) -> String {
        let mut c = config.clone();
        let draw = |d: Draw| match d {
            Draw::Fixed(v) => format!("{v}"),
            Draw::Uniform { min, max } => format!("{{ min = {min}, max = {max} }}"),
        };
        let list = |v: Vec<String>| format!("[{}]", v.join(", "));
        match self.target {
            Target::F32(f) => format!("{}", f(&mut c)),
            Target::Bool(f) => format!("{}", f(&mut c)),
            Target::U32(f) => format!("{}", f(&mut c)),
            Target::Vec3(f) => list(f(&mut c).to_array().map(|x| format!("{x}")).to_vec()),
            Target::Draw(f) => draw(*f(&mut c)),
            Target::Draw3(f) => list(f(&mut c).map(draw).to_vec()),
            Target::Draw4(f) => list(f(&mut c).map(draw).to_vec()),
            Target::Mass => draw(match c.plant.mass {
                MassModel::Fixed(v) => Draw::Fixed(v),
                MassModel::Uniform { min_kg, max_kg } => Draw::Uniform {
                    min: min_kg,
                    max: max_kg,
                },
            }),
            Target::Nominal => format!("{}", c.plant == PlantConfig::nominal()),
        }
    }
}

macro_rules! key {
    ($name:literal, $unit:literal, $min:expr, $max:expr, $kind:ident, $doc:literal, |$c:ident| $place:expr) => {
        Key {
            name: $name,
            unit: $unit,
            min: $min,
            max: $max,
            doc: $doc,
            target: Target::$kind(|$c: &mut WorldConfig| &mut $place),
        }
    };
}

/// Every key, in the order they are applied (`plant.nominal` first, so the other plant keys
/// override it).
static KEYS: &[Key] = &[
    Key {
        name: "plant.nominal",
        unit: "-",
        min: 0.0,
        max: 1.0,
        doc: "true: every drone exactly the controller's nominal plant (mass 0.033 kg, Förster's inertia and thrust fit, 30 ms motors, no spread: the simulator then flatters the controller); the other plant keys then override single quantities",
        target: Target::Nominal,
    },
    Key {
        name: "plant.mass_kg",
        unit: "kg",
        min: 0.005,
        max: 1.0,
        doc: "mass of each drone (a CF2.x with decks: 0.029 to 0.039)",
        target: Target::Mass,
    },
    key!(
        "plant.inertia_scale",
        "-",
        0.1,
        10.0,
        Draw,
        "multiplies the nominal inertia diagonal",
        |c| c.plant.inertia_scale
    ),
    key!(
        "plant.motor_tau_up_s",
        "s",
        1e-4,
        1.0,
        Draw,
        "time constant of a motor speeding up",
        |c| c.plant.motor_tau_up_s
    ),
    key!(
        "plant.motor_tau_down_s",
        "s",
        1e-4,
        1.0,
        Draw,
        "time constant of a motor slowing down",
        |c| c.plant.motor_tau_down_s
    ),
    key!(
        "plant.thrust_scale",
        "-",
        0.0,
        2.0,
        Draw4,
        "thrust of motors M1..M4 as a multiple of the thrust fit (a damaged propeller: below 1)",
        |c| c.plant.thrust_scale
    ),
    key!(
        "plant.torque_per_thrust_m",
        "m",
        0.0,
        0.1,
        Draw,
        "rotor drag (yaw) torque per thrust",
        |c| c.plant.torque_per_thrust_m
    ),
    key!(
        "plant.com_offset_m",
        "m",
        -0.02,
        0.02,
        Draw3,
        "offset of the centre of mass from the geometric centre, body x, y, z",
        |c| c.plant.com_offset_m
    ),
    key!(
        "plant.arm_length_m",
        "m",
        0.02,
        0.2,
        Draw,
        "centre-to-motor distance",
        |c| c.plant.arm_length_m
    ),
    key!(
        "imu.accel_noise_m_s2",
        "m/s²",
        0.0,
        100.0,
        F32,
        "accelerometer white noise per sample, σ",
        |c| c.imu.accel_noise_m_s2
    ),
    key!(
        "imu.accel_bias_max_m_s2",
        "m/s²",
        0.0,
        100.0,
        F32,
        "largest constant accelerometer bias per axis (uniform in ±this)",
        |c| c.imu.accel_bias_max_m_s2
    ),
    key!(
        "imu.gyro_noise_rad_s",
        "rad/s",
        0.0,
        10.0,
        F32,
        "gyro white noise per sample, σ",
        |c| c.imu.gyro_noise_rad_s
    ),
    key!(
        "imu.gyro_bias_max_rad_s",
        "rad/s",
        0.0,
        10.0,
        F32,
        "largest constant gyro bias per axis at start (uniform in ±this)",
        |c| c.imu.gyro_bias_max_rad_s
    ),
    key!(
        "imu.gyro_bias_walk_rad_s2",
        "rad/s^1.5",
        0.0,
        1.0,
        F32,
        "gyro bias random walk: after t seconds σ = this·√t",
        |c| c.imu.gyro_bias_walk_rad_s2
    ),
    key!(
        "imu.vibration_m_s2",
        "m/s²",
        0.0,
        100.0,
        F32,
        "accelerometer vibration amplitude at hover rotor speed, at the rotor frequencies, growing with the square of the rotor speed",
        |c| c.imu.vibration_m_s2
    ),
    key!(
        "imu.delay_s",
        "s",
        0.0,
        0.03,
        F32,
        "delay of the IMU samples the firmware reads",
        |c| c.imu.delay_s
    ),
    key!(
        "mocap.rate_hz",
        "Hz",
        1.0,
        32000.0,
        U32,
        "frame rate; must divide the physics rate (1000 Hz)",
        |c| c.mocap.rate_hz
    ),
    key!(
        "mocap.latency_s",
        "s",
        0.0,
        1.0,
        F32,
        "latency from sample to arrival at the drone (with jitter and radio latency at most 32 frames in flight)",
        |c| c.mocap.latency_s
    ),
    key!(
        "mocap.jitter_s",
        "s",
        0.0,
        0.1,
        F32,
        "extra latency per frame, uniform in [0, this]; frames never overtake",
        |c| c.mocap.jitter_s
    ),
    key!(
        "mocap.position_noise_m",
        "m",
        0.0,
        1.0,
        F32,
        "position noise per frame and axis, σ",
        |c| c.mocap.position_noise_m
    ),
    key!(
        "mocap.orientation_noise_rad",
        "rad",
        0.0,
        1.0,
        F32,
        "orientation noise per frame and axis, σ",
        |c| c.mocap.orientation_noise_rad
    ),
    key!(
        "mocap.dropout_rate_hz",
        "1/s",
        0.0,
        1000.0,
        F32,
        "how often an occlusion burst starts, on average",
        |c| c.mocap.dropout_rate_hz
    ),
    key!(
        "mocap.dropout_mean_s",
        "s",
        0.0,
        60.0,
        F32,
        "mean length of an occlusion burst",
        |c| c.mocap.dropout_mean_s
    ),
    key!(
        "mocap.outlier_rate_hz",
        "1/s",
        0.0,
        1000.0,
        F32,
        "how often one frame is an outlier (marker swap, reflection), on average",
        |c| c.mocap.outlier_rate_hz
    ),
    key!(
        "mocap.outlier_m",
        "m",
        0.0,
        10.0,
        F32,
        "size of an outlier's position error, in a random direction",
        |c| c.mocap.outlier_m
    ),
    key!(
        "mocap.tilt_deg",
        "deg",
        -90.0,
        90.0,
        F32,
        "tilt of the mocap frame against gravity (`--mocap-tilt-deg` is a shorthand)",
        |c| c.mocap.tilt_deg
    ),
    key!(
        "mocap.tilt_axis",
        "-",
        -1.0,
        1.0,
        Vec3,
        "horizontal axis of the tilt, x, y, z (normalised; z must be 0)",
        |c| c.mocap.tilt_axis
    ),
    key!(
        "env.wind_m_s",
        "m/s",
        -20.0,
        20.0,
        Vec3,
        "mean wind, world x, y, z (acts through the rotor drag)",
        |c| c.env.wind_m_s
    ),
    key!(
        "env.gust_m_s",
        "m/s",
        0.0,
        10.0,
        F32,
        "turbulence intensity σ of each wind component (Dryden-type gusts; 0: none)",
        |c| c.env.gust_m_s
    ),
    key!(
        "env.ground_effect",
        "-",
        0.0,
        1.0,
        Bool,
        "ground effect near the floor and box tops",
        |c| c.env.ground_effect
    ),
    key!(
        "env.downwash",
        "-",
        0.0,
        1.0,
        Bool,
        "downwash of a drone on the drones below it",
        |c| c.env.downwash
    ),
    key!(
        "env.rotor_drag",
        "-",
        0.0,
        1.0,
        Bool,
        "rotor-induced aerodynamic drag",
        |c| c.env.rotor_drag
    ),
    key!(
        "radio.loss",
        "-",
        0.0,
        1.0,
        F32,
        "chance that one transmission is lost (poses: lost; commands: retried)",
        |c| c.radio.loss
    ),
    key!(
        "radio.latency_s",
        "s",
        0.0,
        0.1,
        F32,
        "one-way latency of a packet",
        |c| c.radio.latency_s
    ),
    key!(
        "battery.initial_soc",
        "-",
        0.0,
        1.0,
        F32,
        "state of charge at start",
        |c| c.battery.initial_soc
    ),
    key!(
        "battery.capacity_mah",
        "mAh",
        1.0,
        1e6,
        F32,
        "battery capacity",
        |c| c.battery.capacity_mah
    ),
];

/// Every key of a world file, in the order they are applied.
pub fn keys() -> &'static [Key] {
    KEYS
}

/// The keys as help text, one a line: `name  kind, unit, range: doc`.
pub fn keys_help() -> String {
    let width = KEYS.iter().map(|k| k.name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for k in KEYS {
        let unit = if k.unit == "-" {
            String::new()
        } else {
            format!(" [{}]", k.unit)
        };
        out.push_str(&format!(
            "  {:width$}  {}{unit}, {}: {}\n",
            k.name,
            k.kind().describe(),
            k.range(),
            k.doc
        ));
    }
    out
}

/// The keys as a Markdown table (key, kind, unit, range, default, meaning), as
/// `docs/world-file.md` lists them.
pub fn keys_markdown() -> String {
    let default = WorldConfig::default();
    let mut out = String::from(
        "| key | kind | unit | range | default | meaning |\n|---|---|---|---|---|---|\n",
    );
    for k in KEYS {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | `{}` | {} |\n",
            k.name,
            k.kind().describe(),
            k.unit,
            k.range(),
            k.value_in(&default),
            k.doc
        ));
    }
    out
}

/// Why a world file or a `--set` was refused.
#[derive(Debug, thiserror::Error)]
pub enum WorldFileError {
    /// The file could not be read.
    // The cause is part of the message (one line for the CLI), not a `source`, so that an
    // error chain printed with `{:#}` does not repeat it.
    #[error("reading the world file {path}: {error}")]
    Read {
        /// The file.
        path: String,
        /// What the OS said.
        error: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("world file: {0}")]
    Toml(String),
    /// No such key.
    #[error("unknown world key `{key}`{}", suggestion.map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey {
        /// The key given.
        key: String,
        /// The closest known key.
        suggestion: Option<&'static str>,
    },
    /// The value has the wrong type.
    #[error("world key `{key}`: expected {expected}, got {got}")]
    WrongType {
        /// The key.
        key: &'static str,
        /// What it takes.
        expected: String,
        /// What was given.
        got: String,
    },
    /// An array of the wrong length.
    #[error("world key `{key}`: expected {expected} values, got {got}")]
    WrongArity {
        /// The key.
        key: &'static str,
        /// How many it takes.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A value outside its range.
    #[error("world key `{key}` = {value}: out of range {} (unit {unit})", range)]
    OutOfRange {
        /// The key.
        key: &'static str,
        /// The value given.
        value: String,
        /// The allowed range.
        range: String,
        /// The unit.
        unit: &'static str,
    },
    /// A draw whose `min` exceeds its `max`.
    #[error("world key `{key}`: min {min} exceeds max {max}")]
    MinAboveMax {
        /// The key.
        key: &'static str,
        /// Its min.
        min: f32,
        /// Its max.
        max: f32,
    },
    /// `--set` without `=`.
    #[error("--set {0:?}: expected KEY=VALUE")]
    BadSet(String),
    /// The same key given twice with `--set`.
    #[error("world key `{0}` is set twice")]
    DuplicateKey(&'static str),
    /// The values are each in range but the world refuses them together.
    #[error("world key `{key}`: {error}")]
    Invalid {
        /// The key (or field) concerned.
        key: String,
        /// What the world said.
        error: ConfigError,
    },
}

/// A checked value of one key.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    F32(f32),
    Bool(bool),
    U32(u32),
    Vector(Vec<f32>),
    Draws(Vec<Draw>),
}

/// Where a value came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    File,
    Set,
}

/// A parsed, checked world file with its overrides; [`WorldFile::apply`] writes it into a
/// [`WorldConfig`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldFile {
    /// (index into [`KEYS`], value, source), at most one per key.
    entries: Vec<(usize, Value, Source)>,
}

impl WorldFile {
    /// An empty world file (applies nothing).
    pub fn new() -> Self {
        Self::default()
    }

    /// Reads and parses a world file.
    pub fn from_path(path: &Path) -> Result<Self, WorldFileError> {
        let text = std::fs::read_to_string(path).map_err(|error| WorldFileError::Read {
            path: path.display().to_string(),
            error,
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            WorldFileError::Toml(m) => WorldFileError::Toml(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// Parses a world file: `[section]` tables of keys (or dotted keys).
    pub fn from_toml_str(text: &str) -> Result<Self, WorldFileError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| WorldFileError::Toml(one_line(&e.to_string())))?;
        let mut file = Self::new();
        for (section, value) in &table {
            let toml::Value::Table(fields) = value else {
                return Err(unknown(section));
            };
            for (field, value) in fields {
                let name = format!("{section}.{field}");
                let index = find(&name)?;
                let v = convert(&KEYS[index], value)?;
                file.entries.push((index, v, Source::File));
            }
        }
        Ok(file)
    }

    /// Reads `path` (when given) and applies `sets` (`KEY=VALUE` each) on top.
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Self, WorldFileError> {
        let mut file = match path {
            Some(p) => Self::from_path(p)?,
            None => Self::new(),
        };
        for s in sets {
            file.set(s)?;
        }
        Ok(file)
    }

    /// Applies one `KEY=VALUE` override; it replaces a value from the file. Values: a number,
    /// `true`/`false`, `MIN..MAX` (a per-drone draw), a list `[a, b, c]` or `a,b,c`.
    pub fn set(&mut self, assignment: &str) -> Result<(), WorldFileError> {
        let Some((key, value)) = assignment.split_once('=') else {
            return Err(WorldFileError::BadSet(assignment.to_owned()));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || value.is_empty() {
            return Err(WorldFileError::BadSet(assignment.to_owned()));
        }
        let index = find(key)?;
        let k = &KEYS[index];
        let parsed = parse_set_value(value).ok_or_else(|| WorldFileError::WrongType {
            key: k.name,
            expected: k.kind().describe(),
            got: format!("{value:?}"),
        })?;
        let v = convert(k, &parsed)?;
        if let Some(pos) = self.entries.iter().position(|(i, _, _)| *i == index) {
            if self.entries[pos].2 == Source::Set {
                return Err(WorldFileError::DuplicateKey(k.name));
            }
            self.entries.remove(pos);
        }
        self.entries.push((index, v, Source::Set));
        Ok(())
    }

    /// The keys given, in the order they will be applied.
    pub fn given(&self) -> Vec<&'static str> {
        self.sorted()
            .iter()
            .map(|(i, _, _)| KEYS[*i].name)
            .collect()
    }

    fn sorted(&self) -> Vec<&(usize, Value, Source)> {
        let mut e: Vec<_> = self.entries.iter().collect();
        e.sort_by_key(|(i, _, _)| *i);
        e
    }

    /// Writes every key into `config` and checks the result with [`WorldConfig::validate`];
    /// on an error `config` is left unchanged.
    pub fn apply(&self, config: &mut WorldConfig) -> Result<(), WorldFileError> {
        let mut c = config.clone();
        for (index, value, _) in self.sorted() {
            write(&KEYS[*index], value, &mut c);
        }
        c.validate().map_err(|error| WorldFileError::Invalid {
            key: field_of(&error).to_owned(),
            error,
        })?;
        *config = c;
        Ok(())
    }

    /// `base` with this file applied.
    pub fn applied_to(&self, base: WorldConfig) -> Result<WorldConfig, WorldFileError> {
        let mut c = base;
        self.apply(&mut c)?;
        Ok(c)
    }
}

/// The key (or field) a [`ConfigError`] is about.
fn field_of(e: &ConfigError) -> &'static str {
    match e {
        ConfigError::PhysicsRate(_) => "physics_hz",
        ConfigError::MocapRate(_) => "mocap.rate_hz",
        ConfigError::MocapLatency(_) => "mocap.latency_s",
        ConfigError::Value { field, .. } => field,
        ConfigError::NoSuchDrone(_) => "drones",
        ConfigError::FlightComputerBusy(_) => "flight_computer",
    }
}

fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn find(name: &str) -> Result<usize, WorldFileError> {
    KEYS.iter()
        .position(|k| k.name == name)
        .ok_or_else(|| unknown(name))
}

fn unknown(name: &str) -> WorldFileError {
    let suggestion = KEYS
        .iter()
        .map(|k| (edit_distance(name, k.name), k.name))
        .min_by_key(|(d, _)| *d)
        .filter(|(d, _)| *d <= name.len().max(4) / 2)
        .map(|(_, n)| n);
    WorldFileError::UnknownKey {
        key: name.to_owned(),
        suggestion,
    }
}

/// Levenshtein distance.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A `--set` value as a TOML value: `MIN..MAX` becomes `{ min, max }`, `a,b` a list.
fn parse_set_value(text: &str) -> Option<toml::Value> {
    let inner = text.strip_prefix('[').and_then(|t| t.strip_suffix(']'));
    let list = inner.is_some() || text.contains(',');
    let parts: Vec<&str> = inner.unwrap_or(text).split(',').map(str::trim).collect();
    let mut out = Vec::with_capacity(parts.len());
    for p in parts {
        out.push(parse_set_element(p)?);
    }
    if list {
        Some(toml::Value::Array(out))
    } else {
        out.pop()
    }
}

fn parse_set_element(text: &str) -> Option<toml::Value> {
    if let Some((lo, hi)) = text.split_once("..") {
        let mut t = toml::Table::new();
        t.insert("min".into(), toml::Value::Float(lo.trim().parse().ok()?));
        t.insert("max".into(), toml::Value::Float(hi.trim().parse().ok()?));
        return Some(toml::Value::Table(t));
    }
    let table: toml::Table = toml::from_str(&format!("v = {text}")).ok()?;
    table.get("v").cloned()
}

fn type_name(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("the string {s:?}"),
        toml::Value::Integer(i) => format!("the integer {i}"),
        toml::Value::Float(f) => format!("the number {f}"),
        toml::Value::Boolean(b) => format!("{b}"),
        toml::Value::Datetime(_) => "a date".into(),
        toml::Value::Array(a) => format!("an array of {}", a.len()),
        toml::Value::Table(_) => "a table".into(),
    }
}

/// Converts and range-checks one value.
fn convert(k: &Key, v: &toml::Value) -> Result<Value, WorldFileError> {
    let wrong = || WorldFileError::WrongType {
        key: k.name,
        expected: k.kind().describe(),
        got: type_name(v),
    };
    match k.kind() {
        KeyKind::Bool => v.as_bool().map(Value::Bool).ok_or_else(wrong),
        KeyKind::U32 => {
            let i = v.as_integer().ok_or_else(wrong)?;
            in_range(k, i as f64)?;
            u32::try_from(i).map(Value::U32).map_err(|_| wrong())
        }
        KeyKind::F32 => number(k, v).map(Value::F32),
        KeyKind::Vector(n) => {
            let items = array(k, v, n)?;
            items
                .iter()
                .map(|x| number(k, x))
                .collect::<Result<_, _>>()
                .map(Value::Vector)
        }
        KeyKind::Draw(1) => draw(k, v).map(|d| Value::Draws(vec![d])),
        KeyKind::Draw(n) => {
            let items = array(k, v, n)?;
            items
                .iter()
                .map(|x| draw(k, x))
                .collect::<Result<_, _>>()
                .map(Value::Draws)
        }
    }
}

fn array<'a>(k: &Key, v: &'a toml::Value, n: usize) -> Result<&'a [toml::Value], WorldFileError> {
    let items = v.as_array().ok_or_else(|| WorldFileError::WrongType {
        key: k.name,
        expected: k.kind().describe(),
        got: type_name(v),
    })?;
    if items.len() != n {
        return Err(WorldFileError::WrongArity {
            key: k.name,
            expected: n,
            got: items.len(),
        });
    }
    Ok(items)
}

fn in_range(k: &Key, x: f64) -> Result<(), WorldFileError> {
    if x.is_finite() && x >= k.min && x <= k.max {
        Ok(())
    } else {
        Err(WorldFileError::OutOfRange {
            key: k.name,
            value: format!("{x}"),
            range: k.range(),
            unit: k.unit,
        })
    }
}

fn number(k: &Key, v: &toml::Value) -> Result<f32, WorldFileError> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        _ => {
            return Err(WorldFileError::WrongType {
                key: k.name,
                expected: "a number".into(),
                got: type_name(v),
            });
        }
    };
    in_range(k, x)?;
    Ok(x as f32)
}

fn draw(k: &Key, v: &toml::Value) -> Result<Draw, WorldFileError> {
    let toml::Value::Table(t) = v else {
        return number(k, v).map(Draw::Fixed);
    };
    let wrong = || WorldFileError::WrongType {
        key: k.name,
        expected: "a number or { min = …, max = … }".into(),
        got: format!("a table with keys {:?}", t.keys().collect::<Vec<_>>()),
    };
    if t.len() != 2 {
        return Err(wrong());
    }
    let (Some(lo), Some(hi)) = (t.get("min"), t.get("max")) else {
        return Err(wrong());
    };
    let (min, max) = (number(k, lo)?, number(k, hi)?);
    if min > max {
        return Err(WorldFileError::MinAboveMax {
            key: k.name,
            min,
            max,
        });
    }
    Ok(Draw::Uniform { min, max })
}

/// Writes a checked value (its kind matches the key's).
fn write(k: &Key, v: &Value, c: &mut WorldConfig) {
    match (k.target, v) {
        (Target::F32(f), Value::F32(x)) => *f(c) = *x,
        (Target::Bool(f), Value::Bool(b)) => *f(c) = *b,
        (Target::U32(f), Value::U32(x)) => *f(c) = *x,
        (Target::Vec3(f), Value::Vector(x)) if x.len() == 3 => *f(c) = Vec3::new(x[0], x[1], x[2]),
        (Target::Draw(f), Value::Draws(d)) if d.len() == 1 => *f(c) = d[0],
        (Target::Draw3(f), Value::Draws(d)) => {
            for (slot, d) in f(c).iter_mut().zip(d) {
                *slot = *d;
            }
        }
        (Target::Draw4(f), Value::Draws(d)) => {
            for (slot, d) in f(c).iter_mut().zip(d) {
                *slot = *d;
            }
        }
        (Target::Mass, Value::Draws(d)) if d.len() == 1 => {
            c.plant.mass = match d[0] {
                Draw::Fixed(kg) => MassModel::Fixed(kg),
                Draw::Uniform { min, max } => MassModel::Uniform {
                    min_kg: min,
                    max_kg: max,
                },
            }
        }
        (Target::Nominal, Value::Bool(true)) => c.plant = PlantConfig::nominal(),
        _ => {}
    }
}

#[cfg(test)]
mod tests;
