//! Physical constants of the simulated Crazyflie 2.x, each with its unit and source.
//!
//! Sources are named as in `shared/docs/crazyflie-reference.md` §5 ("Physical parameters"):
//! Förster 2015 (ETH BSc thesis, system identification of the Crazyflie 2.0),
//! gym-pybullet-drones (`assets/cf2x.urdf`, `BaseAviary._drag`), crazyflie-firmware.

use swarmdeck_firmware::math::Vec3;

/// Standard gravity [m/s²] (the firmware's value, so that both sides agree exactly).
pub const GRAVITY_M_S2: f32 = swarmdeck_firmware::GRAVITY_M_S2;

/// Centre-to-motor distance L [m] (crazyflie-firmware `ARM_LENGTH`, Förster 2015).
pub const ARM_M: f32 = 0.046;

/// Torque arm of each motor about body x and y, `L·cos 45°` [m] (the firmware mixer's
/// `0.707106781·ARM_LENGTH`).
pub const TORQUE_ARM_M: f32 = ARM_M * core::f32::consts::FRAC_1_SQRT_2;

/// Inertia diagonal `(Jxx, Jyy, Jzz)` [kg·m²] (Förster 2015).
pub const INERTIA_KG_M2: Vec3 = Vec3::new(1.395e-5, 1.436e-5, 2.173e-5);

/// Förster 2015 thrust fit per motor, `F[N] = A·PWM² + B·PWM + C`, PWM in 0..=65535:
/// quadratic coefficient [N].
pub const THRUST_FIT_A: f32 = 2.130295e-11;
/// Förster 2015 thrust fit: linear coefficient [N].
pub const THRUST_FIT_B: f32 = 1.032633e-6;
/// Förster 2015 thrust fit: constant term [N].
pub const THRUST_FIT_C: f32 = 5.48456e-4;

/// Rotor drag torque per thrust `k = k_Q / k_F` [m] (Förster 2015; pre-May-2025 firmware
/// `thrustToTorque`). Yaw torque `τz = k (−T1 + T2 − T3 + T4)`.
pub const TORQUE_PER_THRUST_M: f32 = 0.005964552;

/// Förster 2015 rotor speed fit `ω[rad/s] = SPEED_FIT_A·PWM + SPEED_FIT_B`: slope [rad/s].
pub const SPEED_FIT_A: f32 = 0.04076521;
/// Förster 2015 rotor speed fit: offset [rad/s].
pub const SPEED_FIT_B: f32 = 380.8359;

/// Rotor-induced drag coefficient in the rotor plane [N·s²/(m·rad)] (gym-pybullet-drones
/// `DRAG_COEFF_XY`, there taken from Förster 2015): `F_xy = −k·(Σ ω_i)·v_xy` in body axes.
pub const DRAG_COEFF_XY: f32 = 9.1785e-7;
/// Rotor-induced drag coefficient along body z [N·s²/(m·rad)] (gym-pybullet-drones `DRAG_COEFF_Z`).
pub const DRAG_COEFF_Z: f32 = 10.311e-7;

/// Battery voltage at which the PWM→thrust fit holds [V] (Förster's bench supply; the
/// firmware's `model.pwmRefV`). The motors see `PWM·V_bat / PWM_REF_V`.
pub const PWM_REF_V: f32 = 3.7;

/// Default first-order motor time constant [s].
///
/// The reference doc cites a Bitcraze measurement of 0 → 25k rpm in ≈ 180 ms on a CF2.0; that is a
/// large-signal, current-limited run-up (τ ≈ 50–60 ms if read as a ~95 % rise). The small-signal
/// response around hover, which is what the attitude loop sees, is faster; 30 ms is the value
/// used by several Crazyflie system-identification papers and keeps the paper's attitude gains
/// (K_p = 64, ω_n = 8 rad/s) well inside the motor bandwidth.
pub const MOTOR_TIME_CONSTANT_S: f32 = 0.03;

/// Collision sphere radius for drone–drone contact [m] (the 92 mm motor-to-motor diagonal plus
/// propeller tips, rounded).
pub const DRONE_RADIUS_M: f32 = 0.05;

/// Foot (contact) points in the body frame [m], under motors M1..M4 (M1 front-right (+x, −y),
/// M2 back-right, M3 back-left, M4 front-left): the motor mounts of the CF2.x stand on the
/// ground ≈ 1 cm below the centre of mass.
pub const FOOT_POINTS_BODY_M: [Vec3; 4] = [
    Vec3::new(0.032, -0.032, -0.01),
    Vec3::new(-0.032, -0.032, -0.01),
    Vec3::new(-0.032, 0.032, -0.01),
    Vec3::new(0.032, 0.032, -0.01),
];

/// Contact points on top of the body [m] (motor bells and battery), used only when the drone is
/// tilted past 70°, so that an upside-down drone rests on its top instead of sinking into the floor.
pub const TOP_POINTS_BODY_M: [Vec3; 4] = [
    Vec3::new(0.032, -0.032, 0.015),
    Vec3::new(-0.032, -0.032, 0.015),
    Vec3::new(-0.032, 0.032, 0.015),
    Vec3::new(0.032, 0.032, 0.015),
];

