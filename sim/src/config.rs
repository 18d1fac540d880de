//! Configuration of a [`crate::World`]: rates, noise, vehicle spread, obstacles and the drones
//! to spawn. Everything is checked by [`WorldConfig::validate`]; a bad value is an error, never a
//! panic.

use crate::constants::*;
use swarmdeck_firmware::Params;
use swarmdeck_firmware::math::{Quat, Vec3};

/// Largest physics rate [Hz]: the per-tick step plan keeps one bit per physics step in a `u64`.
pub const MAX_PHYSICS_HZ: u32 = 32_000;
/// Rate of the firmware tick [Hz] (the firmware's attitude loop).
pub const FIRMWARE_HZ: u32 = swarmdeck_firmware::ATTITUDE_HZ;
/// Most mocap frames in flight (sampled, not yet delivered) per drone.
pub const MOCAP_QUEUE_CAPACITY: usize = 32;

/// Why a configuration (or a request such as a push) was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The physics rate is not a multiple of 500 Hz in `500..=32000`.
    #[error("physics rate {0} Hz must be a multiple of 500 Hz, at most {MAX_PHYSICS_HZ} Hz")]
    PhysicsRate(u32),
    /// The mocap rate does not divide the physics rate.
    #[error("mocap rate {0} Hz must divide the physics rate")]
    MocapRate(u32),
    /// The mocap latency holds more frames in flight than the queue keeps.
    #[error("mocap latency {0} s keeps more than {MOCAP_QUEUE_CAPACITY} frames in flight")]
    MocapLatency(f32),
    /// A number was NaN, infinite or outside its allowed range.
    #[error("{field} = {value} is not finite or out of range")]
    Value {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// No drone has this index.
    #[error("no drone with index {0}")]
    NoSuchDrone(usize),
    /// A flight computer of which a process can hold only one is already alive.
    #[error("{0}")]
    FlightComputerBusy(&'static str),
}

/// Checks `lo <= v <= hi` and finiteness.
pub(crate) fn check(field: &'static str, v: f32, lo: f32, hi: f32) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ConfigError::Value {
            field,
            value: f64::from(v),
        })
    }
}

fn check_vec(field: &'static str, v: Vec3, limit: f32) -> Result<(), ConfigError> {
    for c in v.to_array() {
        check(field, c, -limit, limit)?;
    }
    Ok(())
}

/// How the mass of each drone is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassModel {
    /// Every drone weighs this much [kg].
    Fixed(f32),
    /// Drawn uniformly in `[min_kg, max_kg]` per drone (real CF2.x: 0.027–0.037 kg with markers
    /// and decks).
    Uniform {
        /// Lightest [kg].
        min_kg: f32,
        /// Heaviest [kg].
        max_kg: f32,
    },
}

impl Default for MassModel {
    /// Uniform in [`MASS_MIN_KG`, `MASS_MAX_KG`] (27 g bare CF2.1 to Crazyswarm2's 34 g with
    /// markers plus a deck).
    fn default() -> Self {
        Self::Uniform {
            min_kg: MASS_MIN_KG,
            max_kg: MASS_MAX_KG,
        }
    }
}

/// How one scalar of a drone's physical truth is chosen: the same for every drone, or drawn per
/// drone (from the drone's own RNG stream, so it does not depend on the other drones).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Draw {
    /// Every drone gets this value.
    Fixed(f32),
    /// Drawn uniformly in `[min, max]` per drone.
    Uniform {
        /// Smallest value.
        min: f32,
        /// Largest value.
        max: f32,
    },
}

impl Draw {
    /// The centre of the distribution (the value itself when fixed).
    pub fn centre(self) -> f32 {
        match self {
            Self::Fixed(v) => v,
            Self::Uniform { min, max } => 0.5 * (min + max),
        }
    }

    /// Checks both ends against `[lo, hi]` and `min <= max`.
    pub(crate) fn check(self, field: &'static str, lo: f32, hi: f32) -> Result<(), ConfigError> {
        match self {
            Self::Fixed(v) => check(field, v, lo, hi),
            Self::Uniform { min, max } => {
                check(field, min, lo, hi)?;
                check(field, max, min, hi)
            }
        }
    }
}

