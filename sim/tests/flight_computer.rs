//! A second flight computer attached to a simulated drone (`World::set_flight_computer`): it
//! gets what the drone's own firmware gets, and its output, not the firmware's, flies the drone.

mod common;

use common::{gt, world};
use std::sync::{Arc, Mutex};
use swarmdeck_firmware::{Command, MotorOutput, Params, TickInput};
use swarmdeck_sim::{DroneSpawn, FlightComputer, World, WorldConfig};

/// What a recording flight computer saw.
#[derive(Default)]
struct Seen {
    commands: Vec<Command>,
    crtp: Vec<Vec<u8>>,
    ticks: u64,
    poses: u64,
}

/// Records every call; flies with the reference output, or with the motors off.
struct Recorder {
    seen: Arc<Mutex<Seen>>,
    motors_off: bool,
}

impl FlightComputer for Recorder {
    fn command(&mut self, command: &Command) {
        self.seen.lock().unwrap().commands.push(*command);
    }
    fn crtp_receive(&mut self, bytes: &[u8]) {
        self.seen.lock().unwrap().crtp.push(bytes.to_vec());
    }
    fn tick(&mut self, input: &TickInput, reference: &MotorOutput) -> MotorOutput {
        let mut seen = self.seen.lock().unwrap();
        seen.ticks += 1;
        seen.poses += u64::from(input.pose.is_some());
        if self.motors_off {
            MotorOutput { pwm: [0; 4] }
        } else {
            *reference
        }
    }
}

fn one_drone() -> World {
    let spawns = [DroneSpawn::on_ground(0.0, 0.0).with_params(Params::full())];
    world(WorldConfig::default(), &spawns)
}

fn attach(w: &mut World, motors_off: bool) -> Arc<Mutex<Seen>> {
    let seen = Arc::new(Mutex::new(Seen::default()));
    let old = w
        .set_flight_computer(
            0,
            Some(Box::new(Recorder {
                seen: Arc::clone(&seen),
                motors_off,
            })),
        )
        .expect("drone 0 exists");
    assert!(old.is_none());
    seen
}

fn fly(w: &mut World) {
    w.run_for(0.1);
    w.command(0, Command::Takeoff { height_m: 0.5 })
        .expect("take-off accepted");
    w.run_for(3.0);
}

#[test]
fn a_pass_through_flight_computer_flies_exactly_as_the_firmware_alone() {
    let mut alone = one_drone();
    fly(&mut alone);
    let mut with = one_drone();
    let seen = attach(&mut with, false);
    fly(&mut with);
    assert_eq!(gt(&alone, 0).position_m, gt(&with, 0).position_m);
    assert!((gt(&with, 0).position_m.z - 0.5).abs() < 0.1);
    let seen = seen.lock().unwrap();
    // 3.1 s of flight, one call per 500 Hz tick; the mocap (250 Hz) reaches about half of them.
    let flown_s = 0.1 + 3.0;
    assert_eq!(seen.ticks, (flown_s * 500.0_f64).round() as u64);
    assert!(seen.poses > 600 && seen.poses < 800, "{}", seen.poses);
    assert_eq!(seen.commands, [Command::Takeoff { height_m: 0.5 }]);
}

#[test]
fn the_flight_computer_output_drives_the_motors() {
    let mut w = one_drone();
    attach(&mut w, true);
    fly(&mut w);
    // The firmware commanded a take-off; the attached computer kept the motors off.
    assert!(gt(&w, 0).position_m.z < 0.05);
    // Detached: the firmware flies again.
    assert!(w.set_flight_computer(0, None).expect("drone 0").is_some());
    w.run_for(3.0);
    assert!(gt(&w, 0).position_m.z > 0.3, "{}", gt(&w, 0).position_m.z);
}

#[test]
fn refused_commands_and_packets_are_not_forwarded_and_unknown_drones_are_errors() {
    let mut w = one_drone();
    let seen = attach(&mut w, false);
    w.run_for(0.1);
    assert!(
        w.command(0, Command::Takeoff { height_m: f32::NAN })
            .is_err()
    );
    assert!(w.crtp_receive(0, &[]).is_err());
    w.command(0, Command::Takeoff { height_m: 0.4 })
        .expect("take-off accepted");
    let echo = [0xF0_u8, 1, 2, 3]; // link port 15, channel 0: echo.
    w.crtp_receive(0, &echo).expect("echo accepted");
    let seen = seen.lock().unwrap();
    assert_eq!(seen.commands, [Command::Takeoff { height_m: 0.4 }]);
    assert_eq!(seen.crtp, [echo.to_vec()]);
    drop(seen);
    assert!(w.set_flight_computer(5, None).is_err());
}

/// `scenario::run_with` attaches before the first step: a pass-through flight computer gets
/// every tick and the scenario's CRTP packets and gives the report of `scenario::run`; one that
/// keeps the motors off never takes off.
#[test]
fn a_scenario_run_flies_the_attached_flight_computer() {
    use swarmdeck_sim::scenario::{self, ScenarioConfig, ScenarioName};
    let config = ScenarioConfig::default();
    let plain = scenario::run(ScenarioName::Hover, &config).unwrap();
    let mut seen = Vec::new();
    let attach_all = |motors_off: bool, seen: &mut Vec<Arc<Mutex<Seen>>>| {
        let config = config.clone();
        let mut hook = |w: &mut World| {
            for i in 0..w.drone_count() {
                let s = Arc::new(Mutex::new(Seen::default()));
                let fc = Recorder {
                    seen: Arc::clone(&s),
                    motors_off,
                };
                assert!(
                    w.set_flight_computer(i, Some(Box::new(fc)))
                        .unwrap()
                        .is_none()
                );
                seen.push(s);
            }
        };
        scenario::run_with(ScenarioName::Hover, &config, &mut hook).unwrap()
    };
    let through = attach_all(false, &mut seen);
    assert_eq!(through.rmse_m, plain.rmse_m);
    assert_eq!(through.events, plain.events);
    let s = seen[0].lock().unwrap();
    assert!(s.ticks > 10_000, "{} ticks", s.ticks);
    assert!(
        !s.crtp.is_empty(),
        "the scenario's packets were not forwarded"
    );
    assert!(s.poses > 1000);
    drop(s);
    let mut off = Vec::new();
    let grounded = attach_all(true, &mut off);
    assert!(
        !grounded.events.iter().any(|e| e.kind == "takeoff_complete"),
        "{:?}",
        grounded.events
    );
}