/// Largest distance of a contact point from the centre of mass [m] (`√(2·0.032² + 0.015²)`,
/// rounded up).
pub const FOOT_REACH_M: f32 = 0.048;

/// Height of the centre of mass above a surface the drone rests on level [m]: the foot depth.
/// The contact springs sag by `g / ω_n²` ≈ 0.44 mm below that (see [`CONTACT_OMEGA_N_RAD_S`]).
pub const FOOT_DEPTH_M: f32 = 0.01;

/// Natural frequency of the surface-contact spring for the drone's own mass [rad/s].
///
/// Each of the 4 feet gets `k = m·ω_n²/4`. At 1 kHz `ω_n·dt = 0.15`, far inside the stability
/// limit of semi-implicit Euler (2) and accurate to a few percent; the roll/pitch rocking mode on
/// the feet is then ≈ 233 rad/s (`ω·dt` = 0.23), still stable. Static sag is `g/ω_n²` ≈ 0.44 mm,
/// small against the 10 mm foot depth. Stiffer springs would sag less but approach instability.
pub const CONTACT_OMEGA_N_RAD_S: f32 = 150.0;

/// Damping ratio of the surface-contact normal spring (near-critical: a landing does not bounce,
/// and the explicit damping term stays stable: `c·dt/m_eff` ≈ 0.65 in the rocking mode).
pub const CONTACT_DAMPING_RATIO: f32 = 0.9;

/// Tangential (friction) damping per foot [N·s/m]: `F_t = −c_t·v_t`, capped at `μ·F_n`.
///
/// Limited by the yaw mode on the feet (`4·c_t·r²·dt/Jzz` ≈ 0.75 at 1 kHz, stable below 2).
/// A sustained tangential load below `μN` makes the drone creep at `F/(4·c_t)`; without such a
/// load (level floor, motors off) nothing moves.
pub const FRICTION_DAMPING_N_S_M: f32 = 2.0;

/// Coulomb friction coefficient of the feet on any surface (plastic motor mounts on floor or
/// wood; an assumption, no measurement in the sources).
pub const FRICTION_COEFFICIENT: f32 = 0.5;

/// Drone–drone contact spring [N/m]: `ω_n` = 150 rad/s on the reduced mass of two nominal
/// 0.033 kg drones (`0.0165 · 150²`).
pub const DRONE_CONTACT_STIFFNESS_N_M: f32 = 371.0;

/// Drone–drone contact damper [N·s/m]: damping ratio 0.5 on the same reduced mass (a bump
/// keeps some rebound), explicit-damping factor `c·dt/μ` ≈ 0.17 at 1 kHz.
pub const DRONE_CONTACT_DAMPING_N_S_M: f32 = 2.47;

/// Battery capacity [mAh] (1S LiPo of the CF2.1, 250 mAh as commonly quoted).
pub const BATTERY_CAPACITY_MAH: f32 = 250.0;

/// Battery internal resistance [Ω] (≈ 0.12 Ω; the firmware's `pm.rInt` default agrees).
pub const BATTERY_R_INT_OHM: f32 = 0.12;

/// Current of the electronics (MCU, radio, sensors, LEDs) [A].
pub const ELECTRONICS_CURRENT_A: f32 = 0.1;

/// Total battery current of a 0.033 kg hover [A]: ≈ 7 min on 250 mAh (Bitcraze: ≈ 7 min flight time).
pub const HOVER_CURRENT_A: f32 = 2.1;

/// Open-circuit voltage of the 1S LiPo against state of charge, at 0 %, 10 %, …, 100 % [V].
///
/// 0–90 % are crazyflie-firmware's `bat671723HS25C` table (`pm_stm32f4.c`, the stock CF2
/// battery's discharge curve); 100 % is the LiPo full-charge voltage 4.2 V.
pub const BATTERY_OCV_V: [f32; 11] = [
    3.00, 3.78, 3.83, 3.87, 3.89, 3.92, 3.96, 4.00, 4.04, 4.10, 4.20,
];

/// BMI088 gyro range, ±2000 °/s [rad/s] (crazyflie-firmware `sensors_bmi088_bmp3xx.c`).
pub const GYRO_RANGE_RAD_S: f32 = 2000.0 * core::f32::consts::PI / 180.0;

/// BMI088 accelerometer range, ±24 g [m/s²] (crazyflie-firmware `sensors_bmi088_bmp3xx.c`).
pub const ACCEL_RANGE_M_S2: f32 = 24.0 * GRAVITY_M_S2;

/// Numerical guard on the body rate [rad/s]. No aerodynamic rotational damping is modelled, so
/// garbage motor commands could spin the body without bound; a real Crazyflie stays far below
/// this (its gyro saturates at 35 rad/s).
pub const BODY_RATE_GUARD_RAD_S: f32 = 200.0;

/// Numerical guard on the speed [m/s] (rotor drag limits a full-thrust climb to ≈ 30 m/s).
pub const SPEED_GUARD_M_S: f32 = 100.0;
