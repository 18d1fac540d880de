//! The HTTP and WebSocket API, versioned under `/api/v1`, and the web console's files at `/`.
//!
//! | method | path | body → answer |
//! |---|---|---|
//! | GET | `/api/v1/health` | `{"status":"ok"\|"starting","not_ready":[ids],"t_s":…,"drones":n}` |
//! | GET | `/api/v1/drones` | `[DroneState]` |
//! | GET | `/api/v1/drones/{id}` | `DroneState` |
//! | POST | `/api/v1/drones/{id}/commands` | `Command` → `CommandReply` |
//! | POST | `/api/v1/swarm/commands` | `Command` (+ `"drones": [ids]`) → `CommandReply` |
//! | GET | `/api/v1/scene` | `Scene` |
//! | GET | `/api/v1/events` | `[Event]` (the last ones) |
//! | GET | `/api/v1/stats` | link and mocap statistics, mocap-to-radio latency (every second) |
//! | GET | `/api/v1/replay` | `ReplayStatus` (servers started with `--replay FILE`) |
//! | POST | `/api/v1/replay` | `ReplayControl` (`{"action": "play"\|"pause"\|"seek", "position_s": …}`) → `ReplayStatus` |
//! | POST | `/api/v1/sim/step` | `{"seconds": s}` → `{"t_s": …}` (lock-stepped servers) |
//! | POST | `/api/v1/sim/faults` | `SimFault` → `{}` (simulated drones) |
//! | GET | `/api/v1/ws` | WebSocket: `ServerMessage`s out, `ClientMessage`s in |
//! | GET | `/api/v1/openapi.json` | this table as OpenAPI 3.1 |
//!
//! Errors are a 4xx with an [`ApiError`] body (`{"code": "...", "message": "..."}`); a refused
//! request changes nothing. Security: every request must name this server in `Host`, and a
//! browser page must be of this server's origin (or `--allow-origin`); state-changing requests
//! need `Content-Type: application/json` ([`crate::request_guard`]). With an access token set
//! (always, when listening beyond loopback) every `/api/v1` route but `health` needs
//! `Authorization: Bearer TOKEN` (or, without that header, `?token=TOKEN`); bodies and WebSocket
//! messages are limited to [`MAX_MESSAGE_BYTES`].

use std::net::SocketAddr;
use std::sync::Arc;
use tower_http::trace::{DefaultMakeSpan, DefaultOnResponse, TraceLayer};

use axum::body::Bytes;
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade, close_code};
use axum::extract::{DefaultBodyLimit, Path, Query, Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use swarmdeck_protocol::console::{
    ApiError, ClientMessage, Command, ErrorCode, MAX_MESSAGE_BYTES, ServerMessage,
};
use tokio::sync::broadcast::error::RecvError;

use crate::request_guard::RequestPolicy;
use crate::runtime::{Hub, Pace, SimFault};
use crate::web_assets::WebSource;

/// Messages of one WebSocket client waiting for an answer (and answers waiting to be sent)
/// at most; one more closes the client (policy violation, with the reason).
pub const CLIENT_QUEUE: usize = 64;

/// What the routes share.
#[derive(Clone)]
pub struct AppState {
    hub: Hub,
    token: Option<Arc<str>>,
    web: Option<WebSource>,
    /// Which hosts and origins may reach the API ([`crate::request_guard`]).
    policy: Arc<RequestPolicy>,
}

impl std::fmt::Debug for AppState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AppState")
            .field("token", &self.token.as_ref().map(|_| "set"))
            .field("web", &self.web.as_ref().map(WebSource::describe))
            .finish()
    }
}

/// Settings of the API.
#[derive(Debug, Clone, Default)]
pub struct ApiConfig {
    /// Access token; `None` = open (loopback only).
    pub token: Option<String>,
    /// The web console's files (`index.html`, `pkg/…`): a folder or the copy embedded in the binary.
    pub web: Option<WebSource>,
    /// Extra origins whose pages may use the API and WebSocket (`--allow-origin`, e.g.
    /// `http://localhost:5173`), exactly as browsers send them.
    pub allowed_origins: Vec<String>,
    /// Extra host names the `Host` header may give besides loopback and the bound address
    /// (`--allow-host`, e.g. a DNS name of this machine).
    pub allowed_hosts: Vec<String>,
}

