//! Constants of the simulated Crazyflie 2.x (physics, the sensors' and the radio's defaults),
//! each with its unit and source.
//!
//! Sources: Förster 2015 (J. Förster, "System Identification of the Crazyflie 2.0 Nano
//! Quadrocopter", BSc thesis, ETH Zürich), gym-pybullet-drones (`assets/cf2x.urdf`,
//! `BaseAviary._drag`), crazyflie-firmware; the per-drone plant distributions and the
//! aerodynamic models at the end of this file name theirs (see also `docs/simulated-plant.md`).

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

/// The controller's nominal first-order motor time constant [s] (the simulated drones draw
/// their own, see `PlantConfig::default`).
///
/// Bitcraze published a measurement of 0 → 25k rpm in ≈ 180 ms on a CF2.0; that is a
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

// ----- Sensors: defaults of `ImuConfig`, `MocapConfig` and `LinkConfig` (docs/simulated-sensors.md).

/// BMI088 gyro noise density [(rad/s)/√Hz]: 0.014 °/s/√Hz (Bosch BMI088 datasheet
/// BST-BMI088-DS001, gyroscope "output noise density").
pub const GYRO_NOISE_DENSITY_RAD_S_RTHZ: f32 = 0.014 * core::f32::consts::PI / 180.0;

/// Bandwidth of the BMI088 gyro's on-chip filter as the stock firmware configures it [Hz]
/// (`BMI088_GYRO_BW_116_ODR_1000_HZ` in crazyflie-firmware `sensors_bmi088_bmp3xx.c`). The
/// firmware reads the chip's output, so its noise is spread over this band.
pub const GYRO_BANDWIDTH_HZ: f32 = 116.0;

/// Gyro white noise per sample the firmware reads, σ [rad/s]: density · √bandwidth
/// (0.014 °/s/√Hz · √116 Hz = 0.15 °/s = 2.6·10⁻³ rad/s). Swarmdeck's firmware low-passes the
/// gyro itself (`ahrs.gyroLpf`, 80 Hz), so no software filter of the stock firmware is
/// applied here.
pub const GYRO_NOISE_RAD_S: f32 = 2.63e-3;

/// BMI088 accelerometer noise density [(m/s²)/√Hz]: 175 µg/√Hz, the middle of the
/// 160–190 µg/√Hz that datasheet revisions and distributors quote for the BMI088 (Bosch BMI088
/// datasheet BST-BMI088-DS001, accelerometer "output noise density"; the exact figure depends
/// on the range and revision).
pub const ACCEL_NOISE_DENSITY_M_S2_RTHZ: f32 = 175e-6 * GRAVITY_M_S2;

/// Bandwidth of the BMI088 accelerometer's on-chip filter at the stock setting [Hz]: ODR
/// 1600 Hz with OSR4 (`BMI088_ACCEL_ODR_1600_HZ`, `BMI088_ACCEL_BW_OSR4` in crazyflie-firmware
/// `sensors_bmi088_bmp3xx.c`), 145 Hz in the BMI088 datasheet's filter table.
pub const ACCEL_BANDWIDTH_HZ: f32 = 145.0;

/// Accelerometer white noise per sample the firmware reads, σ [m/s²]: density · √bandwidth
/// (175 µg/√Hz · √145 Hz = 2.1 mg = 0.021 m/s²).
pub const ACCEL_NOISE_M_S2: f32 = 0.0207;

/// Gyro bias random walk [rad/s per √s]: the bias of each axis drifts with σ = this · √t.
///
/// The BMI088's in-run bias stability (≈ 2 °/h in the datasheet, 10⁻⁵ rad/s) is negligible in
/// a flight; what moves the bias on a Crazyflie is temperature: the datasheet's offset
/// temperature coefficient (TCO, ±0.015 °/s/K) over the few kelvin the board warms in the first
/// minutes of a flight gives ≈ 0.05–0.08 °/s (≈ 1.3·10⁻³ rad/s) in ≈ 3–5 min. A walk of 10⁻⁴
/// rad/s^1.5 reaches that σ in ≈ 170 s. An assumption built on the datasheet's TCO, not a
/// measurement of drift on a Crazyflie.
pub const GYRO_BIAS_WALK_RAD_S2: f32 = 1e-4;

