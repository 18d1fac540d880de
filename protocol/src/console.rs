//! The console messages: what the server and a browser (or a script) exchange, as JSON.
//!
//! - REST, under `/api/v1`: commands are [`Command`] bodies (`POST /swarm/commands` also takes
//!   an optional `"drones": [ids]` beside the `type`); answers are [`CommandReply`] or an
//!   [`ApiError`]; `GET /drones` gives a list of [`DroneState`].
//! - WebSocket `/api/v1/ws`: the server sends [`ServerMessage`]s, the client [`ClientMessage`]s.
//!
//! Units are SI and in the field names (`_m`, `_m_s`, `_n`, `_v`, `_a`, `_rad`); frames: world
//! z up; quaternions `[w, x, y, z]`, `world_from_body`. Degrees appear only in the browser's UI.
//!
//! Every message type refuses unknown fields, so a typo is a 4xx, not a silently ignored field.
//! [`Command::validate`] checks the numbers (finite, in range) before anything is changed.

use std::string::String;
use std::vec::Vec;

use serde::{Deserialize, Serialize};

/// The API version in every path: `/api/v1/...`.
pub const API_VERSION: &str = "v1";

/// Largest accepted command body or WebSocket message [bytes].
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// Most waypoints in one mission.
pub const MAX_WAYPOINTS: usize = 256;

/// Default take-off height when a command gives none [m].
pub const DEFAULT_TAKEOFF_HEIGHT_M: f32 = 0.5;

/// A command for one drone, a selection or the whole swarm.
///
/// For a selection, `goto` and `waypoints` move the selection as a formation: the given
/// positions are where the selection's centroid goes, and every drone keeps its offset from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Take off from where the drone stands and hover `height_m` above the ground.
    Takeoff {
        /// Hover height above the floor [m]; default [`DEFAULT_TAKEOFF_HEIGHT_M`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        height_m: Option<f32>,
    },
    /// Land where the drone is.
    Land {},
    /// Stop any mission or manual input and hold the current position.
    Hover {},
    /// Fly to a point on a smooth server-generated trajectory.
    Goto {
        /// Target position (world) [m].
        position_m: [f32; 3],
        /// Target heading [rad]; default: keep the current one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        yaw_rad: Option<f32>,
        /// Cruise speed [m/s]; default the server's.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        speed_m_s: Option<f32>,
    },
    /// Fly through a list of points in order, then hover at the last.
    Waypoints {
        /// The points (world) [m].
        waypoints: Vec<[f32; 3]>,
        /// Cruise speed [m/s]; default the server's.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        speed_m_s: Option<f32>,
    },
    /// Manual input (gamepad or keyboard): stick axes in `[-1, 1]`, integrated by the server
    /// into a setpoint that moves at up to the configured speed. Send at ≥ 5 Hz: without
    /// input for the dead-man time the drone holds where its setpoint is.
    Manual {
        /// Right/forward/up velocity demand, world x, y, z, in `[-1, 1]`.
        axes: [f32; 3],
        /// Yaw-rate demand in `[-1, 1]` (positive: counter-clockwise seen from above).
        #[serde(default)]
        yaw: f32,
    },
    /// Cut the motors now. The drone stays stopped until a `reset`.
    EmergencyStop {},
    /// Leave the emergency stop (only when the motors are off).
    Reset {},
}

/// Why a number in a command is refused by [`Command::validate`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InvalidCommand(pub String);

impl core::fmt::Display for InvalidCommand {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InvalidCommand {}

fn finite3(name: &str, v: &[f32; 3]) -> Result<(), InvalidCommand> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(InvalidCommand(format!(
            "{name} must be three finite numbers"
        )))
    }
}

fn speed_ok(speed: Option<f32>) -> Result<(), InvalidCommand> {
    match speed {
        Some(s) if !(s.is_finite() && s > 0.0 && s <= 5.0) => {
            Err(InvalidCommand("speed_m_s must be in (0, 5] m/s".to_owned()))
        }
        _ => Ok(()),
    }
}