/// An error answer.
#[derive(Debug)]
pub struct Failure(pub ApiError);

impl From<ApiError> for Failure {
    fn from(e: ApiError) -> Self {
        Self(e)
    }
}

/// The HTTP status of an error code.
pub fn status_of(code: ErrorCode) -> StatusCode {
    match code {
        ErrorCode::BadRequest | ErrorCode::InvalidValue => StatusCode::BAD_REQUEST,
        ErrorCode::UnknownDrone | ErrorCode::NotFound => StatusCode::NOT_FOUND,
        ErrorCode::OutsideGeofence => StatusCode::UNPROCESSABLE_ENTITY,
        ErrorCode::InvalidState | ErrorCode::NotReplaying => StatusCode::CONFLICT,
        ErrorCode::PayloadTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        ErrorCode::Unauthorized => StatusCode::UNAUTHORIZED,
        ErrorCode::ForbiddenOrigin | ErrorCode::ForbiddenHost => StatusCode::FORBIDDEN,
        ErrorCode::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
    }
}

impl IntoResponse for Failure {
    fn into_response(self) -> Response {
        (status_of(self.0.code), Json(self.0)).into_response()
    }
}

fn fail(code: ErrorCode, message: impl Into<String>) -> Failure {
    Failure(ApiError::new(code, message))
}

/// Reads a JSON body of type `T`, refusing unknown fields, too-large bodies and bad JSON with
/// typed errors.
fn parse_json<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, Failure> {
    if body.len() > MAX_MESSAGE_BYTES {
        return Err(fail(
            ErrorCode::PayloadTooLarge,
            format!("body over {MAX_MESSAGE_BYTES} bytes"),
        ));
    }
    serde_json::from_slice(body).map_err(|e| fail(ErrorCode::BadRequest, format!("bad JSON: {e}")))
}

/// A body, with the size limit turned into a typed error.
async fn body_bytes(req: Request) -> Result<Bytes, Failure> {
    axum::body::to_bytes(req.into_body(), MAX_MESSAGE_BYTES)
        .await
        .map_err(|_| {
            fail(
                ErrorCode::PayloadTooLarge,
                format!("body over {MAX_MESSAGE_BYTES} bytes (or unreadable)"),
            )
        })
}

/// Splits a swarm command body into its selection and its command.
pub fn parse_swarm_command(body: &[u8]) -> Result<(Option<Vec<u32>>, Command), Failure> {
    let mut value: serde_json::Value = parse_json(body)?;
    let drones = match value.as_object_mut() {
        Some(map) => match map.remove("drones") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => Some(serde_json::from_value::<Vec<u32>>(v).map_err(|e| {
                fail(
                    ErrorCode::BadRequest,
                    format!("\"drones\" must be a list of drone ids: {e}"),
                )
            })?),
        },
        None => {
            return Err(fail(
                ErrorCode::BadRequest,
                "the body must be a JSON object",
            ));
        }
    };
    let command = serde_json::from_value(value)
        .map_err(|e| fail(ErrorCode::BadRequest, format!("bad command: {e}")))?;
    Ok((drones, command))
}

