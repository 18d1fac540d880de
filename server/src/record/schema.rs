//! The JSON Schemas of the recorded channels, written by hand from the types in
//! `swarmdeck_protocol::console` (the tests check them against serde's output).

use serde_json::{Value, json};

/// Schema name of `/telemetry`.
pub(crate) const TELEMETRY_NAME: &str = "swarmdeck.TelemetryFrame";
/// Schema name of `/poses` (Foxglove's well-known name; it must be exactly this).
pub(crate) const POSES_NAME: &str = "foxglove.PosesInFrame";
/// Schema name of `/commands`.
pub(crate) const COMMAND_NAME: &str = "swarmdeck.RecordedCommand";
/// Schema name of `/events`.
pub(crate) const EVENT_NAME: &str = "swarmdeck.Event";

pub(crate) const FLIGHT_STATUSES: &[&str] = &[
    "idle",
    "taking_off",
    "flying",
    "landing",
    "landed",
    "collision_reaction",
    "failsafe_descent",
    "emergency_stop",
    "unreachable",
];

pub(crate) const ACTIVITIES: &[&str] = &[
    "idle", "takeoff", "hover", "goto", "mission", "manual", "land", "stopped",
];

pub(crate) const EVENT_KINDS: &[&str] = &[
    "command",
    "command_rejected",
    "takeoff_complete",
    "landed",
    "collision",
    "waypoint_reached",
    "mission_complete",
    "geofence_breach",
    "separation_warning",
    "low_battery",
    "link_lost",
    "link_restored",
    "mocap_lost",
    "mocap_restored",
    "emergency_stop",
    "dead_man",
    "notice",
];

pub(crate) const SEVERITIES: &[&str] = &["info", "warning", "error"];

fn vec_n(n: usize, description: &str) -> Value {
    json!({
        "type": "array",
        "items": {"type": "number"},
        "minItems": n,
        "maxItems": n,
        "description": description,
    })
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn uint(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

/// `DroneState`.
fn drone_state() -> Value {
    json!({
        "type": "object",
        "title": "swarmdeck.DroneState",
        "additionalProperties": false,
        "properties": {
            "id": uint("The drone's id"),
            "name": {"type": "string", "description": "Its name (the mocap body name)"},
            "status": {"type": "string", "enum": FLIGHT_STATUSES, "description": "Flight state reported by the drone"},
            "activity": {"type": "string", "enum": ACTIVITIES, "description": "What the server is doing with it"},
            "position_m": vec_n(3, "Estimated position (world, z up) [m]"),
            "velocity_m_s": vec_n(3, "Estimated velocity (world) [m/s]"),
            "attitude_wxyz": vec_n(4, "Estimated attitude, world_from_body, [w, x, y, z]"),
            "setpoint_m": vec_n(3, "The setpoint the drone is tracking (world) [m]"),
            "force_n": vec_n(3, "Estimated external force (world) [N]"),
            "thrust_n": number("Collective thrust command [N]"),
            "battery_v": number("Battery voltage [V]"),
            "current_a": number("Battery current [A]"),
            "link_quality_pct": {"type": ["number", "null"], "description": "Link quality [%]; null before the first exchange"},
            "mocap_ok": {"type": "boolean", "description": "true when the mocap saw the drone recently"},
            "waypoint_index": uint("Index of the waypoint being flown to, in a mission (absent otherwise)"),
        },
        "required": [
            "id", "name", "status", "activity", "position_m", "velocity_m_s", "attitude_wxyz",
            "setpoint_m", "force_n", "thrust_n", "battery_v", "current_a", "link_quality_pct",
            "mocap_ok",
        ],
    })
}

/// `TelemetryFrame`.
pub(crate) fn telemetry() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": TELEMETRY_NAME,
        "description": "Telemetry of the whole swarm at one instant",
        "type": "object",
        "additionalProperties": false,
        "properties": {
            "seq": uint("Frame number, from 0 at server start"),
            "t_s": number("Flight time [s]"),
            "wall_us": uint("Server wall-clock time, Unix epoch [µs]"),
            "drones": {"type": "array", "items": drone_state()},
        },
        "required": ["seq", "t_s", "wall_us", "drones"],
    })
}