/// The physical truth of each simulated drone, drawn per drone. The controller never reads
/// these; it keeps its own nominal values (`swarmdeck_firmware::Params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantConfig {
    /// Mass [kg].
    pub mass: MassModel,
    /// Multiplies the published inertia diagonal [`INERTIA_KG_M2`] [-].
    pub inertia_scale: Draw,
    /// First-order time constant of a motor speeding up [s].
    pub motor_tau_up_s: Draw,
    /// First-order time constant of a motor slowing down [s].
    pub motor_tau_down_s: Draw,
    /// Thrust of each motor M1..M4 as a multiple of the thrust fit [-] (a damaged propeller: < 1).
    pub thrust_scale: [Draw; 4],
    /// Rotor drag torque per thrust [m].
    pub torque_per_thrust_m: Draw,
    /// Offset of the centre of mass from the geometric centre, body frame [m].
    pub com_offset_m: [Draw; 3],
    /// Centre-to-motor distance [m].
    pub arm_length_m: Draw,
}

impl Default for PlantConfig {
    /// Distributions spanning the published Crazyflie 2.x figures, centred between them (not on
    /// the controller's nominal values); each range and its sources are in
    /// [`crate::constants`] and `docs/simulated-plant.md`.
    fn default() -> Self {
        let u = |min, max| Draw::Uniform { min, max };
        Self {
            mass: MassModel::default(),
            inertia_scale: u(INERTIA_SCALE_MIN, INERTIA_SCALE_MAX),
            motor_tau_up_s: u(MOTOR_TAU_UP_MIN_S, MOTOR_TAU_UP_MAX_S),
            motor_tau_down_s: u(MOTOR_TAU_DOWN_MIN_S, MOTOR_TAU_DOWN_MAX_S),
            thrust_scale: [u(THRUST_SCALE_MIN, THRUST_SCALE_MAX); 4],
            torque_per_thrust_m: u(TORQUE_PER_THRUST_MIN_M, TORQUE_PER_THRUST_MAX_M),
            com_offset_m: [
                u(-COM_OFFSET_XY_MAX_M, COM_OFFSET_XY_MAX_M),
                u(-COM_OFFSET_XY_MAX_M, COM_OFFSET_XY_MAX_M),
                Draw::Fixed(0.0),
            ],
            arm_length_m: u(ARM_MIN_M, ARM_MAX_M),
        }
    }
}

impl PlantConfig {
    /// Every drone exactly the controller's nominal plant: mass 0.033 kg, Förster's inertia,
    /// arm 0.046 m and torque per thrust, Förster's thrust fit, a symmetric 30 ms motor lag, no
    /// centre-of-mass offset. For tests that check physics against closed-form answers.
    pub fn nominal() -> Self {
        Self {
            mass: MassModel::Fixed(0.033),
            inertia_scale: Draw::Fixed(1.0),
            motor_tau_up_s: Draw::Fixed(MOTOR_TIME_CONSTANT_S),
            motor_tau_down_s: Draw::Fixed(MOTOR_TIME_CONSTANT_S),
            thrust_scale: [Draw::Fixed(1.0); 4],
            torque_per_thrust_m: Draw::Fixed(TORQUE_PER_THRUST_M),
            com_offset_m: [Draw::Fixed(0.0); 3],
            arm_length_m: Draw::Fixed(ARM_M),
        }
    }