/// The router of a server bound to `bound`.
pub fn router(hub: Hub, config: ApiConfig, bound: SocketAddr) -> Router {
    let policy = RequestPolicy {
        bound,
        allowed_hosts: config
            .allowed_hosts
            .iter()
            .map(|h| h.trim().to_ascii_lowercase())
            .collect(),
        allowed_origins: config.allowed_origins,
    };
    let state = AppState {
        hub,
        token: config.token.map(Arc::from),
        web: config.web,
        policy: Arc::new(policy),
    };
    let api = Router::new()
        .route("/drones", get(drones))
        .route("/drones/{id}", get(drone))
        .route("/drones/{id}/commands", post(drone_command))
        .route("/swarm/commands", post(swarm_command))
        .route("/scene", get(scene))
        .route("/events", get(events))
        .route("/stats", get(stats))
        .route("/replay", get(replay_status).post(replay_control))
        .route("/sim/step", post(sim_step))
        .route("/sim/faults", post(sim_fault))
        .route("/ws", get(ws))
        .route("/openapi.json", get(openapi))
        .route_layer(middleware::from_fn_with_state(state.clone(), auth))
        .route("/health", get(health))
        .fallback(api_not_found);
    Router::new()
        .nest("/api/v1", api)
        .fallback(get(static_file))
        .layer(DefaultBodyLimit::max(MAX_MESSAGE_BYTES))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        // One `info` line per request, when it is answered: method, path, status, latency.
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(DefaultMakeSpan::new().level(tracing::Level::INFO))
                .on_request(())
                .on_response(DefaultOnResponse::new().level(tracing::Level::INFO)),
        )
        .with_state(state)
}

/// Refuses, before any handler, requests a page of another site could make through the
/// operator's browser ([`crate::request_guard`]).
async fn guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let headers = req.headers();
    let text = |name: header::HeaderName| headers.get(name).and_then(|v| v.to_str().ok());
    let host = text(header::HOST)
        .map(str::to_owned)
        .or_else(|| req.uri().authority().map(|a| a.to_string()));
    let verdict = state.policy.check_host(host.as_deref()).and_then(|()| {
        if req.method().is_safe() {
            Ok(())
        } else {
            state.policy.check_state_change(
                text(header::ORIGIN),
                headers.get("sec-fetch-site").and_then(|v| v.to_str().ok()),
                text(header::CONTENT_TYPE),
            )
        }
    });
    match verdict {
        Ok(()) => next.run(req).await,
        Err(e) => Failure(e).into_response(),
    }
}

#[derive(Debug, Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// `given == expected`, in a time that depends on `expected`'s length only (not on where the
/// first difference is, nor on `given`'s length).
fn constant_time_eq(given: &[u8], expected: &[u8]) -> bool {
    let mut diff = u8::from(given.len() != expected.len());
    for (i, e) in expected.iter().enumerate() {
        diff |= given.get(i).copied().unwrap_or(!e) ^ e;
    }
    diff == 0
}

/// The token of an `Authorization: Bearer TOKEN` header (the scheme in any case).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

async fn auth(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let Some(token) = &state.token else {
        return next.run(req).await;
    };
    // The header wins over `?token=` (which only browsers' WebSocket upgrades need).
    let given = match req.headers().get(header::AUTHORIZATION) {
        Some(v) => v.to_str().ok().and_then(bearer_token).map(str::to_owned),
        None => req.uri().query().and_then(serde_urlencoded_token),
    };
    match given {
        Some(t) if constant_time_eq(t.as_bytes(), token.as_bytes()) => next.run(req).await,
        Some(_) => fail(ErrorCode::Unauthorized, "wrong access token").into_response(),
        None => fail(
            ErrorCode::Unauthorized,
            "this server needs its access token: `Authorization: Bearer TOKEN` or `?token=TOKEN`",
        )
        .into_response(),
    }
}

fn serde_urlencoded_token(query: &str) -> Option<String> {
    let q: Query<TokenQuery> = Query::try_from_uri(&format!("/?{query}").parse().ok()?).ok()?;
    q.0.token
}

/// `status` is `"starting"` until every drone is ready to fly (seen by the motion capture
/// and reachable over its link), then `"ok"`: a script that waits for `"ok"` can take off at
/// once. Lock-stepped servers (time moves only on `POST /sim/step`, so nothing is seen before
/// the first step) and replays answer `"ok"` at once; `not_ready` lists the drones waiting.
async fn health(State(state): State<AppState>) -> impl IntoResponse {
    let snap = state.hub.snapshot.borrow().clone();
    let not_ready = &snap.not_ready;
    let waits =
        matches!(state.hub.pace, Pace::RealTime { .. }) && state.hub.replay_status().is_none();
    let starting = waits && (snap.drones.is_empty() || !not_ready.is_empty());
    Json(serde_json::json!({
        "status": if starting { "starting" } else { "ok" },
        "not_ready": not_ready,
        "version": env!("CARGO_PKG_VERSION"),
        "t_s": snap.t_s,
        "drones": snap.drones.len(),
        "pace": match state.hub.pace { Pace::Lockstep => "lockstep", Pace::RealTime { .. } => "realtime" },
    }))
}

