//! The firmware fed garbage: NaN, infinities, huge values and random commands in any order.
//! Nothing panics, every output stays finite, PWM stays in range, and a rejected command
//! changes nothing.

use proptest::prelude::*;
use swarmdeck_firmware::{
    Command, Firmware, FlightState, ImuSample, ManualInput, MocapPose, Params, PowerSample, Quat,
    Setpoint, TickInput, Vec3, YawSetpoint,
};

fn wild_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(-f32::MAX),
        Just(0.0f32),
        -1e6f32..1e6,
        -10.0f32..10.0,
    ]
}

fn wild_vec3() -> impl Strategy<Value = Vec3> {
    (wild_f32(), wild_f32(), wild_f32()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn wild_quat() -> impl Strategy<Value = Quat> {
    (wild_f32(), wild_f32(), wild_f32(), wild_f32()).prop_map(|(w, x, y, z)| Quat::new(w, x, y, z))
}

fn wild_input() -> impl Strategy<Value = TickInput> {
    (
        wild_vec3(),
        wild_vec3(),
        wild_f32(),
        wild_f32(),
        proptest::option::of((wild_vec3(), wild_quat())),
    )
        .prop_map(|(g, a, v, i, pose)| TickInput {
            imu: ImuSample {
                gyro_rad_s: g,
                accel_m_s2: a,
            },
            power: PowerSample {
                battery_v: v,
                current_a: i,
            },
            pose: pose.map(|(p, q)| MocapPose {
                position_m: p,
                mocap_from_marker: q,
            }),
        })
}

fn wild_command() -> impl Strategy<Value = Command> {
    prop_oneof![
        wild_f32().prop_map(|h| Command::Takeoff { height_m: h }),
        Just(Command::Land),
        (wild_vec3(), wild_f32()).prop_map(|(p, y)| Command::GoTo {
            position_m: p,
            yaw_rad: y
        }),
        (
            wild_vec3(),
            wild_vec3(),
            wild_vec3(),
            wild_f32(),
            any::<bool>()
        )
            .prop_map(|(p, v, a, y, rate)| {
                Command::Setpoint(Setpoint {
                    position_m: p,
                    velocity_m_s: v,
                    acceleration_m_s2: a,
                    yaw: if rate {
                        YawSetpoint::Rate(y)
                    } else {
                        YawSetpoint::Angle(y)
                    },
                })
            }),
        Just(Command::StopStreaming),
        (wild_f32(), wild_f32(), wild_f32(), any::<u16>()).prop_map(|(r, p, y, t)| {
            Command::Manual(ManualInput {
                roll_deg: r,
                pitch_deg: p,
                yaw_rate_deg_s: y,
                thrust: t,
            })
        }),
        Just(Command::EmergencyStop),
        Just(Command::Reset),
    ]
}

fn sane_input(z: f32) -> TickInput {
    TickInput {
        imu: ImuSample {
            gyro_rad_s: Vec3::ZERO,
            accel_m_s2: Vec3::new(0.0, 0.0, 9.81),
        },
        power: PowerSample {
            battery_v: 3.9,
            current_a: 1.0,
        },
        pose: Some(MocapPose {
            position_m: Vec3::new(0.0, 0.0, z),
            mocap_from_marker: Quat::IDENTITY,
        }),
    }
}

fn assert_sane(fw: &Firmware) {
    let t = fw.telemetry();
    for v in [
        t.position_m,
        t.velocity_m_s,
        t.gyro_filtered_rad_s,
        t.setpoint_raw_m,
        t.position_desired_m,
        t.velocity_desired_m_s,
        t.force_estimate_n,
        t.collision_force_n,
        t.force_command_n,
        t.torque_nm,
        t.torque_disturbance_nm,
        t.position_integral_m_s,
    ] {
        assert!(v.is_finite(), "non-finite telemetry: {t:?}");
    }
    assert!(t.world_from_body.is_finite() && (t.world_from_body.norm_squared() - 1.0).abs() < 1e-3);
    assert!(t.attitude_desired.is_finite() && t.attitude_filtered.is_finite());
    assert!(t.thrust_n.is_finite() && t.thrust_n >= 0.0 && t.thrust_n <= 0.6 + 1e-4);
    for m in t.motor_thrust_n {
        assert!(m.is_finite() && (0.0..=0.15 + 1e-6).contains(&m));
    }
    if !fw.state().motors_enabled() {
        assert_eq!(t.motor_pwm, [0; 4], "motors off in {:?}", fw.state());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn garbage_never_panics_and_outputs_stay_finite(
        steps in proptest::collection::vec((wild_input(), proptest::option::of(wild_command())), 1..400),
        full in any::<bool>(),
    ) {
        let mut fw = Firmware::new(if full { Params::full() } else { Params::paper() });
        // Get airborne first so the flight loops are exercised, then feed garbage.
        for _ in 0..50 {
            fw.tick(&sane_input(0.0));
        }
        let _ = fw.command(Command::Takeoff { height_m: 0.5 });
        for k in 0..200 {
            fw.tick(&sane_input(k as f32 * 0.002));
        }
        for (input, command) in steps {
            if let Some(c) = command {
                let before_state = fw.state();
                let before = fw.telemetry();
                if fw.command(c).is_err() {
                    prop_assert_eq!(fw.state(), before_state);
                    prop_assert_eq!(fw.telemetry(), before);
                }
            }
            fw.tick(&input);
            assert_sane(&fw);
            while fw.pop_event().is_some() {}
        }
    }

    #[test]
    fn non_finite_commands_are_rejected(v in prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY)]) {
        let mut fw = Firmware::new(Params::full());
        for _ in 0..20 {
            fw.tick(&sane_input(0.0));
        }
        let commands = [
            Command::Takeoff { height_m: v },
            Command::GoTo { position_m: Vec3::new(v, 0.0, 1.0), yaw_rad: 0.0 },
            Command::Setpoint(Setpoint::position(Vec3::new(0.0, v, 1.0), 0.0)),
            Command::Manual(ManualInput { roll_deg: v, pitch_deg: 0.0, yaw_rate_deg_s: 0.0, thrust: 0 }),
        ];
        for c in commands {
            let rejected = fw.command(c).is_err();
            prop_assert!(rejected, "accepted {:?}", c);
        }
        prop_assert_eq!(fw.state(), FlightState::Idle);
    }
}

#[test]
fn takeoff_needs_a_pose() {
    let mut fw = Firmware::new(Params::full());
    let mut input = sane_input(0.0);
    input.pose = None;
    for _ in 0..20 {
        fw.tick(&input);
    }
    assert_eq!(
        fw.command(Command::Takeoff { height_m: 0.5 }),
        Err(swarmdeck_firmware::CommandError::NoPose)
    );
    assert_eq!(fw.state(), FlightState::Idle);
}

#[test]
fn emergency_stop_cuts_the_motors_at_once_and_latches() {
    let mut fw = Firmware::new(Params::full());
    for _ in 0..20 {
        fw.tick(&sane_input(0.0));
    }
    fw.command(Command::Takeoff { height_m: 0.5 }).unwrap();
    // The motors spin from the next 100 Hz position step on.
    let out = (0..5).map(|_| fw.tick(&sane_input(0.0))).last().unwrap();
    assert_ne!(out.pwm, [0; 4]);
    fw.command(Command::EmergencyStop).unwrap();
    assert_eq!(fw.tick(&sane_input(0.0)).pwm, [0; 4]);
    assert!(
        fw.command(Command::Takeoff { height_m: 0.5 }).is_err(),
        "latched"
    );
    fw.command(Command::Reset).unwrap();
    assert_eq!(fw.state(), FlightState::Idle);
}

#[test]
fn a_full_event_queue_keeps_the_newest() {
    let mut fw = Firmware::new(Params::full());
    for _ in 0..40 {
        fw.command(Command::EmergencyStop).unwrap();
    }
    let mut n = 0;
    while fw.pop_event().is_some() {
        n += 1;
    }
    assert_eq!(n, 16);
}