    /// The centre of every distribution of `self`, no spread (mass: the middle of its range).
    pub fn centred(&self) -> Self {
        let fix = |x: Draw| Draw::Fixed(x.centre());
        Self {
            mass: MassModel::Fixed(match self.mass {
                MassModel::Fixed(kg) => kg,
                MassModel::Uniform { min_kg, max_kg } => 0.5 * (min_kg + max_kg),
            }),
            inertia_scale: fix(self.inertia_scale),
            motor_tau_up_s: fix(self.motor_tau_up_s),
            motor_tau_down_s: fix(self.motor_tau_down_s),
            thrust_scale: self.thrust_scale.map(fix),
            torque_per_thrust_m: fix(self.torque_per_thrust_m),
            com_offset_m: self.com_offset_m.map(fix),
            arm_length_m: fix(self.arm_length_m),
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        match self.mass {
            MassModel::Fixed(kg) => check("plant.mass_kg", kg, 0.005, 1.0)?,
            MassModel::Uniform { min_kg, max_kg } => {
                check("plant.mass_kg", min_kg, 0.005, 1.0)?;
                check("plant.mass_kg", max_kg, min_kg, 1.0)?;
            }
        }
        self.inertia_scale.check("plant.inertia_scale", 0.1, 10.0)?;
        self.motor_tau_up_s
            .check("plant.motor_tau_up_s", 1e-4, 1.0)?;
        self.motor_tau_down_s
            .check("plant.motor_tau_down_s", 1e-4, 1.0)?;
        for t in self.thrust_scale {
            t.check("plant.thrust_scale", 0.0, 2.0)?;
        }
        self.torque_per_thrust_m
            .check("plant.torque_per_thrust_m", 0.0, 0.1)?;
        for c in self.com_offset_m {
            c.check("plant.com_offset_m", -0.02, 0.02)?;
        }
        self.arm_length_m.check("plant.arm_length_m", 0.02, 0.2)
    }
}

/// Longest IMU delay [s]: [`IMU_HISTORY_TICKS`]` − 1` firmware ticks.
pub const MAX_IMU_DELAY_S: f32 = (IMU_HISTORY_TICKS - 1) as f32 / FIRMWARE_HZ as f32;
/// IMU samples kept per drone for the delay (a power of two).
pub const IMU_HISTORY_TICKS: usize = 16;

/// IMU noise, bias, vibration and delay (BMI088 on a CF2.1). The defaults and their sources:
/// `docs/simulated-sensors.md` and the sensors block of [`crate::constants`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuConfig {
    /// Gyro white noise per sample, σ [rad/s].
    pub gyro_noise_rad_s: f32,
    /// Largest constant gyro bias per axis at start (uniform in ±this) [rad/s].
    pub gyro_bias_max_rad_s: f32,
    /// Gyro bias random walk: after `t` seconds each axis has drifted by σ = this·√t
    /// [rad/s per √s, i.e. rad/s^1.5]; a normal step of σ `this·√(1/500 s)` per firmware tick.
    pub gyro_bias_walk_rad_s2: f32,
    /// Accelerometer white noise per sample, σ [m/s²].
    pub accel_noise_m_s2: f32,
    /// Largest constant accelerometer bias per axis [m/s²].
    pub accel_bias_max_m_s2: f32,
    /// Accelerometer vibration per motor at hover rotor speed, amplitude as the firmware reads
    /// it [m/s²]. Motor `i` adds a sinusoid at its rotor frequency `ω_i` of amplitude
    /// `this·(ω_i/ω_hover)²` along body z and [`VIBRATION_XY_SHARE`] of that rotating in the
    /// rotor plane, sampled at the 500 Hz tick (so it aliases as a real 500 Hz read-out does);
    /// `ω_hover`: [`hover_rotor_speed_rad_s`]. Each motor starts at a random phase.
    pub vibration_m_s2: f32,
    /// Delay of the IMU samples the firmware reads [s] (the sensor's filters and read-out),
    /// rounded to whole firmware ticks, at most [`MAX_IMU_DELAY_S`]. The firmware's tick at
    /// `t` reads the sample taken at `t − round(delay·500 Hz)/500 Hz`.
    pub delay_s: f32,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: GYRO_NOISE_RAD_S,
            gyro_bias_max_rad_s: 0.01,
            gyro_bias_walk_rad_s2: GYRO_BIAS_WALK_RAD_S2,
            accel_noise_m_s2: ACCEL_NOISE_M_S2,
            accel_bias_max_m_s2: 0.05,
            vibration_m_s2: VIBRATION_M_S2,
            delay_s: IMU_DELAY_S,
        }
    }
}

/// Rotor speed of each motor of a nominal 0.033 kg drone in hover [rad/s]: Förster's thrust fit
/// solved for a quarter of the weight, then his speed fit (≈ 2090 rad/s, a 332 Hz rotor
/// frequency). The reference speed of [`ImuConfig::vibration_m_s2`].
pub fn hover_rotor_speed_rad_s() -> f32 {
    let t = 0.033 * GRAVITY_M_S2 / 4.0;
    let (a, b, c) = (THRUST_FIT_A, THRUST_FIT_B, THRUST_FIT_C - t);
    let pwm = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    SPEED_FIT_A * pwm + SPEED_FIT_B
}

