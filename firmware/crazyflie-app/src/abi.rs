//! The structs the stock Crazyflie firmware hands an out-of-tree controller and estimator,
//! defined on our side with the layout of its public headers (release 2026.08,
//! `src/modules/interface/stabilizer_types.h`, `src/hal/interface/imu_types.h`,
//! `src/modules/interface/estimator/estimator.h`), for the Cortex-M4F EABI: `float` and `int`
//! 4 bytes aligned 4, `uint64_t` aligned 8, `bool` 1 byte, and enums as small as their values:
//! one byte for every enum here (`arm-none-eabi-gcc` enables `-fshort-enums` by default, and the
//! firmware does not turn it off; `c/layout_check.c` confirms it against the headers).
//!
//! Units are the stock firmware's, not ours (`docs/crazyflie-app.md` lists them with their
//! source): degrees, deg/s, g, and a legacy pitch sign in `state_t`. Nothing here converts:
//! [`crate::units`] is the one place that does. Enum-typed C fields are kept as raw `u8` so that
//! a value we do not know is read as data, not as an invalid Rust enum.

/// `attitude_t`: Euler angles with a timestamp [deg] (or [deg/s] as a rate).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Attitude {
    /// Time the value was computed [ms] (unused here).
    pub timestamp: u32,
    /// Roll [deg].
    pub roll: f32,
    /// Pitch [deg] (legacy sign in `state_t`: positive nose up).
    pub pitch: f32,
    /// Yaw [deg].
    pub yaw: f32,
}

/// `struct vec3_s` (`point_t`, `velocity_t`, `acc_t`, `jerk_t`): x, y, z with a timestamp.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3Stamped {
    /// Time the value was computed [ms] (unused here).
    pub timestamp: u32,
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

/// `quaternion_t`: `x, y, z, w` (the union's `q0..q3` are the same four floats in that order).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Quaternion {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w.
    pub w: f32,
}

/// `Axis3f`: three floats.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Axis3f {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

/// `baro_t`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Baro {
    /// Pressure [mbar].
    pub pressure: f32,
    /// Temperature [°C].
    pub temperature: f32,
    /// Altitude above sea level [m].
    pub asl: f32,
}

/// `sensorData_t` (without `LOG_SEC_IMU`, which the stock build does not define).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorData {
    /// Specific force, body frame [g] (reads +1 on z at rest, level).
    pub acc: Axis3f,
    /// Body rate, right-handed about body x, y, z [deg/s].
    pub gyro: Axis3f,
    /// Magnetometer [gauss] (unused).
    pub mag: Axis3f,
    /// Barometer (unused).
    pub baro: Baro,
    /// Time of the IMU interrupt [µs].
    pub interrupt_timestamp: u64,
}

/// `state_t`: the state estimate the stock loop passes around.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Roll, pitch, yaw [deg], legacy CF2 convention: pitch inverted (positive nose up).
    pub attitude: Attitude,
    /// Attitude quaternion, body → world.
    pub attitude_quaternion: Quaternion,
    /// Position [m], world frame (z up).
    pub position: Vec3Stamped,
    /// Velocity [m/s], world frame.
    pub velocity: Vec3Stamped,
    /// Acceleration [g], world frame, with gravity removed from z (0 at rest).
    pub acc: Vec3Stamped,
}

/// `control_mode_t`: legacy (int16 roll/pitch/yaw, float thrust).
pub const CONTROL_MODE_LEGACY: u8 = 0;
/// `control_mode_t`: collective thrust [N] and body torques [N·m].
pub const CONTROL_MODE_FORCE_TORQUE: u8 = 1;
/// `control_mode_t`: one normalised force per motor, 0..1.
pub const CONTROL_MODE_FORCE: u8 = 2;

/// `control_t`: the controller's output. The C struct is a union of three views over the first
/// 16 bytes; here the 16 bytes are four `u32` words and the views are accessors.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Control {
    /// The union's storage (legacy: `int16 roll, pitch, yaw` at bytes 0, 2, 4 and `float
    /// thrust` at 8; force-torque: `float thrustSi, torqueX, torqueY, torqueZ`; force: `float
    /// normalizedForces[4]`).
    pub words: [u32; 4],
    /// `controlMode` (`CONTROL_MODE_*`; one byte, then 3 bytes of padding).
    pub control_mode: u8,
}

impl Control {
    /// A force-mode output: each motor's force as a fraction of its maximum, 0..1.
    pub fn force(normalized: [f32; 4]) -> Self {
        Self {
            words: normalized.map(f32::to_bits),
            control_mode: CONTROL_MODE_FORCE,
        }
    }

    /// The four floats of the force and force-torque views.
    pub fn floats(&self) -> [f32; 4] {
        self.words.map(f32::from_bits)
    }

    /// The legacy view: `(roll, pitch, yaw, thrust)`.
    pub fn legacy(&self) -> (i16, i16, i16, f32) {
        let w0 = self.words[0].to_le_bytes();
        let w1 = self.words[1].to_le_bytes();
        (
            i16::from_le_bytes([w0[0], w0[1]]),
            i16::from_le_bytes([w0[2], w0[3]]),
            i16::from_le_bytes([w1[0], w1[1]]),
            f32::from_bits(self.words[2]),
        )
    }
}