/// Accelerometer vibration at hover rotor speed, amplitude per motor as the firmware reads it
/// (after the sensor's own filter) [m/s²]. **An assumption**: no published measurement of
/// in-flight accelerometer vibration of a CF2.x with stock propellers was found. Forum reports
/// for larger quadrotors give ±3–8 m/s² before damping at the rotor frequency and its blade
/// harmonic; the BMI088 is built to reject vibration above a few hundred Hz (datasheet) and its
/// 145 Hz filter attenuates the ≈ 330 Hz rotor frequency of a hovering Crazyflie; 0.5 m/s²
/// per motor (up to 2 m/s² when all four add in phase, ≈ 0.2 g) is used.
pub const VIBRATION_M_S2: f32 = 0.5;

/// Share of a motor's vibration amplitude in the rotor plane (rotating with the rotor, as a
/// rotor imbalance's force does) against the amplitude along body z (frame flex) [-]. An
/// assumption: most vibration of a flat PCB frame shows along z.
pub const VIBRATION_XY_SHARE: f32 = 0.3;

/// Delay of the IMU samples the firmware reads [s]: one 500 Hz tick.
///
/// The BMI088's own filters (gyro 116 Hz, accel 145 Hz, read as second-order low-passes:
/// group delay `√2/(2π f_c)` = 1.9 and 1.6 ms) plus the read-out make ≈ 2 ms. The stock
/// firmware adds its software low-passes (2-pole Butterworth, gyro 80 Hz: 2.8 ms, accel 30 Hz:
/// 7.5 ms, crazyflie-firmware `sensors_bmi088_bmp3xx.c`); Swarmdeck's firmware filters the gyro
/// itself, so they are not part of this delay. Rounded to whole ticks.
pub const IMU_DELAY_S: f32 = 0.002;

/// Mocap latency from exposure to the ground station handing the pose to the radio [s].
///
/// OptiTrack publishes the camera latency of a PrimeX 41 as 4.17 ms at 240 Hz (docs.optitrack.com
/// "Latency Measurements"); solving, streaming and the ground station's own processing add
/// ≈ 1–2 ms; Qualisys reports 6–7 ms end to end for a 200 Hz system measured at ETH Zürich
/// (qualisys.com, "Real-time latency tests … ETH Zurich"). The paper's Vicon ran at 250 Hz.
pub const MOCAP_LATENCY_S: f32 = 0.006;

/// Mocap latency jitter: extra latency per frame, uniform in `[0, this]` [s]. An assumption:
/// the 6–7 ms spread of the Qualisys measurement plus the ground station's scheduling (a
/// non-real-time OS).
pub const MOCAP_JITTER_S: f32 = 0.002;

/// Occlusion bursts start this often per second of tracked time [1/s]. An assumption for a
/// small indoor volume (a dozen cameras over a few metres, a 4-marker deck): a short occlusion
/// every couple of seconds, more near the floor and the volume's edges.
pub const MOCAP_DROPOUT_RATE_HZ: f32 = 0.5;

/// Mean length of an occlusion burst [s] (5 frames at 250 Hz). An assumption.
pub const MOCAP_DROPOUT_MEAN_S: f32 = 0.02;

/// Outlier frames (a marker swapped or a reflection taken for one) per second [1/s]. An
/// assumption: rare with a well-masked volume.
pub const MOCAP_OUTLIER_RATE_HZ: f32 = 0.05;

/// Position error of an outlier frame [m] (about one marker spacing on a Crazyflie marker deck).
/// An assumption.
pub const MOCAP_OUTLIER_M: f32 = 0.03;