impl ImuConfig {
    /// A perfect IMU: no noise, no bias, no vibration, no delay.
    pub fn ideal() -> Self {
        Self {
            gyro_noise_rad_s: 0.0,
            gyro_bias_max_rad_s: 0.0,
            gyro_bias_walk_rad_s2: 0.0,
            accel_noise_m_s2: 0.0,
            accel_bias_max_m_s2: 0.0,
            vibration_m_s2: 0.0,
            delay_s: 0.0,
        }
    }
}

/// Motion-capture model. The defaults and their sources: `docs/simulated-sensors.md` and the
/// sensors block of [`crate::constants`].
///
/// Each frame, in this order: lost if the drone is in an occlusion burst (while tracked, each
/// frame starts a burst with chance `1 − exp(−dropout_rate_hz/rate_hz)`, so bursts start at
/// `dropout_rate_hz` per second of tracked time; a burst's length in frames is geometric on
/// 1, 2, … with mean `max(1, dropout_mean_s·rate_hz)`, the frame that starts it included);
/// noise; an outlier with chance `1 − exp(−outlier_rate_hz/rate_hz)` (position off by
/// `outlier_m` in a uniformly random direction, one frame); then the radio
/// ([`WorldConfig::radio`]): lost with chance `radio.loss`. The rest arrive on the first
/// firmware tick at or after `sample time + latency_s + U(0, jitter_s) + radio.latency_s`, and
/// never before the frame sampled before them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapConfig {
    /// Frame rate [Hz]; must divide the physics rate (Vicon in the paper: 250 Hz).
    pub rate_hz: u32,
    /// Latency from sample to arrival at the drone [s]; the pose arrives on the first firmware
    /// tick at or after `sample time + latency (+ jitter)`.
    pub latency_s: f32,
    /// Extra latency per frame, uniform in `[0, jitter_s]` [s]; frames never overtake each other.
    pub jitter_s: f32,
    /// Position noise per frame and axis, σ [m].
    pub position_noise_m: f32,
    /// Orientation noise per frame and axis (small rotation vector), σ [rad].
    pub orientation_noise_rad: f32,
    /// Occlusion bursts: how often a dropout starts, on average [1/s].
    pub dropout_rate_hz: f32,
    /// Occlusion bursts: mean length of a dropout [s] (geometric in frames, at least one frame).
    pub dropout_mean_s: f32,
    /// Outliers (a marker swap, a reflection): how often one frame is wrong, on average [1/s].
    pub outlier_rate_hz: f32,
    /// Size of an outlier's position error, in a random direction [m].
    pub outlier_m: f32,
    /// Tilt of the mocap frame against gravity [deg] (the paper's x/y-offset cause).
    /// Reported position `R_tilt·p`, orientation `R_tilt ⊗ q`.
    pub tilt_deg: f32,
    /// Horizontal axis of the tilt (normalised here; its z must be 0).
    pub tilt_axis: Vec3,
}

impl Default for MocapConfig {
    fn default() -> Self {
        Self {
            rate_hz: 250,
            latency_s: MOCAP_LATENCY_S,
            jitter_s: MOCAP_JITTER_S,
            position_noise_m: 0.0005,
            orientation_noise_rad: 0.1f32.to_radians(),
            dropout_rate_hz: MOCAP_DROPOUT_RATE_HZ,
            dropout_mean_s: MOCAP_DROPOUT_MEAN_S,
            outlier_rate_hz: MOCAP_OUTLIER_RATE_HZ,
            outlier_m: MOCAP_OUTLIER_M,
            tilt_deg: 0.0,
            tilt_axis: Vec3::X,
        }
    }
}

impl MocapConfig {
    /// A perfect mocap at `rate_hz`: no noise, no latency, no dropouts, no outliers, no tilt.
    pub fn ideal(rate_hz: u32) -> Self {
        Self {
            rate_hz,
            latency_s: 0.0,
            jitter_s: 0.0,
            position_noise_m: 0.0,
            orientation_noise_rad: 0.0,
            dropout_rate_hz: 0.0,
            dropout_mean_s: 0.0,
            outlier_rate_hz: 0.0,
            outlier_m: 0.0,
            tilt_deg: 0.0,
            tilt_axis: Vec3::X,
        }
    }
}