/// `stab_mode_t`: the axis is not controlled.
pub const MODE_DISABLE: u8 = 0;
/// `stab_mode_t`: absolute value (position, angle).
pub const MODE_ABS: u8 = 1;
/// `stab_mode_t`: rate (velocity, angular rate).
pub const MODE_VELOCITY: u8 = 2;

/// `setpoint_mode_t`: one `stab_mode_t` (one byte) per axis (`MODE_*`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetpointMode {
    /// x.
    pub x: u8,
    /// y.
    pub y: u8,
    /// z.
    pub z: u8,
    /// roll.
    pub roll: u8,
    /// pitch.
    pub pitch: u8,
    /// yaw.
    pub yaw: u8,
    /// quaternion attitude.
    pub quat: u8,
}

/// `setpoint_t`: what the stock commander asks for.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Setpoint {
    /// Time the setpoint was set [ms].
    pub timestamp: u32,
    /// Attitude [deg] (pitch in the legacy sign: positive nose up).
    pub attitude: Attitude,
    /// Attitude rate [deg/s].
    pub attitude_rate: Attitude,
    /// Attitude as a quaternion.
    pub attitude_quaternion: Quaternion,
    /// Thrust, in the legacy PWM-like scale 0..65535.
    pub thrust: f32,
    /// Position [m].
    pub position: Vec3Stamped,
    /// Velocity [m/s] (world frame, or body frame when `velocity_body`).
    pub velocity: Vec3Stamped,
    /// Acceleration [m/s²].
    pub acceleration: Vec3Stamped,
    /// Jerk [m/s³].
    pub jerk: Vec3Stamped,
    /// `velocity` is given in the body (yaw) frame.
    pub velocity_body: bool,
    /// Which fields are in force.
    pub mode: SetpointMode,
}

/// `MeasurementType` of a pose (`poseMeasurement_t`).
pub const MEASUREMENT_POSE: u8 = 2;
/// `MeasurementType` of a position (`positionMeasurement_t`).
pub const MEASUREMENT_POSITION: u8 = 1;

/// `measurement_t`: a type and a union of every measurement kind. Only the pose and the
/// position are read; the union's storage is the largest member's (44 bytes: the sweep-angle
/// and TDoA measurements), so the whole struct is 48 bytes, as `estimatorDequeue` writes it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Measurement {
    /// `MeasurementType` (`MEASUREMENT_*`; one byte, then padding up to the union).
    pub kind: u8,
    /// The union's storage.
    pub data: [u32; 11],
}

/// `poseMeasurement_t`: position [m], orientation, standard deviations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseMeasurement {
    /// Position [m].
    pub pos: [f32; 3],
    /// Orientation `x, y, z, w`.
    pub quat: Quaternion,
    /// Position standard deviation [m].
    pub std_dev_pos: f32,
    /// Orientation standard deviation.
    pub std_dev_quat: f32,
}

impl Measurement {
    /// A pose measurement (as the stock localization service enqueues an external pose).
    pub fn pose(p: &PoseMeasurement) -> Self {
        let mut data = [0u32; 11];
        let f = [
            p.pos[0],
            p.pos[1],
            p.pos[2],
            p.quat.x,
            p.quat.y,
            p.quat.z,
            p.quat.w,
            p.std_dev_pos,
            p.std_dev_quat,
        ];
        for (d, v) in data.iter_mut().zip(f) {
            *d = v.to_bits();
        }
        Self {
            kind: MEASUREMENT_POSE,
            data,
        }
    }

    /// A position-only measurement (`positionMeasurement_t`: x, y, z [m], stdDev, source).
    pub fn position(pos: [f32; 3], std_dev: f32) -> Self {
        let mut data = [0u32; 11];
        for (d, v) in data.iter_mut().zip([pos[0], pos[1], pos[2], std_dev]) {
            *d = v.to_bits();
        }
        Self {
            kind: MEASUREMENT_POSITION,
            data,
        }
    }

    fn f(&self, i: usize) -> f32 {
        f32::from_bits(self.data.get(i).copied().unwrap_or(0))
    }

    /// The pose, when this is one: `poseMeasurement_t` is `float pos[3]` at 0, `quaternion_t`
    /// at 12, `stdDevPos` at 28, `stdDevQuat` at 32 (bytes into the union).
    pub fn as_pose(&self) -> Option<PoseMeasurement> {
        (self.kind == MEASUREMENT_POSE).then(|| PoseMeasurement {
            pos: [self.f(0), self.f(1), self.f(2)],
            quat: Quaternion {
                x: self.f(3),
                y: self.f(4),
                z: self.f(5),
                w: self.f(6),
            },
            std_dev_pos: self.f(7),
            std_dev_quat: self.f(8),
        })
    }