impl Command {
    /// The `type` tag of this command, as in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Takeoff { .. } => "takeoff",
            Self::Land {} => "land",
            Self::Hover {} => "hover",
            Self::Goto { .. } => "goto",
            Self::Waypoints { .. } => "waypoints",
            Self::Manual { .. } => "manual",
            Self::EmergencyStop {} => "emergency_stop",
            Self::Reset {} => "reset",
        }
    }

    /// Checks every number: finite, and in its range. Where the drone may go (the geofence)
    /// is the server's check, not this one.
    pub fn validate(&self) -> Result<(), InvalidCommand> {
        match self {
            Self::Takeoff { height_m } => match height_m {
                Some(h) if !(h.is_finite() && (0.1..=3.0).contains(h)) => Err(InvalidCommand(
                    "height_m must be between 0.1 and 3 m".to_owned(),
                )),
                _ => Ok(()),
            },
            Self::Goto {
                position_m,
                yaw_rad,
                speed_m_s,
            } => {
                finite3("position_m", position_m)?;
                if yaw_rad.is_some_and(|y| !y.is_finite()) {
                    return Err(InvalidCommand("yaw_rad must be finite".to_owned()));
                }
                speed_ok(*speed_m_s)
            }
            Self::Waypoints {
                waypoints,
                speed_m_s,
            } => {
                if waypoints.is_empty() {
                    return Err(InvalidCommand("waypoints must not be empty".to_owned()));
                }
                if waypoints.len() > MAX_WAYPOINTS {
                    return Err(InvalidCommand(format!(
                        "at most {MAX_WAYPOINTS} waypoints per mission"
                    )));
                }
                for (i, w) in waypoints.iter().enumerate() {
                    finite3(&format!("waypoints[{i}]"), w)?;
                }
                speed_ok(*speed_m_s)
            }
            Self::Manual { axes, yaw } => {
                if axes
                    .iter()
                    .chain([yaw])
                    .all(|a| a.is_finite() && a.abs() <= 1.0)
                {
                    Ok(())
                } else {
                    Err(InvalidCommand(
                        "manual axes and yaw must be finite and in [-1, 1]".to_owned(),
                    ))
                }
            }
            Self::Land {} | Self::Hover {} | Self::EmergencyStop {} | Self::Reset {} => Ok(()),
        }
    }
}

/// The answer to an accepted command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandReply {
    /// The drones the command was applied to.
    pub drones: Vec<u32>,
    /// The command's `type`.
    pub command: String,
}

/// Typed error codes of the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not valid JSON, unknown field or type, wrong shape.
    BadRequest,
    /// A number out of range or not finite.
    InvalidValue,
    /// No drone with that id.
    UnknownDrone,
    /// A target point outside the geofence.
    OutsideGeofence,
    /// Not possible in the drone's current state (e.g. take-off while emergency-stopped).
    InvalidState,
    /// The body or message is larger than [`MAX_MESSAGE_BYTES`].
    PayloadTooLarge,
    /// Missing or wrong access token.
    Unauthorized,
    /// A request from a page of another origin or site (`Origin`, `Sec-Fetch-Site`).
    ForbiddenOrigin,
    /// No such route.
    NotFound,
    /// Replay controls when the server is not replaying.
    NotReplaying,
    /// The `Host` header does not name this server (DNS rebinding, or a name not configured
    /// with `--allow-host`).
    ForbiddenHost,
    /// A state-changing request without `Content-Type: application/json`.
    UnsupportedMediaType,
}

/// An error answer: a code a program can match on and a message a person can read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApiError {
    /// What kind of error.
    pub code: ErrorCode,
    /// What went wrong and what to do about it.
    pub message: String,
}

impl ApiError {
    /// An error with a code and message.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

impl core::fmt::Display for ApiError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}: {}", self.code, self.message)
    }
}

impl std::error::Error for ApiError {}

/// A drone's flight state as the console shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FlightStatus {
    /// On the ground, motors off.
    #[default]
    Idle,
    /// Climbing to the take-off height.
    TakingOff,
    /// Airborne, tracking its setpoint.
    Flying,
    /// Descending to land.
    Landing,
    /// Landed, motors off.
    Landed,
    /// Reacting to a detected collision.
    CollisionReaction,
    /// Lost its poses: descending blind.
    FailsafeDescent,
    /// Motors cut until a reset.
    EmergencyStop,
    /// No telemetry from the drone for a while.
    Unreachable,
}

/// What the server is doing with a drone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Activity {
    /// Nothing commanded: on the ground.
    #[default]
    Idle,
    /// Taking off.
    Takeoff,
    /// Holding a point.
    Hover,
    /// On a trajectory to a point.
    Goto,
    /// Flying a waypoint list.
    Mission,
    /// Following stick input.
    Manual,
    /// Landing.
    Land,
    /// Stopped by an emergency stop.
    Stopped,
}