/// The air and the surroundings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Mean wind [m/s], world frame; acts through the rotor drag on the air velocity relative to
    /// the drone.
    pub wind_m_s: Vec3,
    /// Turbulence intensity σ of each wind component [m/s]: first-order Dryden gusts per drone
    /// and axis (length scales [`GUST_LENGTH_XY_M`], [`GUST_LENGTH_Z_M`]), added to the mean
    /// wind; 0: none.
    pub gust_m_s: f32,
    /// Ground effect near the floor and box tops (Cheeseman–Bennett, per rotor).
    pub ground_effect: bool,
    /// Downwash of a drone on the drones below it (a spreading Gaussian jet fitted to the
    /// Neural-Swarm measurements), recomputed every 10 ms.
    pub downwash: bool,
    /// Rotor-induced aerodynamic drag (gym-pybullet-drones model).
    pub rotor_drag: bool,
    /// A constant extra force on every drone at its centre of mass [N], world frame (the
    /// server's "wind" fault).
    pub extra_force_n: Vec3,
}

impl Default for EnvConfig {
    /// An indoor flight hall: still air (no mean wind, no gusts: Dryden's spectra describe the
    /// atmospheric boundary layer outdoors; indoors the air a drone meets is moved mostly by the
    /// other drones, which the downwash model covers), ground effect, downwash and rotor drag on.
    fn default() -> Self {
        Self {
            wind_m_s: Vec3::ZERO,
            gust_m_s: 0.0,
            ground_effect: true,
            downwash: true,
            rotor_drag: true,
            extra_force_n: Vec3::ZERO,
        }
    }
}

impl EnvConfig {
    /// Still air without ground effect or downwash (rotor drag on): closed-form physics.
    pub fn ideal() -> Self {
        Self {
            ground_effect: false,
            downwash: false,
            ..Self::default()
        }
    }
}

/// The radio between the ground station and the drones, as the world's pose stream and the
/// scenarios' commands see it (the server's own traffic goes through [`crate::radio::SimRadio`]).
/// Poses are broadcast unacknowledged: each pose frame is lost with chance `loss`, the rest
/// arrive `latency_s` later (on top of the mocap's latency and jitter), with
/// [`crate::MocapLink::Direct`] and [`crate::MocapLink::Crtp`] alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConfig {
    /// Chance that one transmission is lost, 0..1 [-] (poses are broadcasts: lost; commands are
    /// acknowledged: retried).
    pub loss: f32,
    /// One-way latency of a packet [s], at most 0.1 s.
    pub latency_s: f32,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            loss: RADIO_LOSS,
            latency_s: RADIO_LATENCY_S,
        }
    }
}

impl LinkConfig {
    /// A perfect link: nothing lost, no latency.
    pub fn ideal() -> Self {
        Self {
            loss: 0.0,
            latency_s: 0.0,
        }
    }
}

/// Battery and power-sensor model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryConfig {
    /// Capacity [mAh].
    pub capacity_mah: f32,
    /// Internal resistance [Ω].
    pub internal_resistance_ohm: f32,
    /// State of charge at start, 0..=1.
    pub initial_soc: f32,
    /// Electronics current [A].
    pub electronics_current_a: f32,
    /// Total current of a 0.033 kg hover at 3.7 V [A]; calibrates the motor power `∝ T^1.5`.
    pub hover_current_a: f32,
    /// Noise of the voltage reading, σ [V].
    pub voltage_noise_v: f32,
    /// Noise of the current reading, σ [A].
    pub current_noise_a: f32,
}

impl Default for BatteryConfig {
    fn default() -> Self {
        Self {
            capacity_mah: BATTERY_CAPACITY_MAH,
            internal_resistance_ohm: BATTERY_R_INT_OHM,
            initial_soc: 1.0,
            electronics_current_a: ELECTRONICS_CURRENT_A,
            hover_current_a: HOVER_CURRENT_A,
            voltage_noise_v: 0.005,
            current_noise_a: 0.01,
        }
    }
}

/// An axis-aligned box obstacle (table, shelf, landing pad) [m], world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxObstacle {
    /// Lowest corner [m].
    pub min_m: Vec3,
    /// Highest corner [m].
    pub max_m: Vec3,
}

impl BoxObstacle {
    /// A box standing on the floor, centred at `(x, y)`, with full sizes `size_m` [m].
    pub fn on_floor(center_x_m: f32, center_y_m: f32, size_m: Vec3) -> Self {
        let h = size_m * 0.5;
        Self {
            min_m: Vec3::new(center_x_m - h.x, center_y_m - h.y, 0.0),
            max_m: Vec3::new(center_x_m + h.x, center_y_m + h.y, size_m.z),
        }
    }
}