    /// The position, when this is a position measurement (`x, y, z` at 0, 4, 8).
    pub fn as_position(&self) -> Option<[f32; 3]> {
        (self.kind == MEASUREMENT_POSITION).then(|| [self.f(0), self.f(1), self.f(2)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    // Figures derived by hand from the 2026.08 headers under the EABI rules in the module doc;
    // `c/layout_check.c` asserts the same figures against the real headers with the C compiler
    // (`cargo xtask crazyflie-app` with CRAZYFLIE_FIRMWARE_DIR).

    #[test]
    fn small_structs_have_the_header_layout() {
        assert_eq!(size_of::<Attitude>(), 16);
        assert_eq!(offset_of!(Attitude, roll), 4);
        assert_eq!(offset_of!(Attitude, yaw), 12);
        assert_eq!(size_of::<Vec3Stamped>(), 16);
        assert_eq!(offset_of!(Vec3Stamped, x), 4);
        assert_eq!(size_of::<Quaternion>(), 16);
        assert_eq!(offset_of!(Quaternion, w), 12);
        assert_eq!(size_of::<Axis3f>(), 12);
        assert_eq!(size_of::<Baro>(), 12);
    }

    #[test]
    fn sensor_data_has_the_header_layout() {
        assert_eq!(offset_of!(SensorData, acc), 0);
        assert_eq!(offset_of!(SensorData, gyro), 12);
        assert_eq!(offset_of!(SensorData, mag), 24);
        assert_eq!(offset_of!(SensorData, baro), 36);
        // uint64_t is 8-aligned on the EABI (and on x86-64): 48, not 48 + padding.
        assert_eq!(offset_of!(SensorData, interrupt_timestamp), 48);
        assert_eq!(size_of::<SensorData>(), 56);
        assert_eq!(align_of::<SensorData>(), 8);
    }

    #[test]
    fn state_has_the_header_layout() {
        assert_eq!(offset_of!(State, attitude), 0);
        assert_eq!(offset_of!(State, attitude_quaternion), 16);
        assert_eq!(offset_of!(State, position), 32);
        assert_eq!(offset_of!(State, velocity), 48);
        assert_eq!(offset_of!(State, acc), 64);
        assert_eq!(size_of::<State>(), 80);
    }

    #[test]
    fn control_has_the_header_layout() {
        assert_eq!(offset_of!(Control, words), 0);
        assert_eq!(offset_of!(Control, control_mode), 16);
        assert_eq!(size_of::<Control>(), 20);
        let c = Control::force([0.25, 0.5, 0.75, 1.0]);
        assert_eq!(c.floats(), [0.25, 0.5, 0.75, 1.0]);
        assert_eq!(c.control_mode, CONTROL_MODE_FORCE);
        // Legacy view: int16 roll at byte 0, pitch at 2, yaw at 4, float thrust at 8.
        let mut l = Control::default();
        l.words[0] = u32::from_le_bytes([0x01, 0x00, 0xFE, 0xFF]);
        l.words[1] = u32::from_le_bytes([0x03, 0x00, 0, 0]);
        l.words[2] = 1000.0f32.to_bits();
        assert_eq!(l.legacy(), (1, -2, 3, 1000.0));
    }

    #[test]
    fn setpoint_has_the_header_layout() {
        assert_eq!(size_of::<SetpointMode>(), 7);
        assert_eq!(offset_of!(Setpoint, timestamp), 0);
        assert_eq!(offset_of!(Setpoint, attitude), 4);
        assert_eq!(offset_of!(Setpoint, attitude_rate), 20);
        assert_eq!(offset_of!(Setpoint, attitude_quaternion), 36);
        assert_eq!(offset_of!(Setpoint, thrust), 52);
        assert_eq!(offset_of!(Setpoint, position), 56);
        assert_eq!(offset_of!(Setpoint, velocity), 72);
        assert_eq!(offset_of!(Setpoint, acceleration), 88);
        assert_eq!(offset_of!(Setpoint, jerk), 104);
        assert_eq!(offset_of!(Setpoint, velocity_body), 120);
        // Short enums: the seven modes are bytes right after the bool.
        assert_eq!(offset_of!(Setpoint, mode), 121);
        assert_eq!(
            offset_of!(Setpoint, mode) + offset_of!(SetpointMode, yaw),
            126
        );
        assert_eq!(size_of::<Setpoint>(), 128);
    }

    #[test]
    fn measurement_has_the_header_layout_and_round_trips() {
        assert_eq!(offset_of!(Measurement, data), 4);
        assert_eq!(size_of::<Measurement>(), 48);
        let p = PoseMeasurement {
            pos: [1.0, 2.0, 3.0],
            quat: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.6,
                w: 0.8,
            },
            std_dev_pos: 0.01,
            std_dev_quat: 0.0045,
        };
        let m = Measurement::pose(&p);
        assert_eq!(m.as_pose(), Some(p));
        assert_eq!(m.as_position(), None);
        let q = Measurement::position([4.0, 5.0, 6.0], 0.01);
        assert_eq!(q.as_position(), Some([4.0, 5.0, 6.0]));
        assert_eq!(q.as_pose(), None);
    }
}