/// One drone's state, in `GET /api/v1/drones` and in every telemetry frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DroneState {
    /// The drone's id.
    pub id: u32,
    /// Its name (the mocap body name).
    pub name: String,
    /// Flight state reported by the drone.
    pub status: FlightStatus,
    /// What the server is doing with it.
    pub activity: Activity,
    /// Estimated position (world) [m].
    pub position_m: [f32; 3],
    /// Estimated velocity (world) [m/s].
    pub velocity_m_s: [f32; 3],
    /// Estimated attitude, `world_from_body`, `[w, x, y, z]`.
    pub attitude_wxyz: [f32; 4],
    /// The setpoint the drone is tracking (world) [m].
    pub setpoint_m: [f32; 3],
    /// Estimated external (disturbance) force (world) [N].
    pub force_n: [f32; 3],
    /// Collective thrust command [N].
    pub thrust_n: f32,
    /// Battery voltage from the onboard sensor [V].
    pub battery_v: f32,
    /// Battery current from the onboard sensor [A].
    pub current_a: f32,
    /// Link quality, cflib's definition [%]; `None` before the first exchange.
    pub link_quality_pct: Option<f32>,
    /// `true` when the mocap saw the drone recently.
    pub mocap_ok: bool,
    /// Index of the waypoint being flown to, in a mission.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoint_index: Option<u32>,
    /// The drone's firmware reports no force estimate (stock Crazyflie firmware: its log has
    /// no `swarmdeck.*` variables): `force_n` is zero and means nothing, and there are no
    /// collision events.
    #[serde(default, skip_serializing_if = "is_false")]
    pub no_force_estimate: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Telemetry of the whole swarm at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TelemetryFrame {
    /// Frame number, counting from 0 at server start (gaps: frames a slow client missed).
    pub seq: u64,
    /// Flight time (simulated or wall-clock since start) [s].
    pub t_s: f64,
    /// Server wall-clock time when the frame was made, Unix epoch [µs] (for latency).
    pub wall_us: u64,
    /// Every drone.
    pub drones: Vec<DroneState>,
}

/// How bad an event is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// Worth knowing.
    Info,
    /// Needs attention.
    Warning,
    /// Something was stopped or refused.
    Error,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// A command was accepted.
    Command,
    /// A command was refused.
    CommandRejected,
    /// Take-off complete.
    TakeoffComplete,
    /// The drone detected its landing.
    Landed,
    /// The drone detected a collision.
    Collision,
    /// A waypoint of a mission was reached.
    WaypointReached,
    /// A mission is complete.
    MissionComplete,
    /// A drone left the geofence and was stopped.
    GeofenceBreach,
    /// Two drones closer than the minimum separation.
    SeparationWarning,
    /// Battery low: returning and landing.
    LowBattery,
    /// No answer from the drone.
    LinkLost,
    /// The drone answers again.
    LinkRestored,
    /// The mocap lost the drone.
    MocapLost,
    /// The mocap sees the drone again.
    MocapRestored,
    /// Emergency stop.
    EmergencyStop,
    /// Manual control timed out (no input): holding.
    DeadMan,
    /// Anything else the server reports.
    Notice,
}

/// Something that happened, for the event log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// Flight time [s].
    pub t_s: f64,
    /// The drone it concerns, if one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drone: Option<u32>,
    /// What kind.
    pub kind: EventKind,
    /// How bad.
    pub severity: Severity,
    /// For people.
    pub message: String,
}

/// An axis-aligned box (world) [m].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    /// Lowest corner [m].
    pub min_m: [f32; 3],
    /// Highest corner [m].
    pub max_m: [f32; 3],
}

impl Aabb {
    /// `true` if `p` is inside or on the box.
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|i| p[i] >= self.min_m[i] && p[i] <= self.max_m[i])
    }
}

/// The static scene: what the console draws besides the drones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Where drones may fly; waypoints outside are refused.
    pub geofence: Aabb,
    /// Obstacles.
    pub obstacles: Vec<Aabb>,
    /// Top speed of manual control [m/s].
    pub manual_speed_m_s: f32,
}

/// Replay state, when the server replays a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayStatus {
    /// The recording's file name.
    pub file: String,
    /// Length [s].
    pub duration_s: f64,
    /// Where the replay is [s from its start].
    pub position_s: f64,
    /// `true` while paused.
    pub paused: bool,
}