/// Everything about the world except the drones themselves.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// RNG seed; the same seed (and config) gives the same run, bit for bit.
    pub seed: u64,
    /// Physics rate [Hz], a multiple of 500 (1000, 2000, 4000, …).
    pub physics_hz: u32,
    /// Each drone's physical truth.
    pub plant: PlantConfig,
    /// IMU.
    pub imu: ImuConfig,
    /// Motion capture.
    pub mocap: MocapConfig,
    /// Battery.
    pub battery: BatteryConfig,
    /// Air, wind, ground effect, downwash.
    pub env: EnvConfig,
    /// The radio link of poses and commands.
    pub radio: LinkConfig,
    /// Static box obstacles.
    pub boxes: Vec<BoxObstacle>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            physics_hz: 1000,
            plant: PlantConfig::default(),
            imu: ImuConfig::default(),
            mocap: MocapConfig::default(),
            battery: BatteryConfig::default(),
            env: EnvConfig::default(),
            radio: LinkConfig::default(),
            boxes: Vec::new(),
        }
    }
}

impl WorldConfig {
    /// A noiseless, spread-free world (the controller's nominal plant with 0.033 kg, ideal IMU
    /// and mocap at 250 Hz, still air without ground effect or downwash, no radio loss): handy for tests that check physics against
    /// closed-form answers.
    pub fn ideal() -> Self {
        Self {
            plant: PlantConfig::nominal(),
            imu: ImuConfig::ideal(),
            mocap: MocapConfig::ideal(250),
            battery: BatteryConfig {
                voltage_noise_v: 0.0,
                current_noise_a: 0.0,
                ..BatteryConfig::default()
            },
            env: EnvConfig::ideal(),
            radio: LinkConfig::ideal(),
            ..Self::default()
        }
    }

    /// Checks every field; the world is built only from a valid config.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let hz = self.physics_hz;
        if hz == 0 || !hz.is_multiple_of(FIRMWARE_HZ) || hz > MAX_PHYSICS_HZ {
            return Err(ConfigError::PhysicsRate(hz));
        }
        let m = &self.mocap;
        if m.rate_hz == 0 || m.rate_hz > hz || !hz.is_multiple_of(m.rate_hz) {
            return Err(ConfigError::MocapRate(m.rate_hz));
        }
        check("mocap.latency_s", m.latency_s, 0.0, 1.0)?;
        check("mocap.jitter_s", m.jitter_s, 0.0, 0.1)?;
        check("radio.latency_s", self.radio.latency_s, 0.0, 0.1)?;
        check("radio.loss", self.radio.loss, 0.0, 1.0)?;
        let in_flight_s = m.latency_s + m.jitter_s + self.radio.latency_s;
        let frames_in_flight = (in_flight_s * m.rate_hz as f32).ceil() as usize + 1;
        if frames_in_flight > MOCAP_QUEUE_CAPACITY {
            return Err(ConfigError::MocapLatency(in_flight_s));
        }
        check("mocap.position_noise_m", m.position_noise_m, 0.0, 1.0)?;
        check(
            "mocap.orientation_noise_rad",
            m.orientation_noise_rad,
            0.0,
            1.0,
        )?;
        check("mocap.dropout_rate_hz", m.dropout_rate_hz, 0.0, 1000.0)?;
        check("mocap.dropout_mean_s", m.dropout_mean_s, 0.0, 60.0)?;
        check("mocap.outlier_rate_hz", m.outlier_rate_hz, 0.0, 1000.0)?;
        check("mocap.outlier_m", m.outlier_m, 0.0, 10.0)?;
        check("mocap.tilt_deg", m.tilt_deg, -90.0, 90.0)?;
        check_vec("mocap.tilt_axis", m.tilt_axis, 1e6)?;
        let axis_ok = m.tilt_axis.z == 0.0 && m.tilt_axis.try_normalize().is_some();
        if !axis_ok {
            return Err(ConfigError::Value {
                field: "mocap.tilt_axis",
                value: f64::from(m.tilt_axis.z),
            });
        }
        self.plant.validate()?;
        let i = &self.imu;
        check("imu.gyro_noise_rad_s", i.gyro_noise_rad_s, 0.0, 10.0)?;
        check("imu.gyro_bias_max_rad_s", i.gyro_bias_max_rad_s, 0.0, 10.0)?;
        check(
            "imu.gyro_bias_walk_rad_s2",
            i.gyro_bias_walk_rad_s2,
            0.0,
            1.0,
        )?;
        check("imu.accel_noise_m_s2", i.accel_noise_m_s2, 0.0, 100.0)?;
        check("imu.accel_bias_max_m_s2", i.accel_bias_max_m_s2, 0.0, 100.0)?;
        check("imu.vibration_m_s2", i.vibration_m_s2, 0.0, 100.0)?;
        check("imu.delay_s", i.delay_s, 0.0, MAX_IMU_DELAY_S)?;
        let e = &self.env;
        check_vec("env.wind_m_s", e.wind_m_s, 20.0)?;
        check("env.gust_m_s", e.gust_m_s, 0.0, 10.0)?;
        check_vec("env.extra_force_n", e.extra_force_n, 100.0)?;
        let b = &self.battery;
        check("battery.capacity_mah", b.capacity_mah, 1.0, 1e6)?;
        check(
            "battery.internal_resistance_ohm",
            b.internal_resistance_ohm,
            0.0,
            10.0,
        )?;
        check("battery.initial_soc", b.initial_soc, 0.0, 1.0)?;
        check(
            "battery.electronics_current_a",
            b.electronics_current_a,
            0.0,
            10.0,
        )?;
        check(
            "battery.hover_current_a",
            b.hover_current_a,
            b.electronics_current_a,
            100.0,
        )?;
        check("battery.voltage_noise_v", b.voltage_noise_v, 0.0, 1.0)?;
        check("battery.current_noise_a", b.current_noise_a, 0.0, 10.0)?;
        for bx in &self.boxes {
            check_vec("boxes.min_m", bx.min_m, 1e5)?;
            check_vec("boxes.max_m", bx.max_m, 1e5)?;
            let d = bx.max_m - bx.min_m;
            if !(d.x > 0.0 && d.y > 0.0 && d.z > 0.0) {
                return Err(ConfigError::Value {
                    field: "boxes (max must exceed min)",
                    value: f64::from(d.x.min(d.y).min(d.z)),
                });
            }
        }
        Ok(())
    }
}