async fn drones(State(state): State<AppState>) -> impl IntoResponse {
    let snap = state.hub.snapshot.borrow().clone();
    Json(snap.drones.clone())
}

fn parse_id(id: &str) -> Result<u32, Failure> {
    id.parse::<u32>().map_err(|_| {
        fail(
            ErrorCode::BadRequest,
            format!("drone id {id:?} is not a number"),
        )
    })
}

async fn drone(State(state): State<AppState>, Path(id): Path<String>) -> Result<Response, Failure> {
    let id = parse_id(&id)?;
    let snap = state.hub.snapshot.borrow().clone();
    snap.drones
        .iter()
        .find(|d| d.id == id)
        .map(|d| Json(d.clone()).into_response())
        .ok_or_else(|| fail(ErrorCode::UnknownDrone, format!("no drone with id {id}")))
}

async fn drone_command(
    State(state): State<AppState>,
    Path(id): Path<String>,
    req: Request,
) -> Result<Response, Failure> {
    let id = parse_id(&id)?;
    let body = body_bytes(req).await?;
    let command: Command = parse_json(&body)?;
    let reply = state.hub.command(Some(vec![id]), command).await?;
    Ok(Json(reply).into_response())
}

async fn swarm_command(State(state): State<AppState>, req: Request) -> Result<Response, Failure> {
    let body = body_bytes(req).await?;
    let (drones, command) = parse_swarm_command(&body)?;
    let reply = state.hub.command(drones, command).await?;
    Ok(Json(reply).into_response())
}

async fn scene(State(state): State<AppState>) -> impl IntoResponse {
    Json(state.hub.scene.clone())
}

async fn stats(State(state): State<AppState>) -> impl IntoResponse {
    let stats = state
        .hub
        .stats
        .lock()
        .map(|s| s.clone())
        .unwrap_or_default();
    Json(stats)
}

async fn events(State(state): State<AppState>) -> impl IntoResponse {
    let events: Vec<_> = state
        .hub
        .recent_events
        .lock()
        .map(|e| e.iter().cloned().collect())
        .unwrap_or_default();
    Json(events)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepBody {
    seconds: f64,
}

async fn sim_step(State(state): State<AppState>, req: Request) -> Result<Response, Failure> {
    let body = body_bytes(req).await?;
    let step: StepBody = parse_json(&body)?;
    let t_s = state.hub.step(step.seconds).await?;
    Ok(Json(serde_json::json!({ "t_s": t_s })).into_response())
}

async fn replay_status(State(state): State<AppState>) -> Result<Response, Failure> {
    state
        .hub
        .replay_status()
        .map(|s| Json(s).into_response())
        .ok_or_else(|| {
            fail(
                ErrorCode::NotReplaying,
                "this server is not replaying a recording",
            )
        })
}

async fn replay_control(State(state): State<AppState>, req: Request) -> Result<Response, Failure> {
    let body = body_bytes(req).await?;
    let control: swarmdeck_protocol::console::ReplayControl = parse_json(&body)?;
    let status = state.hub.replay(control).await?;
    Ok(Json(status).into_response())
}

async fn sim_fault(State(state): State<AppState>, req: Request) -> Result<Response, Failure> {
    let body = body_bytes(req).await?;
    let fault: SimFault = parse_json(&body)?;
    state.hub.fault(fault).await?;
    Ok(Json(serde_json::json!({})).into_response())
}

async fn api_not_found(req: Request) -> Failure {
    fail(
        ErrorCode::NotFound,
        format!(
            "no route {} {} (see /api/v1/openapi.json)",
            req.method(),
            req.uri().path()
        ),
    )
}

async fn openapi() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/json")],
        crate::openapi::document(),
    )
}