/// `Event`.
fn event_object() -> Value {
    json!({
        "type": "object",
        "additionalProperties": false,
        "properties": {
            "t_s": number("Flight time [s]"),
            "drone": uint("The drone it concerns (absent: none)"),
            "kind": {"type": "string", "enum": EVENT_KINDS},
            "severity": {"type": "string", "enum": SEVERITIES},
            "message": {"type": "string"},
        },
        "required": ["t_s", "kind", "severity", "message"],
    })
}

/// `Event`, as the `/events` schema.
pub(crate) fn event() -> Value {
    let mut v = event_object();
    v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    v["title"] = json!(EVENT_NAME);
    v["description"] = json!("Something that happened, for the event log");
    v
}

/// One variant of `Command`: its `type` tag, its other properties and which are required.
fn command_variant(tag: &str, properties: Value, required: &[&str]) -> Value {
    let mut props = properties;
    props["type"] = json!({"const": tag});
    let mut req = vec!["type"];
    req.extend_from_slice(required);
    json!({
        "type": "object",
        "additionalProperties": false,
        "properties": props,
        "required": req,
    })
}

/// `Command`: one object per variant, told apart by `type`.
pub(crate) fn command_object() -> Value {
    let speed = json!({"type": "number", "exclusiveMinimum": 0, "maximum": 5, "description": "Cruise speed [m/s]"});
    json!({
        "oneOf": [
            command_variant("takeoff", json!({"height_m": {"type": "number", "description": "Hover height [m]"}}), &[]),
            command_variant("land", json!({}), &[]),
            command_variant("hover", json!({}), &[]),
            command_variant("goto", json!({
                "position_m": vec_n(3, "Target position (world) [m]"),
                "yaw_rad": number("Target heading [rad]"),
                "speed_m_s": speed.clone(),
            }), &["position_m"]),
            command_variant("waypoints", json!({
                "waypoints": {"type": "array", "items": vec_n(3, "A point (world) [m]"), "minItems": 1},
                "speed_m_s": speed,
            }), &["waypoints"]),
            command_variant("manual", json!({
                "axes": vec_n(3, "Velocity demand, world x, y, z, in [-1, 1]"),
                "yaw": number("Yaw-rate demand in [-1, 1]"),
            }), &["axes"]),
            command_variant("emergency_stop", json!({}), &[]),
            command_variant("reset", json!({}), &[]),
        ]
    })
}

/// [`super::RecordedCommand`].
pub(crate) fn recorded_command() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": COMMAND_NAME,
        "description": "A command the server accepted: when, for which drones, what",
        "type": "object",
        "additionalProperties": false,
        "properties": {
            "t_s": number("Flight time [s]"),
            "drones": {"type": "array", "items": {"type": "integer", "minimum": 0}},
            "command": command_object(),
        },
        "required": ["t_s", "drones", "command"],
    })
}

/// Foxglove's `PosesInFrame` (JSON encoding), as its documentation gives it.
pub(crate) fn poses_in_frame() -> Value {
    let xyz = |title: &str| {
        json!({
            "title": title,
            "type": "object",
            "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
            "required": ["x", "y", "z"],
        })
    };
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": POSES_NAME,
        "description": "An array of timestamped poses for an object or reference frame in 3D space",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "title": "time",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
                },
                "description": "Timestamp of pose",
            },
            "frame_id": {"type": "string", "description": "Frame of reference for pose position and orientation"},
            "poses": {
                "type": "array",
                "description": "Poses in 3D space",
                "items": {
                    "title": "foxglove.Pose",
                    "type": "object",
                    "properties": {
                        "position": xyz("foxglove.Vector3"),
                        "orientation": {
                            "title": "foxglove.Quaternion",
                            "type": "object",
                            "properties": {
                                "x": {"type": "number"}, "y": {"type": "number"},
                                "z": {"type": "number"}, "w": {"type": "number"},
                            },
                            "required": ["x", "y", "z", "w"],
                        },
                    },
                    "required": ["position", "orientation"],
                },
            },
        },
        "required": ["timestamp", "frame_id", "poses"],
    })
}
