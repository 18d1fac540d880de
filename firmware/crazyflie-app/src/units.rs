//! The one place where the stock firmware's units and frames meet ours (`docs/crazyflie-app.md`,
//! "Units and frames"): degrees ↔ radians, g ↔ m/s², the legacy pitch sign, quaternion order
//! `x, y, z, w` ↔ `w, x, y, z`, and per-motor thrust [N] ↔ the normalised force of
//! `controlModeForce`. Every other module of the app works in our units only.

use swarmdeck_firmware::{ImuSample, ManualInput, MocapPose, Quat, Telemetry, Vec3};

use crate::abi::{Control, PoseMeasurement, SensorData, Setpoint, State, Vec3Stamped};

/// The stock firmware's g [m/s²] (it scales its `acc` fields with 9.81).
pub const STOCK_G_M_S2: f32 = 9.81;
const DEG_PER_RAD: f32 = 180.0 / core::f32::consts::PI;
const RAD_PER_DEG: f32 = core::f32::consts::PI / 180.0;

/// [deg] → [rad].
#[inline]
pub fn rad(deg: f32) -> f32 {
    deg * RAD_PER_DEG
}

/// [rad] → [deg].
#[inline]
pub fn deg(rad: f32) -> f32 {
    rad * DEG_PER_RAD
}

/// The IMU sample of `sensorData_t`: gyro [deg/s] → [rad/s], accelerometer [g] → [m/s²]; both
/// are in the body frame (x forward, y left, z up) on both sides.
pub fn imu_from_sensors(s: &SensorData) -> ImuSample {
    ImuSample {
        gyro_rad_s: Vec3::new(rad(s.gyro.x), rad(s.gyro.y), rad(s.gyro.z)),
        accel_m_s2: Vec3::new(
            s.acc.x * STOCK_G_M_S2,
            s.acc.y * STOCK_G_M_S2,
            s.acc.z * STOCK_G_M_S2,
        ),
    }
}

/// A stock quaternion (`x, y, z, w`) as ours (`w, x, y, z`), normalised; `None` if it is not
/// finite or has no length.
pub fn quat_from_stock(q: &crate::abi::Quaternion) -> Option<Quat> {
    let q = Quat::new(q.w, q.x, q.y, q.z);
    if !q.is_finite() || q.norm_squared() < 1e-6 {
        return None;
    }
    q.try_normalize()
}

/// An external pose (`poseMeasurement_t`, [m] and `x, y, z, w`) as our mocap pose; `None` for
/// non-finite numbers (the firmware's own checks then see no pose).
pub fn pose_from_stock(p: &PoseMeasurement) -> Option<MocapPose> {
    let position_m = Vec3::new(p.pos[0], p.pos[1], p.pos[2]);
    if !position_m.is_finite() {
        return None;
    }
    Some(MocapPose {
        position_m,
        mocap_from_marker: quat_from_stock(&p.quat)?,
    })
}

fn stamped(v: Vec3) -> Vec3Stamped {
    Vec3Stamped {
        timestamp: 0,
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// Writes our estimate into `state_t`: Euler angles [deg] with the legacy pitch (positive nose
/// up, the negative of our right-handed pitch), the quaternion as `x, y, z, w`, position [m] and
/// velocity [m/s]. `state.acc` [g] is left at zero: our estimator keeps no world acceleration
/// (nothing of the stock loop that runs beside our controller reads it).
pub fn fill_state(t: &Telemetry, position_m: Vec3, state: &mut State) {
    let q = t.world_from_body;
    let (roll, pitch, yaw) = q.to_euler_zyx();
    state.attitude.roll = deg(roll);
    state.attitude.pitch = -deg(pitch);
    state.attitude.yaw = deg(yaw);
    state.attitude_quaternion = crate::abi::Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    };
    state.position = stamped(position_m);
    state.velocity = stamped(t.velocity_m_s);
    state.acc = stamped(Vec3::ZERO);
}

/// Position [m] of a setpoint.
pub fn setpoint_position_m(s: &Setpoint) -> Vec3 {
    Vec3::new(s.position.x, s.position.y, s.position.z)
}

/// Velocity [m/s] of a setpoint, in the world frame (`velocity_body` rotated by `yaw_rad`).
pub fn setpoint_velocity_m_s(s: &Setpoint, yaw_rad: f32) -> Vec3 {
    let v = Vec3::new(s.velocity.x, s.velocity.y, s.velocity.z);
    if s.velocity_body {
        let (sn, cs) = (libm::sinf(yaw_rad), libm::cosf(yaw_rad));
        Vec3::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y, v.z)
    } else {
        v
    }
}

/// Acceleration [m/s²] of a setpoint (same unit on both sides).
pub fn setpoint_acceleration_m_s2(s: &Setpoint) -> Vec3 {
    Vec3::new(s.acceleration.x, s.acceleration.y, s.acceleration.z)
}

/// Heading [rad] of a setpoint's attitude quaternion (`mode.quat`).
pub fn setpoint_quat_yaw_rad(s: &Setpoint) -> Option<f32> {
    quat_from_stock(&s.attitude_quaternion).map(|q| q.to_euler_zyx().2)
}

/// Heading [rad] of `attitude.yaw` [deg] (`mode.yaw` absolute).
pub fn setpoint_yaw_rad(s: &Setpoint) -> f32 {
    rad(s.attitude.yaw)
}