async fn ws(
    State(state): State<AppState>,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Result<Response, Failure> {
    state
        .policy
        .check_origin(headers.get(header::ORIGIN).and_then(|v| v.to_str().ok()))?;
    Ok(upgrade
        .max_message_size(MAX_MESSAGE_BYTES)
        .max_frame_size(MAX_MESSAGE_BYTES)
        .on_upgrade(move |socket| client(socket, state.hub))
        .into_response())
}

async fn client(socket: WebSocket, hub: Hub) {
    let (mut tx, mut rx) = socket.split();
    let mut telemetry = hub.telemetry.subscribe();
    let mut events = hub.events.subscribe();
    let hello = ServerMessage::Hello {
        server_version: env!("CARGO_PKG_VERSION").to_owned(),
        scene: hub.scene.clone(),
        replay: hub.replay_status(),
        events: hub
            .recent_events
            .lock()
            .map(|e| e.iter().cloned().collect())
            .unwrap_or_default(),
    };
    let Ok(hello) = serde_json::to_string(&hello) else {
        return;
    };
    if tx.send(Message::Text(hello.into())).await.is_err() {
        return;
    }
    // One worker per client answers its messages in order, from a bounded queue: a client
    // that sends faster than the runtime answers is closed, not given unbounded memory.
    // Replies go through their own queue so a command never waits behind telemetry.
    let (reply_tx, mut reply_rx) = tokio::sync::mpsc::channel::<String>(CLIENT_QUEUE);
    let (work_tx, mut work_rx) = tokio::sync::mpsc::channel::<String>(CLIENT_QUEUE);
    let worker_hub = hub.clone();
    let worker = tokio::spawn(async move {
        while let Some(text) = work_rx.recv().await {
            let reply = answer(&worker_hub, &text).await;
            let Ok(json) = serde_json::to_string(&reply) else {
                continue;
            };
            if reply_tx.send(json).await.is_err() {
                break;
            }
        }
    });
    loop {
        tokio::select! {
            frame = telemetry.recv() => match frame {
                Ok(json) => {
                    if tx.send(Message::Text(json.as_ref().into())).await.is_err() {
                        break;
                    }
                }
                // A slow client: the old frames are gone; carry on with the newest.
                Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => break,
            },
            event = events.recv() => match event {
                Ok(json) => {
                    if tx.send(Message::Text(json.as_ref().into())).await.is_err() {
                        break;
                    }
                }
                Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => break,
            },
            reply = reply_rx.recv() => match reply {
                Some(json) => {
                    if tx.send(Message::Text(json.into())).await.is_err() {
                        break;
                    }
                }
                // The worker is gone (it never ends while the client is open).
                None => break,
            },
            msg = rx.next() => match msg {
                Some(Ok(Message::Text(text))) => {
                    if work_tx.try_send(text.to_string()).is_err() {
                        let _ = tx
                            .send(Message::Close(Some(CloseFrame {
                                code: close_code::POLICY,
                                reason: format!(
                                    "more than {CLIENT_QUEUE} messages waiting for an answer: \
                                     read the replies before sending more"
                                )
                                .into(),
                            })))
                            .await;
                        break;
                    }
                }
                Some(Ok(Message::Binary(_))) => {
                    let reply = ServerMessage::Reply {
                        request: 0,
                        ok: None,
                        error: Some(ApiError::new(ErrorCode::BadRequest, "binary messages are not understood: send JSON text")),
                    };
                    if let Ok(json) = serde_json::to_string(&reply)
                        && tx.send(Message::Text(json.into())).await.is_err()
                    {
                        break;
                    }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
        }
    }
    // Messages still queued are not answered: the client is gone.
    worker.abort();
}

/// The answer to one client message.
async fn answer(hub: &Hub, text: &str) -> ServerMessage {
    let msg: ClientMessage = match serde_json::from_str(text) {
        Ok(m) => m,
        Err(e) => {
            // Echo the request id if there is one, so the client can match the error.
            let request = serde_json::from_str::<serde_json::Value>(text)
                .ok()
                .and_then(|v| v.get("request").and_then(|r| r.as_u64()))
                .unwrap_or(0);
            return ServerMessage::Reply {
                request,
                ok: None,
                error: Some(ApiError::new(
                    ErrorCode::BadRequest,
                    format!("bad message: {e}"),
                )),
            };
        }
    };
    match msg {
        ClientMessage::Command {
            request,
            drones,
            command,
        } => match hub.command(drones, command).await {
            Ok(r) => ServerMessage::Reply {
                request,
                ok: Some(r),
                error: None,
            },
            Err(e) => ServerMessage::Reply {
                request,
                ok: None,
                error: Some(e),
            },
        },
        ClientMessage::Replay { request, control } => match hub.replay(control).await {
            Ok(_) => ServerMessage::Reply {
                request,
                ok: Some(swarmdeck_protocol::console::CommandReply {
                    drones: Vec::new(),
                    command: "replay".to_owned(),
                }),
                error: None,
            },
            Err(e) => ServerMessage::Reply {
                request,
                ok: None,
                error: Some(e),
            },
        },
    }
}

const NOT_BUILT: &str = "<!doctype html><meta charset=utf-8><title>Swarmdeck</title>\
<h1>Swarmdeck</h1><p>The web console is not built. Run <code>cargo xtask run</code> \
(it builds the console and starts the server), or pass <code>--web-dir DIR</code>.</p>\
<p>The API is at <a href=/api/v1/openapi.json>/api/v1/openapi.json</a>.</p>";

fn content_type(path: &str) -> &'static str {
    match path.rsplit('.').next() {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        Some("css") => "text/css",
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("json") => "application/json",
        Some("ico") => "image/x-icon",
        _ => "application/octet-stream",
    }
}

async fn static_file(State(state): State<AppState>, req: Request) -> Response {
    let path = req.uri().path().trim_start_matches('/');
    let path = if path.is_empty() { "index.html" } else { path };
    let safe = !path.contains("..") && !path.starts_with('/') && !path.contains('\\');
    let Some(site) = state.web.as_ref().filter(|_| safe) else {
        return if path == "index.html" {
            (
                [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
                NOT_BUILT,
            )
                .into_response()
        } else {
            (StatusCode::NOT_FOUND, "not found").into_response()
        };
    };
    let accept_gzip = req
        .headers()
        .get(header::ACCEPT_ENCODING)
        .and_then(|v| v.to_str().ok())
        .is_some_and(crate::web_assets::accepts_gzip);
    match site.read(path, accept_gzip).await {
        Some(file) => {
            let mut response = (
                [
                    (header::CONTENT_TYPE, content_type(path)),
                    (header::CACHE_CONTROL, "no-cache"),
                    (header::VARY, "accept-encoding"),
                ],
                file.bytes,
            )
                .into_response();
            if file.gzip {
                response.headers_mut().insert(
                    header::CONTENT_ENCODING,
                    header::HeaderValue::from_static("gzip"),
                );
            }
            response
        }
        None if path == "index.html" => (
            [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
            NOT_BUILT,
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "not found").into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swarm_bodies_split_into_selection_and_command() {
        let (d, c) = parse_swarm_command(br#"{"type":"land","drones":[1,2]}"#).unwrap();
        assert_eq!(d, Some(vec![1, 2]));
        assert_eq!(c, Command::Land {});
        assert!(parse_swarm_command(br#"{"type":"land","drones":"all"}"#).is_err());
        assert!(parse_swarm_command(br#"[1]"#).is_err());
        assert!(parse_swarm_command(br#"{"type":"land","extra":1}"#).is_err());
    }

    #[test]
    fn tokens_compare_whole_and_the_bearer_scheme_in_any_case() {
        assert!(constant_time_eq(b"secret", b"secret"));
        assert!(!constant_time_eq(b"secre", b"secret"));
        assert!(!constant_time_eq(b"secrets", b"secret"));
        assert!(!constant_time_eq(b"", b"secret"));
        assert!(!constant_time_eq(b"secreT", b"secret"));
        assert_eq!(bearer_token("Bearer abc"), Some("abc"));
        assert_eq!(bearer_token("bearer  abc "), Some("abc"));
        assert_eq!(bearer_token("Basic abc"), None);
        assert_eq!(bearer_token("Bearer"), None);
    }
}
