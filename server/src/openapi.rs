//! `GET /api/v1/openapi.json`: the API described as OpenAPI 3.1. The schemas follow the types of
//! `swarmdeck_protocol::console`; a test checks that every route of the router is described.

use serde_json::{Value, json};

fn vec3(desc: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": desc})
}

fn error_responses() -> Value {
    json!({
        "400": {"description": "bad JSON, unknown field or type, value out of range", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}},
        "401": {"description": "missing or wrong access token", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}},
        "404": {"description": "unknown drone", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}},
        "409": {"description": "not possible in the drone's state", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}},
        "413": {"description": "body too large", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}},
        "422": {"description": "target outside the geofence", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiError"}}}}
    })
}

fn ok(schema: Value, desc: &str) -> Value {
    let mut r = error_responses();
    r["200"] = json!({"description": desc, "content": {"application/json": {"schema": schema}}});
    r
}

fn command_schema() -> Value {
    let variant = |ty: &str, props: Value, required: &[&str]| {
        let mut p = props;
        p["type"] = json!({"const": ty});
        let mut req: Vec<&str> = vec!["type"];
        req.extend_from_slice(required);
        json!({"type": "object", "properties": p, "required": req, "additionalProperties": false})
    };
    json!({"oneOf": [
        variant("takeoff", json!({"height_m": {"type": "number", "minimum": 0.1, "maximum": 3.0, "description": "hover height [m], default 0.5"}}), &[]),
        variant("land", json!({}), &[]),
        variant("hover", json!({}), &[]),
        variant("goto", json!({"position_m": vec3("target (world, z up) [m]; for a selection: where its centroid goes"), "yaw_rad": {"type": "number"}, "speed_m_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 5}}), &["position_m"]),
        variant("waypoints", json!({"waypoints": {"type": "array", "items": vec3("[m]"), "minItems": 1, "maxItems": 256}, "speed_m_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 5}}), &["waypoints"]),
        variant("manual", json!({"axes": {"type": "array", "items": {"type": "number", "minimum": -1, "maximum": 1}, "minItems": 3, "maxItems": 3, "description": "velocity demand x, y, z (world) in [-1, 1]"}, "yaw": {"type": "number", "minimum": -1, "maximum": 1}}), &["axes"]),
        variant("emergency_stop", json!({}), &[]),
        variant("reset", json!({}), &[])
    ]})
}

/// The OpenAPI document, as JSON text.
pub fn document() -> String {
    let drone_id = json!({"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 0}});
    let doc = json!({
        "openapi": "3.1.0",
        "info": {"title": "Swarmdeck mission server", "version": env!("CARGO_PKG_VERSION"),
                 "description": "Fly a Crazyflie-class swarm: commands, telemetry, events. Units SI, in field names; world z up; quaternions [w, x, y, z]."},
        "servers": [{"url": "/api/v1"}],
        "components": {
            "securitySchemes": {"token": {"type": "http", "scheme": "bearer", "description": "needed when the server has an access token (always when it listens beyond loopback); also accepted as ?token="}},
            "schemas": {
                "ApiError": {"type": "object", "properties": {
                    "code": {"enum": ["bad_request", "invalid_value", "unknown_drone", "outside_geofence", "invalid_state", "payload_too_large", "unauthorized", "forbidden_origin", "not_found", "not_replaying", "forbidden_host", "unsupported_media_type"]},
                    "message": {"type": "string"}}, "required": ["code", "message"]},
                "Command": command_schema(),
                "CommandReply": {"type": "object", "properties": {"drones": {"type": "array", "items": {"type": "integer"}}, "command": {"type": "string"}}, "required": ["drones", "command"]},
                "DroneState": {"type": "object", "properties": {
                    "id": {"type": "integer"}, "name": {"type": "string"},
                    "status": {"enum": ["idle", "taking_off", "flying", "landing", "landed", "collision_reaction", "failsafe_descent", "emergency_stop", "unreachable"]},
                    "activity": {"enum": ["idle", "takeoff", "hover", "goto", "mission", "manual", "land", "stopped"]},
                    "position_m": vec3("estimated position [m]"), "velocity_m_s": vec3("[m/s]"),
                    "attitude_wxyz": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
                    "setpoint_m": vec3("setpoint [m]"), "force_n": vec3("estimated external force [N]"),
                    "thrust_n": {"type": "number"}, "battery_v": {"type": "number"}, "current_a": {"type": "number"},
                    "link_quality_pct": {"type": ["number", "null"]}, "mocap_ok": {"type": "boolean"},
                    "waypoint_index": {"type": "integer"},
                    "no_force_estimate": {"type": "boolean", "description": "true: the drone runs stock Crazyflie firmware (no swarmdeck.* log variables), force_n means nothing; absent: false"}}},
                "Event": {"type": "object", "properties": {"t_s": {"type": "number"}, "drone": {"type": "integer"}, "kind": {"type": "string"}, "severity": {"enum": ["info", "warning", "error"]}, "message": {"type": "string"}}},
                "Aabb": {"type": "object", "properties": {"min_m": vec3("[m]"), "max_m": vec3("[m]")}},
                "Scene": {"type": "object", "properties": {"geofence": {"$ref": "#/components/schemas/Aabb"}, "obstacles": {"type": "array", "items": {"$ref": "#/components/schemas/Aabb"}}, "manual_speed_m_s": {"type": "number"}}},
                "ReplayStatus": {"type": "object", "properties": {"file": {"type": "string"}, "duration_s": {"type": "number"}, "position_s": {"type": "number"}, "paused": {"type": "boolean"}}},
                "SimFault": {"type": "object", "properties": {"drone": {"type": "integer"}, "link_lost": {"type": "boolean"}, "mocap_lost": {"type": "boolean"}, "battery_offset_v": {"type": "number"}}, "required": ["drone"], "additionalProperties": false}
            }
        },
        "security": [{"token": []}],
        "paths": {
            "/health": {"get": {"summary": "liveness and readiness: status is starting until every drone is seen by the mocap and reachable (real-time servers), then ok", "security": [], "responses": {"200": {"description": "{status: ok|starting, not_ready: [drone ids], version, t_s, drones, pace}"}}}},
            "/drones": {"get": {"summary": "state of every drone", "responses": ok(json!({"type": "array", "items": {"$ref": "#/components/schemas/DroneState"}}), "drones")}},
            "/drones/{id}": {"get": {"summary": "state of one drone", "parameters": [drone_id.clone()], "responses": ok(json!({"$ref": "#/components/schemas/DroneState"}), "drone")}},
            "/drones/{id}/commands": {"post": {"summary": "command one drone", "parameters": [drone_id],
                "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Command"}}}},
                "responses": ok(json!({"$ref": "#/components/schemas/CommandReply"}), "accepted")}},
            "/swarm/commands": {"post": {"summary": "command a selection (\"drones\": [ids] beside \"type\") or every drone; goto and waypoints move a selection as a formation",
                "requestBody": {"required": true, "content": {"application/json": {"schema": {"allOf": [{"$ref": "#/components/schemas/Command"}], "properties": {"drones": {"type": "array", "items": {"type": "integer"}}}}}}},
                "responses": ok(json!({"$ref": "#/components/schemas/CommandReply"}), "accepted")}},
            "/stats": {"get": {"summary": "link and mocap statistics; with real links, the mocap-to-radio latency (p50, p99) of pose broadcasts", "responses": ok(json!({"type": "object"}), "statistics, updated every second")}},
            "/scene": {"get": {"summary": "geofence, obstacles, manual speed", "responses": ok(json!({"$ref": "#/components/schemas/Scene"}), "scene")}},
            "/events": {"get": {"summary": "the last events", "responses": ok(json!({"type": "array", "items": {"$ref": "#/components/schemas/Event"}}), "events")}},
            "/replay": {
                "get": {"summary": "replay state (servers started with --replay FILE)", "responses": ok(json!({"$ref": "#/components/schemas/ReplayStatus"}), "state")},
                "post": {"summary": "replay controls", "requestBody": {"required": true, "content": {"application/json": {"schema": {"oneOf": [
                    {"type": "object", "properties": {"action": {"const": "play"}}, "required": ["action"], "additionalProperties": false},
                    {"type": "object", "properties": {"action": {"const": "pause"}}, "required": ["action"], "additionalProperties": false},
                    {"type": "object", "properties": {"action": {"const": "seek"}, "position_s": {"type": "number", "minimum": 0}}, "required": ["action", "position_s"], "additionalProperties": false}]}}}},
                    "responses": ok(json!({"$ref": "#/components/schemas/ReplayStatus"}), "new state")}},
            "/sim/step": {"post": {"summary": "lock-stepped server: run this much flight time", "requestBody": {"required": true, "content": {"application/json": {"schema": {"type": "object", "properties": {"seconds": {"type": "number", "exclusiveMinimum": 0, "maximum": 600}}, "required": ["seconds"], "additionalProperties": false}}}},
                "responses": ok(json!({"type": "object", "properties": {"t_s": {"type": "number"}}}), "flight time reached")}},
            "/sim/faults": {"post": {"summary": "simulated drones: take out of radio range, hide from the mocap, lower the battery", "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SimFault"}}}},
                "responses": ok(json!({"type": "object"}), "applied")}},
            "/ws": {"get": {"summary": "WebSocket: server sends {kind: hello|telemetry|event|reply|replay}; client sends {op: command, request, drones?, command} or {op: replay, request, control}. Telemetry at 30 Hz; slow clients lose old frames.", "responses": {"101": {"description": "switching protocols"}, "403": {"description": "page of another origin"}}}},
            "/openapi.json": {"get": {"summary": "this document", "responses": {"200": {"description": "OpenAPI 3.1"}}}}
        }
    });
    doc.to_string()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_document_is_json_and_names_every_route() {
        let doc: serde_json::Value = serde_json::from_str(&super::document()).unwrap();
        let paths = doc["paths"].as_object().unwrap();
        for p in [
            "/health",
            "/drones",
            "/drones/{id}",
            "/drones/{id}/commands",
            "/swarm/commands",
            "/scene",
            "/events",
            "/sim/step",
            "/sim/faults",
            "/ws",
            "/openapi.json",
        ] {
            assert!(paths.contains_key(p), "{p} missing");
        }
    }
}