/// Pose radio latency [s]: a Crazyradio PA packet at 2 Mbit/s takes ≈ 1 ms on air with its
/// USB transfer; the mission server's scheduler measured 2–3 ms median from capture to the
/// drone for 10 drones (BENCHMARKS.md, "Radio scheduler").
pub const RADIO_LATENCY_S: f32 = 0.002;

/// Chance that one broadcast pose packet is lost [-]. An assumption for a clean indoor channel
/// (the loss BENCHMARKS.md's radio-scheduler bench uses; broadcasts are not retried).
pub const RADIO_LOSS: f32 = 0.02;

/// Numerical guard on the body rate [rad/s]. No aerodynamic rotational damping is modelled, so
/// garbage motor commands could spin the body without bound; a real Crazyflie stays far below
/// this (its gyro saturates at 35 rad/s).
pub const BODY_RATE_GUARD_RAD_S: f32 = 200.0;

/// Numerical guard on the speed [m/s] (rotor drag limits a full-thrust climb to ≈ 30 m/s).
pub const SPEED_GUARD_M_S: f32 = 100.0;

// ---------------------------------------------------------------------------------------------
// Plant truth distributions and aerodynamics (issue 9). Each simulated drone draws its own truth
// from these ranges; the controller keeps its nominal values (`swarmdeck_firmware::Params`) and
// never reads them. The choices are tabulated in `docs/simulated-plant.md`.
// ---------------------------------------------------------------------------------------------

/// Inertia diagonal measured by Luis & Le Ny 2016 [kg·m²] (C. Luis, J. Le Ny, "Design of a
/// trajectory tracking controller for a nanoquadcopter", tech. report, Polytechnique Montréal;
/// also Crazyswarm2's simulator and crazyflie-firmware's Lee controller). 19 %, 16 %
/// and 35 % above Förster's [`INERTIA_KG_M2`].
pub const INERTIA_LUIS_LE_NY_KG_M2: Vec3 = Vec3::new(16.6e-6, 16.6e-6, 29.3e-6);

/// Smallest inertia scale drawn (× [`INERTIA_KG_M2`]) [-]: 5 % below Förster 2015.
pub const INERTIA_SCALE_MIN: f32 = 0.95;
/// Largest inertia scale drawn [-]: 5 % above Luis & Le Ny's largest ratio (Jzz, 1.35). The
/// centre, 1.175, lies between the two measurements.
pub const INERTIA_SCALE_MAX: f32 = 1.40;

/// Lightest drone drawn [kg]: Bitcraze's 27 g take-off weight of a bare CF2.1 (also Förster
/// 2015 and gym-pybullet-drones' `cf2x.urdf`).
pub const MASS_MIN_KG: f32 = 0.027;
/// Heaviest drone drawn [kg]: Crazyswarm2's 34 g (with mocap markers) plus a light deck.
pub const MASS_MAX_KG: f32 = 0.037;

/// Shortest motor time constant, speeding up [s]. Bitcraze ("Measuring propeller RPM part 3",
/// 2015) measured 0 → 25 krpm in ≈ 180 ms on a CF2.0 (τ ≈ 50–60 ms for that large,
/// current-limited step); the small-signal response around hover is faster (the controller's
/// `Params::full()` models 30 ms). The 15 ms lower end is an assumption, not a measurement.
pub const MOTOR_TAU_UP_MIN_S: f32 = 0.015;
/// Longest motor time constant, speeding up [s].
pub const MOTOR_TAU_UP_MAX_S: f32 = 0.045;
/// Shortest motor time constant, slowing down [s]: a brushed motor driven by a one-quadrant
/// PWM stage is not braked; the rotor coasts down on its aerodynamic drag, so spin-down is no
/// faster than spin-up (Bitcraze 2015 reports similar slopes between 15 and 20 krpm, slower
/// below).
pub const MOTOR_TAU_DOWN_MIN_S: f32 = 0.025;
/// Longest motor time constant, slowing down [s] (the large-signal 60 ms of Bitcraze 2015).
pub const MOTOR_TAU_DOWN_MAX_S: f32 = 0.065;