/// Heading rate [rad/s] of `attitudeRate.yaw` [deg/s] (`mode.yaw` velocity).
pub fn setpoint_yaw_rate_rad_s(s: &Setpoint) -> f32 {
    rad(s.attitude_rate.yaw)
}

/// Manual attitude input from a roll/pitch setpoint: roll [deg] as is, pitch [deg] from the
/// legacy sign (positive nose up) to ours (positive nose down), yaw rate [deg/s] as is (the
/// stock commander already undid its wire inversion), thrust 0..60000 saturated into `u16`.
pub fn manual_from_setpoint(s: &Setpoint) -> ManualInput {
    ManualInput {
        roll_deg: s.attitude.roll,
        pitch_deg: -s.attitude.pitch,
        yaw_rate_deg_s: s.attitude_rate.yaw,
        thrust: if s.thrust.is_finite() {
            s.thrust.clamp(0.0, 65535.0) as u16
        } else {
            0
        },
    }
}

/// `controlModeForce` from our per-motor thrust [N]: each motor's force as a fraction of the
/// platform's maximum per motor `thrust_max_n` [N] (`powerDistributionGetMaxThrust() / 4`), the
/// scale the stock battery compensation reads it in.
pub fn control_from_motor_thrust(motor_thrust_n: [f32; 4], thrust_max_n: f32) -> Control {
    let inv = if thrust_max_n > 0.0 && thrust_max_n.is_finite() {
        1.0 / thrust_max_n
    } else {
        0.0
    };
    Control::force(motor_thrust_n.map(|t| {
        let f = t * inv;
        if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abi::{Attitude, Axis3f, Quaternion};

    #[test]
    fn sensors_convert_degrees_and_g() {
        let s = SensorData {
            acc: Axis3f {
                x: 0.0,
                y: 0.0,
                z: 1.0,
            },
            gyro: Axis3f {
                x: 180.0,
                y: -90.0,
                z: 57.29578,
            },
            ..SensorData::default()
        };
        let imu = imu_from_sensors(&s);
        assert!((imu.gyro_rad_s.x - core::f32::consts::PI).abs() < 1e-6);
        assert!((imu.gyro_rad_s.y + core::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((imu.gyro_rad_s.z - 1.0).abs() < 1e-5);
        assert_eq!(imu.accel_m_s2, Vec3::new(0.0, 0.0, 9.81));
    }

    #[test]
    fn state_uses_degrees_and_the_legacy_pitch() {
        // Nose down by 10° (positive right-handed pitch about body y-left).
        let q = Quat::from_axis_angle(Vec3::Y, rad(10.0));
        let t = Telemetry {
            world_from_body: q,
            ..Telemetry::default()
        };
        let mut s = State::default();
        fill_state(&t, Vec3::new(1.0, 2.0, 3.0), &mut s);
        assert!((s.attitude.pitch + 10.0).abs() < 1e-3, "{:?}", s.attitude);
        assert!(s.attitude.roll.abs() < 1e-3);
        assert_eq!((s.position.x, s.position.y, s.position.z), (1.0, 2.0, 3.0));
        assert_eq!(s.attitude_quaternion.w, q.w);
        assert_eq!(s.attitude_quaternion.y, q.y);
    }

    #[test]
    fn manual_input_undoes_the_legacy_pitch() {
        let s = Setpoint {
            attitude: Attitude {
                timestamp: 0,
                roll: 5.0,
                pitch: 7.0,
                yaw: 0.0,
            },
            thrust: 70000.0,
            ..Setpoint::default()
        };
        let m = manual_from_setpoint(&s);
        assert_eq!((m.roll_deg, m.pitch_deg, m.thrust), (5.0, -7.0, 65535));
    }

    #[test]
    fn poses_reject_garbage_and_reorder_the_quaternion() {
        let mut p = PoseMeasurement {
            pos: [1.0, 2.0, 3.0],
            quat: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.6,
                w: 0.8,
            },
            ..PoseMeasurement::default()
        };
        let m = pose_from_stock(&p).unwrap();
        assert_eq!(m.mocap_from_marker.w, 0.8);
        assert_eq!(m.mocap_from_marker.z, 0.6);
        p.pos[1] = f32::NAN;
        assert_eq!(pose_from_stock(&p), None);
        p.pos[1] = 0.0;
        p.quat = Quaternion::default();
        assert_eq!(pose_from_stock(&p), None);
    }

    #[test]
    fn motor_thrust_becomes_a_clamped_fraction() {
        let c = control_from_motor_thrust([0.06, 0.12, 0.2, f32::NAN], 0.12);
        assert_eq!(c.floats(), [0.5, 1.0, 1.0, 0.0]);
        assert_eq!(control_from_motor_thrust([0.1; 4], 0.0).floats(), [0.0; 4]);
    }

    #[test]
    fn body_velocity_is_turned_into_the_world_frame() {
        let mut s = Setpoint::default();
        s.velocity.x = 1.0;
        s.velocity_body = true;
        let v = setpoint_velocity_m_s(&s, core::f32::consts::FRAC_PI_2);
        assert!(v.x.abs() < 1e-6 && (v.y - 1.0).abs() < 1e-6);
    }
}
