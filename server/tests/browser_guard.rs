//! What a web page of another site can do to a `swarmdeck` on the operator's machine, tried
//! against the real binary as a browser would send it: nothing. Cross-site `fetch` with
//! `mode: 'no-cors'` (a `text/plain` body needs no preflight), form posts from `Origin: null`,
//! DNS rebinding (`Host` and `Origin` both the attacker's name) and WebSocket upgrades from
//! another origin are refused before any handler, and the drones stay on the ground; the
//! console's own origin and scripts without `Origin` still work.

mod support;

use support::{Answer, raw, start};

/// The drones' flight statuses, as the API reports them.
fn statuses(addr: &str) -> Vec<String> {
    let a = raw(addr, "GET", "/api/v1/drones", &[("Host", addr)], "");
    assert_eq!(a.status, 200, "{a:?}");
    let drones: serde_json::Value = serde_json::from_str(&a.body).expect("JSON");
    drones
        .as_array()
        .expect("a list")
        .iter()
        .map(|d| d["status"].as_str().unwrap_or("?").to_owned())
        .collect()
}

fn code(a: &Answer) -> String {
    serde_json::from_str::<serde_json::Value>(&a.body)
        .ok()
        .and_then(|v| v["code"].as_str().map(str::to_owned))
        .unwrap_or_default()
}

#[test]
fn pages_of_other_sites_cannot_command_the_drones() {
    let (_server, addr) = start(&["--drones", "2"], None);
    let before = statuses(&addr);
    // fetch(url, {method: 'POST', mode: 'no-cors', body: '{"type":"takeoff"}'}) from evil.example.
    let no_cors = raw(
        &addr,
        "POST",
        "/api/v1/swarm/commands",
        &[
            ("Host", &addr),
            ("Origin", "http://evil.example"),
            ("Sec-Fetch-Site", "cross-site"),
            ("Content-Type", "text/plain;charset=UTF-8"),
        ],
        r#"{"type":"takeoff"}"#,
    );
    assert_eq!(no_cors.status, 403, "{no_cors:?}");
    assert_eq!(code(&no_cors), "forbidden_origin");
    // The same without Sec-Fetch-Site (older browsers): the Origin alone refuses it.
    let old_browser = raw(
        &addr,
        "POST",
        "/api/v1/swarm/commands",
        &[
            ("Host", &addr),
            ("Origin", "http://evil.example"),
            ("Content-Type", "text/plain"),
        ],
        r#"{"type":"takeoff"}"#,
    );
    assert_eq!(old_browser.status, 403, "{old_browser:?}");
    // A form post from a sandboxed page or a file: Origin null, to the fault injector too.
    for path in ["/api/v1/swarm/commands", "/api/v1/sim/faults"] {
        let form = raw(
            &addr,
            "POST",
            path,
            &[
                ("Host", &addr),
                ("Origin", "null"),
                ("Content-Type", "application/x-www-form-urlencoded"),
            ],
            "type=takeoff",
        );
        assert_eq!(form.status, 403, "{path}: {form:?}");
    }
    // Without a JSON content type even a script is refused (and told why).
    let plain = raw(
        &addr,
        "POST",
        "/api/v1/swarm/commands",
        &[("Host", &addr), ("Content-Type", "text/plain")],
        r#"{"type":"takeoff"}"#,
    );
    assert_eq!(plain.status, 415, "{plain:?}");
    assert_eq!(code(&plain), "unsupported_media_type");
    assert_eq!(
        statuses(&addr),
        before,
        "a refused request changed the drones"
    );
}

#[test]
fn dns_rebinding_is_refused_by_the_host_check() {
    let (_server, addr) = start(&["--drones", "1"], None);
    let port = addr.rsplit(':').next().expect("port");
    let evil = format!("evil.example:{port}");
    let get = raw(&addr, "GET", "/api/v1/drones", &[("Host", &evil)], "");
    assert_eq!(get.status, 403, "{get:?}");
    assert_eq!(code(&get), "forbidden_host");
    // The page itself too: a rebinding page cannot even load the console under its name.
    let page = raw(&addr, "GET", "/", &[("Host", &evil)], "");
    assert_eq!(page.status, 403, "{page:?}");
    // A WebSocket whose Origin and Host are both the attacker's.
    let ws = raw(
        &addr,
        "GET",
        "/api/v1/ws",
        &[
            ("Host", &evil),
            ("Origin", &format!("http://{evil}")),
            ("Upgrade", "websocket"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Version", "13"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
        ],
        "",
    );
    assert_eq!(ws.status, 403, "{ws:?}");
    // Under our own name, a WebSocket from another origin is refused as well ...
    let ws_other = raw(
        &addr,
        "GET",
        "/api/v1/ws",
        &[
            ("Host", &addr),
            ("Origin", "http://evil.example"),
            ("Upgrade", "websocket"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Version", "13"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
        ],
        "",
    );
    assert_eq!(ws_other.status, 403, "{ws_other:?}");
    // ... and the console's own page may open it.
    let ws_own = raw(
        &addr,
        "GET",
        "/api/v1/ws",
        &[
            ("Host", &addr),
            ("Origin", &format!("http://{addr}")),
            ("Upgrade", "websocket"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Version", "13"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
        ],
        "",
    );
    assert_eq!(ws_own.status, 101, "{ws_own:?}");
}

#[test]
fn the_console_origin_scripts_and_allowed_hosts_still_work() {
    let (_server, addr) = start(&["--drones", "1", "--allow-host", "drones.lab"], None);
    let own = raw(
        &addr,
        "POST",
        "/api/v1/swarm/commands",
        &[
            ("Host", &addr),
            ("Origin", &format!("http://{addr}")),
            ("Sec-Fetch-Site", "same-origin"),
            ("Content-Type", "application/json"),
        ],
        r#"{"type":"reset"}"#,
    );
    assert_eq!(own.status, 200, "{own:?}");
    let port = addr.rsplit(':').next().expect("port");
    for host in [format!("localhost:{port}"), format!("drones.lab:{port}")] {
        let a = raw(&addr, "GET", "/api/v1/health", &[("Host", &host)], "");
        assert_eq!(a.status, 200, "{host}: {a:?}");
    }
}

#[test]
fn the_authorization_header_wins_over_the_query_and_its_scheme_is_any_case() {
    let (_server, addr) = start(&["--drones", "1", "--token", "s3cret"], None);
    let header_ok_query_wrong = raw(
        &addr,
        "GET",
        "/api/v1/drones?token=wrong",
        &[("Host", &addr), ("Authorization", "Bearer s3cret")],
        "",
    );
    assert_eq!(
        header_ok_query_wrong.status, 200,
        "{header_ok_query_wrong:?}"
    );
    let lower = raw(
        &addr,
        "GET",
        "/api/v1/drones",
        &[("Host", &addr), ("Authorization", "bearer s3cret")],
        "",
    );
    assert_eq!(lower.status, 200, "{lower:?}");
    let wrong = raw(
        &addr,
        "GET",
        "/api/v1/drones",
        &[("Host", &addr), ("Authorization", "Bearer s3cre")],
        "",
    );
    assert_eq!(wrong.status, 401, "{wrong:?}");
    let query = raw(
        &addr,
        "GET",
        "/api/v1/drones?token=s3cret",
        &[("Host", &addr)],
        "",
    );
    assert_eq!(query.status, 200, "{query:?}");
}