/// Smallest per-motor thrust scale (× Förster's fit) [-]. Förster 2015 and Bitcraze's 2015 thrust
/// table agree within 2 % (58 g at 93.75 % PWM); Crazyswarm2's system-identification fit
/// (IMRCLab `crazyflie-system-id`, used by `crazyflie_sim`) gives ≈ 0.79 of Förster's thrust at
/// PWM 40 000–60 000. A per-motor draw as wide as both would make motor-to-motor spreads far
/// beyond any report, so the range leans from Förster towards the newer fit.
pub const THRUST_SCALE_MIN: f32 = 0.88;
/// Largest per-motor thrust scale [-].
pub const THRUST_SCALE_MAX: f32 = 1.02;

/// Smallest torque per thrust drawn [m]: crazyflie-firmware's `THRUST2TORQUE` for the thrust
/// upgrade kit is 0.00516, Förster 2015 0.00596, Crazyswarm2 0.006.
pub const TORQUE_PER_THRUST_MIN_M: f32 = 0.0055;
/// Largest torque per thrust drawn [m]: crazyflie-firmware's 2.1+ propellers 0.00699, legacy
/// propellers 0.00735. (gym-pybullet-drones' `km/kf` = 0.0251 m is 4× all others and left out.)
pub const TORQUE_PER_THRUST_MAX_M: f32 = 0.0075;

/// Largest horizontal offset of the centre of mass from the geometric centre [m] (battery and
/// deck placement by hand; an assumption: no source measures it).
pub const COM_OFFSET_XY_MAX_M: f32 = 0.001;

/// Shortest arm drawn [m]: 0.046 m (crazyflie-firmware `ARM_LENGTH`, Förster 2015, Crazyswarm2;
/// Bitcraze's 92 mm motor-to-motor diagonal) ± 1 mm of frame tolerance. gym-pybullet-drones'
/// `arm = 0.0397` contradicts the 92 mm diagonal and is left out.
pub const ARM_MIN_M: f32 = 0.045;
/// Longest arm drawn [m].
pub const ARM_MAX_M: f32 = 0.047;

/// Propeller radius [m] (gym-pybullet-drones `cf2x.urdf` `prop_radius` 2.31348e-2; the CF2.x's
/// 45–47 mm propellers).
pub const ROTOR_RADIUS_M: f32 = 0.0231;

/// Height of the rotor discs above the centre of mass [m] (the propellers turn ≈ 20 mm above the
/// motor-mount feet, which are [`FOOT_DEPTH_M`] below the centre of mass; an estimate).
pub const ROTOR_HEIGHT_BODY_M: f32 = 0.01;

/// Ground effect is computed only while the centre of mass is less than this above the surface
/// below [m]: at 0.3 m (13 rotor radii) Cheeseman–Bennett's gain is 1.0004.
pub const GROUND_EFFECT_MAX_HEIGHT_M: f32 = 0.3;

/// Rotor height below which the ground-effect gain is held [m]: Cheeseman & Bennett's formula
/// is singular at `z = R/4` and overestimates below `z ≈ R/2` (measured gains stay near 1.3);
/// at `R/2` it gives 4/3.
pub const GROUND_EFFECT_MIN_HEIGHT_M: f32 = 0.5 * ROTOR_RADIUS_M;