/// What the server tells a WebSocket client.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ServerMessage {
    /// First message after connecting.
    Hello {
        /// The server's version.
        server_version: String,
        /// The scene.
        scene: Scene,
        /// Replay state, if replaying.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        replay: Option<ReplayStatus>,
        /// The last events, oldest first.
        events: Vec<Event>,
    },
    /// A telemetry frame.
    Telemetry {
        /// The frame.
        frame: TelemetryFrame,
    },
    /// An event.
    Event {
        /// The event.
        event: Event,
    },
    /// The answer to a [`ClientMessage::Command`] or [`ClientMessage::Replay`].
    Reply {
        /// The request id the client gave.
        request: u64,
        /// Success.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ok: Option<CommandReply>,
        /// Failure.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        error: Option<ApiError>,
    },
    /// Replay position and state changed.
    Replay {
        /// The state.
        status: ReplayStatus,
    },
}

/// Replay controls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplayControl {
    /// Play from the current position.
    Play {},
    /// Pause.
    Pause {},
    /// Jump to a position [s from the start].
    Seek {
        /// Where [s].
        position_s: f64,
    },
}

/// What a WebSocket client tells the server.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMessage {
    /// A command, as `POST /swarm/commands` takes it.
    Command {
        /// Echoed in the reply.
        request: u64,
        /// The selection; absent means every drone.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        drones: Option<Vec<u32>>,
        /// What to do.
        command: Command,
    },
    /// Replay controls.
    Replay {
        /// Echoed in the reply.
        request: u64,
        /// What to do.
        control: ReplayControl,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse_from_the_documented_json() {
        let c: Command = serde_json::from_str(r#"{"type": "takeoff", "height_m": 0.6}"#).unwrap();
        assert_eq!(
            c,
            Command::Takeoff {
                height_m: Some(0.6)
            }
        );
        let c: Command =
            serde_json::from_str(r#"{"type": "goto", "position_m": [1, 2, 0.5]}"#).unwrap();
        assert!(matches!(
            c,
            Command::Goto {
                position_m: [1.0, 2.0, 0.5],
                ..
            }
        ));
        let c: Command = serde_json::from_str(r#"{"type": "land"}"#).unwrap();
        assert_eq!(c, Command::Land {});
        let c: Command = serde_json::from_str(r#"{"type": "emergency_stop"}"#).unwrap();
        assert_eq!(c, Command::EmergencyStop {});
    }

    #[test]
    fn unknown_types_and_fields_are_refused() {
        assert!(serde_json::from_str::<Command>(r#"{"type": "fly_away"}"#).is_err());
        assert!(serde_json::from_str::<Command>(r#"{"type": "land", "now": true}"#).is_err());
        assert!(
            serde_json::from_str::<Command>(r#"{"type": "goto", "position_m": [1, 2]}"#).is_err()
        );
        assert!(
            serde_json::from_str::<ClientMessage>(r#"{"op": "command", "request": 1}"#).is_err()
        );
    }

    #[test]
    fn validation_catches_bad_numbers() {
        let bad = [
            Command::Takeoff {
                height_m: Some(9.0),
            },
            Command::Goto {
                position_m: [f32::NAN, 0.0, 1.0],
                yaw_rad: None,
                speed_m_s: None,
            },
            Command::Waypoints {
                waypoints: vec![],
                speed_m_s: None,
            },
            Command::Manual {
                axes: [0.0, 2.0, 0.0],
                yaw: 0.0,
            },
            Command::Goto {
                position_m: [0.0; 3],
                yaw_rad: None,
                speed_m_s: Some(-1.0),
            },
        ];
        for c in bad {
            assert!(c.validate().is_err(), "{c:?}");
        }
        assert!(Command::Takeoff { height_m: None }.validate().is_ok());
    }

    #[test]
    fn server_messages_round_trip() {
        let m = ServerMessage::Telemetry {
            frame: TelemetryFrame {
                seq: 3,
                t_s: 1.5,
                wall_us: 7,
                drones: vec![DroneState {
                    id: 2,
                    name: "cf2".into(),
                    link_quality_pct: Some(100.0),
                    ..DroneState::default()
                }],
            },
        };
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.starts_with(r#"{"kind":"telemetry""#), "{json}");
        assert_eq!(serde_json::from_str::<ServerMessage>(&json).unwrap(), m);
    }
}