/// One drone to put into the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneSpawn {
    /// Initial centre-of-mass position [m], world frame.
    pub position_m: Vec3,
    /// Initial heading [rad] (level attitude).
    pub yaw_rad: f32,
    /// Firmware parameters of this drone.
    pub params: Params,
    /// Fixed rotation of the mocap marker body against the IMU body: rotates marker-frame vectors
    /// into the body frame (identity: marker frame = body frame).
    pub body_from_marker: Quat,
}

impl DroneSpawn {
    /// A drone at `position_m`, heading 0, default firmware parameters, marker = body frame.
    pub fn at(position_m: Vec3) -> Self {
        Self {
            position_m,
            yaw_rad: 0.0,
            params: Params::default(),
            body_from_marker: Quat::IDENTITY,
        }
    }

    /// A drone resting level on the floor at `(x, y)`: its centre of mass at the foot depth less
    /// the static sag of the contact springs, so it starts in equilibrium.
    pub fn on_ground(x_m: f32, y_m: f32) -> Self {
        Self::at(Vec3::new(x_m, y_m, rest_height_m()))
    }

    /// The same spawn with other firmware parameters.
    pub fn with_params(mut self, params: Params) -> Self {
        self.params = params;
        self
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_vec("spawn.position_m", self.position_m, 1e5)?;
        check("spawn.yaw_rad", self.yaw_rad, -1e3, 1e3)?;
        if self.body_from_marker.try_normalize().is_none() {
            return Err(ConfigError::Value {
                field: "spawn.body_from_marker",
                value: f64::from(self.body_from_marker.w),
            });
        }
        Ok(())
    }
}

/// Height of the centre of mass of a drone resting level on a surface [m]: foot depth less the
/// static sag `g/ω_n²` of the contact springs (independent of the mass).
pub fn rest_height_m() -> f32 {
    FOOT_DEPTH_M - GRAVITY_M_S2 / (CONTACT_OMEGA_N_RAD_S * CONTACT_OMEGA_N_RAD_S)
}