/// Cheeseman–Bennett ground effect (I. C. Cheeseman, W. E. Bennett, "The effect of the ground on
/// a helicopter rotor in forward flight", ARC R&M 3021, 1955): thrust in ground effect over thrust
/// out of it at equal power, `T_IGE/T_OGE = 1/(1 − (R/4z)²)`, for a rotor of radius `R` at height
/// `z` above the ground; held at `z = R/2` below that. `z` in [m].
#[inline]
pub fn ground_effect_gain(rotor_height_m: f32) -> f32 {
    let z = rotor_height_m.max(GROUND_EFFECT_MIN_HEIGHT_M);
    let z16 = 16.0 * z * z;
    z16 / (z16 - ROTOR_RADIUS_M * ROTOR_RADIUS_M)
}

/// Downwash jet: Gaussian width at the upper drone [m]. The wake of a drone above is modelled as
/// a self-similar round jet (Pope 2000, "Turbulent Flows", §5.1: Gaussian velocity profile whose
/// width grows linearly with distance, momentum flux conserved): the jet carries the upper drone's
/// thrust `T` as momentum flux, so `ρ w(r)² = T/(π s²) · exp(−r²/s²)` with
/// `s = DOWNWASH_WIDTH0_M + DOWNWASH_SPREAD · Δz`. Each rotor disc of the drone below takes the
/// momentum flux through it, `F = ρ w² A`, downward at the rotor: off-centre this also rolls or
/// pitches the lower drone away from the jet axis. Width and spread are fitted to the
/// downwash force on a Crazyflie below another one measured by Shi et al. 2020 ("Neural-Swarm:
/// Decentralized close-proximity multirotor control using learned interactions", ICRA 2020,
/// Fig. 3: about 10, 8, 6 and 4 g at 0.2, 0.3, 0.4 and 0.5 m; the fit gives 10.5, 7.6, 5.6, 4.2 g).
/// Crazyswarm (Preiss et al. 2017, "Crazyswarm: A large nano-quadcopter swarm", ICRA) keeps drones
/// out of a 0.3 m vertical ellipsoid radius for the same reason.
pub const DOWNWASH_WIDTH0_M: f32 = 0.0265;
/// Downwash jet: growth of the Gaussian width per metre below the upper drone [m/m] (fitted,
/// see [`DOWNWASH_WIDTH0_M`]; a free round jet spreads at ≈ 0.08, a multirotor's four interacting
/// rotor wakes mix faster).
pub const DOWNWASH_SPREAD: f32 = 0.191;
/// Downwash is computed for drones between this and [`DOWNWASH_MAX_DZ_M`] below another [m]
/// (closer than this the two touch).
pub const DOWNWASH_MIN_DZ_M: f32 = 0.05;
/// Deepest a drone is taken to be in another's downwash [m] (there the model gives 2 % of the
/// upper drone's thrust, 0.7 g for a 34 g drone).
pub const DOWNWASH_MAX_DZ_M: f32 = 1.5;
/// Horizontal reach of the downwash [m]: three jet widths at [`DOWNWASH_MAX_DZ_M`] plus an arm
/// (beyond it the force is below `e⁻⁹` of the centreline value).
pub const DOWNWASH_REACH_M: f32 =
    3.0 * (DOWNWASH_WIDTH0_M + DOWNWASH_SPREAD * DOWNWASH_MAX_DZ_M) + ARM_MAX_M;

/// Dryden turbulence length scale of the horizontal components [m]: MIL-HDBK-1797 (MIL-F-8785C)
/// low-altitude form `L_u = L_v = h/(0.177 + 0.000823 h)^1.2` (h in ft) at h ≈ 1 m.
pub const GUST_LENGTH_XY_M: f32 = 8.0;
/// Dryden turbulence length scale of the vertical component [m]: `L_w = h` (MIL-HDBK-1797) at
/// h ≈ 1 m.
pub const GUST_LENGTH_Z_M: f32 = 1.0;
/// Smallest airspeed the turbulence is advected with [m/s]: Dryden's correlation time is `L/V`,
/// unbounded for a hovering drone in still air; indoor draughts move the air at ≈ 0.5 m/s.
pub const GUST_MIN_AIRSPEED_M_S: f32 = 0.5;
