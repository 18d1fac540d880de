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
pub const MOCAP_QUEUE_CAPACITY: usize = 16;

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
    /// Drawn uniformly in `[min_kg, max_kg]` per drone (real CF2.x: 0.029–0.039 kg with decks).
    Uniform {
        /// Lightest [kg].
        min_kg: f32,
        /// Heaviest [kg].
        max_kg: f32,
    },
}

impl Default for MassModel {
    fn default() -> Self {
        Self::Uniform {
            min_kg: 0.029,
            max_kg: 0.039,
        }
    }
}

/// Motor model options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorConfig {
    /// First-order time constant of the rotor speed [s] (see [`MOTOR_TIME_CONSTANT_S`]).
    pub time_constant_s: f32,
    /// Half-width of the uniform per-motor thrust-gain spread (0.03 = ±3 %) [-].
    pub thrust_gain_spread: f32,
}

impl Default for MotorConfig {
    fn default() -> Self {
        Self {
            time_constant_s: MOTOR_TIME_CONSTANT_S,
            thrust_gain_spread: 0.03,
        }
    }
}

/// IMU noise and bias (BMI088 on a CF2.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuConfig {
    /// Gyro white noise per sample, σ [rad/s].
    pub gyro_noise_rad_s: f32,
    /// Largest constant gyro bias per axis (uniform in ±this) [rad/s].
    pub gyro_bias_max_rad_s: f32,
    /// Accelerometer white noise per sample, σ [m/s²].
    pub accel_noise_m_s2: f32,
    /// Largest constant accelerometer bias per axis [m/s²].
    pub accel_bias_max_m_s2: f32,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: 0.01,
            gyro_bias_max_rad_s: 0.01,
            accel_noise_m_s2: 0.15,
            accel_bias_max_m_s2: 0.05,
        }
    }
}

impl ImuConfig {
    /// A perfect IMU: no noise, no bias.
    pub fn ideal() -> Self {
        Self {
            gyro_noise_rad_s: 0.0,
            gyro_bias_max_rad_s: 0.0,
            accel_noise_m_s2: 0.0,
            accel_bias_max_m_s2: 0.0,
        }
    }
}

/// Motion-capture model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapConfig {
    /// Frame rate [Hz]; must divide the physics rate (Vicon in the paper: 250 Hz).
    pub rate_hz: u32,
    /// Latency from sample to arrival at the drone [s]; the pose arrives on the first firmware
    /// tick at or after `sample time + latency`.
    pub latency_s: f32,
    /// Position noise per frame and axis, σ [m].
    pub position_noise_m: f32,
    /// Orientation noise per frame and axis (small rotation vector), σ [rad].
    pub orientation_noise_rad: f32,
    /// Gilbert–Elliott occlusion: chance per frame to enter a dropout [-].
    pub dropout_enter_prob: f32,
    /// Gilbert–Elliott occlusion: mean dropout length [frames] (≥ 1).
    pub dropout_mean_frames: f32,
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
            latency_s: 0.008,
            position_noise_m: 0.0005,
            orientation_noise_rad: 0.1f32.to_radians(),
            dropout_enter_prob: 0.01,
            dropout_mean_frames: 3.0,
            tilt_deg: 0.0,
            tilt_axis: Vec3::X,
        }
    }
}

impl MocapConfig {
    /// A perfect mocap at `rate_hz`: no noise, no latency, no dropouts, no tilt.
    pub fn ideal(rate_hz: u32) -> Self {
        Self {
            rate_hz,
            latency_s: 0.0,
            position_noise_m: 0.0,
            orientation_noise_rad: 0.0,
            dropout_enter_prob: 0.0,
            dropout_mean_frames: 1.0,
            tilt_deg: 0.0,
            tilt_axis: Vec3::X,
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
    /// Vehicle mass model.
    pub mass: MassModel,
    /// Motors.
    pub motor: MotorConfig,
    /// IMU.
    pub imu: ImuConfig,
    /// Motion capture.
    pub mocap: MocapConfig,
    /// Battery.
    pub battery: BatteryConfig,
    /// Rotor-induced aerodynamic drag on (gym-pybullet-drones model).
    pub aero_drag: bool,
    /// Constant wind, as a force on every drone [N], world frame.
    pub wind_force_n: Vec3,
    /// Static box obstacles.
    pub boxes: Vec<BoxObstacle>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            physics_hz: 1000,
            mass: MassModel::default(),
            motor: MotorConfig::default(),
            imu: ImuConfig::default(),
            mocap: MocapConfig::default(),
            battery: BatteryConfig::default(),
            aero_drag: true,
            wind_force_n: Vec3::ZERO,
            boxes: Vec::new(),
        }
    }
}

impl WorldConfig {
    /// A noiseless, spread-free world (fixed 0.033 kg mass, ideal IMU and mocap at 250 Hz):
    /// handy for tests that check physics against closed-form answers.
    pub fn ideal() -> Self {
        Self {
            mass: MassModel::Fixed(0.033),
            motor: MotorConfig {
                thrust_gain_spread: 0.0,
                ..MotorConfig::default()
            },
            imu: ImuConfig::ideal(),
            mocap: MocapConfig::ideal(250),
            battery: BatteryConfig {
                voltage_noise_v: 0.0,
                current_noise_a: 0.0,
                ..BatteryConfig::default()
            },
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
        let frames_in_flight = (m.latency_s * m.rate_hz as f32).ceil() as usize + 1;
        if frames_in_flight > MOCAP_QUEUE_CAPACITY {
            return Err(ConfigError::MocapLatency(m.latency_s));
        }
        check("mocap.position_noise_m", m.position_noise_m, 0.0, 1.0)?;
        check(
            "mocap.orientation_noise_rad",
            m.orientation_noise_rad,
            0.0,
            1.0,
        )?;
        check("mocap.dropout_enter_prob", m.dropout_enter_prob, 0.0, 1.0)?;
        check("mocap.dropout_mean_frames", m.dropout_mean_frames, 1.0, 1e6)?;
        check("mocap.tilt_deg", m.tilt_deg, -90.0, 90.0)?;
        check_vec("mocap.tilt_axis", m.tilt_axis, 1e6)?;
        let axis_ok = m.tilt_axis.z == 0.0 && m.tilt_axis.try_normalize().is_some();
        if !axis_ok {
            return Err(ConfigError::Value {
                field: "mocap.tilt_axis",
                value: f64::from(m.tilt_axis.z),
            });
        }
        match self.mass {
            MassModel::Fixed(kg) => check("mass", kg, 0.005, 1.0)?,
            MassModel::Uniform { min_kg, max_kg } => {
                check("mass.min_kg", min_kg, 0.005, 1.0)?;
                check("mass.max_kg", max_kg, min_kg, 1.0)?;
            }
        }
        check(
            "motor.time_constant_s",
            self.motor.time_constant_s,
            1e-4,
            10.0,
        )?;
        check(
            "motor.thrust_gain_spread",
            self.motor.thrust_gain_spread,
            0.0,
            0.5,
        )?;
        let i = &self.imu;
        check("imu.gyro_noise_rad_s", i.gyro_noise_rad_s, 0.0, 10.0)?;
        check("imu.gyro_bias_max_rad_s", i.gyro_bias_max_rad_s, 0.0, 10.0)?;
        check("imu.accel_noise_m_s2", i.accel_noise_m_s2, 0.0, 100.0)?;
        check("imu.accel_bias_max_m_s2", i.accel_bias_max_m_s2, 0.0, 100.0)?;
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
        check_vec("wind_force_n", self.wind_force_n, 100.0)?;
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
