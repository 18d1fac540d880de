//! Which HTTP requests may reach the API at all: the checks that keep a web page of another
//! site (CSRF, DNS rebinding) from commanding the drones through the operator's browser.
//!
//! - **Host.** The `Host` header must name this server: a loopback name or address, the address
//!   it is bound to (any IP address when bound to all interfaces), or a host configured with
//!   `--allow-host`. A DNS-rebinding page reaches us under its own name, so it is refused here,
//!   before any handler.
//! - **Origin.** A browser's `Origin` must be this server's own (an allowed host, on the bound
//!   port) or one configured with `--allow-origin`; `Origin: null` (sandboxed pages, form posts
//!   from files) never is. Origin is checked against that list, never against `Host`, which
//!   a rebinding page controls. Requests without `Origin` (scripts, curl) pass.
//! - **State changes** (every method but GET, HEAD and OPTIONS) also need
//!   `Content-Type: application/json`, which a page of another site cannot send without a
//!   CORS preflight (that we never grant), and must not say `Sec-Fetch-Site: cross-site`.
//!
//! Pure functions of the request's headers; `api.rs` applies them as a middleware.

use std::net::{IpAddr, SocketAddr};

use swarmdeck_protocol::console::{ApiError, ErrorCode};

/// What the checks accept besides loopback.
#[derive(Debug, Clone)]
pub struct RequestPolicy {
    /// The address the server is bound to.
    pub bound: SocketAddr,
    /// Extra host names (`--allow-host`), lower case, without port.
    pub allowed_hosts: Vec<String>,
    /// Extra origins (`--allow-origin`), exactly as browsers send them (`http://host:port`).
    pub allowed_origins: Vec<String>,
}

/// The host name of a `Host` header or an origin's authority (`name`, `name:port`,
/// `[v6]:port`), lower case, without brackets or port; and the port if one is given.
pub fn split_authority(authority: &str) -> Option<(String, Option<u16>)> {
    let authority = authority.trim();
    if authority.is_empty() {
        return None;
    }
    if let Some(rest) = authority.strip_prefix('[') {
        let (host, after) = rest.split_once(']')?;
        let port = match after.strip_prefix(':') {
            Some(p) => Some(p.parse().ok()?),
            None if after.is_empty() => None,
            None => return None,
        };
        return Some((host.to_ascii_lowercase(), port));
    }
    match authority.rsplit_once(':') {
        Some((host, port)) if !host.contains(':') => {
            Some((host.to_ascii_lowercase(), Some(port.parse().ok()?)))
        }
        // A bare IPv6 address without brackets is not a valid authority.
        Some(_) => None,
        None => Some((authority.to_ascii_lowercase(), None)),
    }
}

impl RequestPolicy {
    /// `true` if `host` (a host name without port) names this server.
    pub fn host_allowed(&self, host: &str) -> bool {
        if host == "localhost" || self.allowed_hosts.iter().any(|h| h == host) {
            return true;
        }
        match host.parse::<IpAddr>() {
            Ok(ip) => ip.is_loopback() || ip == self.bound.ip() || self.bound.ip().is_unspecified(),
            Err(_) => false,
        }
    }

    /// Checks the `Host` header (`None`: absent).
    pub fn check_host(&self, host_header: Option<&str>) -> Result<(), ApiError> {
        let Some(value) = host_header else {
            return Err(ApiError::new(
                ErrorCode::ForbiddenHost,
                "a request without a Host header: refused",
            ));
        };
        match split_authority(value) {
            Some((host, _)) if self.host_allowed(&host) => Ok(()),
            _ => Err(ApiError::new(
                ErrorCode::ForbiddenHost,
                format!(
                    "Host {value:?} is not this server's name (loopback, {}, or a name given \
                     with --allow-host): refused",
                    self.bound.ip()
                ),
            )),
        }
    }

    /// `true` if a browser page of `origin` may talk to this server.
    pub fn origin_allowed(&self, origin: &str) -> bool {
        if self.allowed_origins.iter().any(|o| o == origin) {
            return true;
        }
        let (scheme, authority) = match origin.split_once("://") {
            Some((s @ ("http" | "https"), a)) => (s, a),
            _ => return false,
        };
        let Some((host, port)) = split_authority(authority) else {
            return false;
        };
        let port = port.unwrap_or(if scheme == "https" { 443 } else { 80 });
        self.host_allowed(&host) && port == self.bound.port()
    }

    /// Checks `Origin` (`None`: not sent, as by scripts).
    pub fn check_origin(&self, origin: Option<&str>) -> Result<(), ApiError> {
        match origin {
            None => Ok(()),
            Some(o) if self.origin_allowed(o) => Ok(()),
            Some(o) => Err(ApiError::new(
                ErrorCode::ForbiddenOrigin,
                format!(
                    "a page of origin {o:?} may not use this server (allow it with \
                     --allow-origin): refused"
                ),
            )),
        }
    }

    /// Checks a state-changing request: its origin, `Sec-Fetch-Site` and content type.
    pub fn check_state_change(
        &self,
        origin: Option<&str>,
        sec_fetch_site: Option<&str>,
        content_type: Option<&str>,
    ) -> Result<(), ApiError> {
        if sec_fetch_site.is_some_and(|s| s.trim().eq_ignore_ascii_case("cross-site")) {
            return Err(ApiError::new(
                ErrorCode::ForbiddenOrigin,
                "a request from a page of another site (Sec-Fetch-Site: cross-site): refused",
            ));
        }
        self.check_origin(origin)?;
        let json = content_type.is_some_and(|t| {
            t.split(';')
                .next()
                .is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"))
        });
        if !json {
            return Err(ApiError::new(
                ErrorCode::UnsupportedMediaType,
                format!(
                    "this request changes state and needs Content-Type: application/json \
                     (got {content_type:?})"
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(bound: &str) -> RequestPolicy {
        RequestPolicy {
            bound: bound.parse().unwrap(),
            allowed_hosts: vec!["drones.lab".into()],
            allowed_origins: vec!["http://localhost:5173".into()],
        }
    }

    #[test]
    fn authorities_split_into_host_and_port() {
        assert_eq!(
            split_authority("LocalHost:8080"),
            Some(("localhost".into(), Some(8080)))
        );
        assert_eq!(split_authority("[::1]:80"), Some(("::1".into(), Some(80))));
        assert_eq!(split_authority("[::1]"), Some(("::1".into(), None)));
        assert_eq!(split_authority("example"), Some(("example".into(), None)));
        assert_eq!(split_authority("a:b"), None);
        assert_eq!(split_authority("::1"), None);
        assert_eq!(split_authority(""), None);
        assert_eq!(split_authority("[::1]x"), None);
    }

    #[test]
    fn hosts_are_loopback_the_bound_address_or_configured() {
        let p = policy("127.0.0.1:8080");
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "[::1]:8080",
            "drones.lab",
            "127.0.0.2",
        ] {
            assert!(p.check_host(Some(ok)).is_ok(), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "evil.example",
            "10.0.0.5:8080",
            "",
            "a:b",
        ] {
            let e = p.check_host(Some(bad)).unwrap_err();
            assert_eq!(e.code, ErrorCode::ForbiddenHost, "{bad}");
        }
        assert!(p.check_host(None).is_err());
        // Bound to every interface: any address reaches it, names still need --allow-host.
        let all = policy("0.0.0.0:8080");
        assert!(all.check_host(Some("10.0.0.5:8080")).is_ok());
        assert!(all.check_host(Some("evil.example:8080")).is_err());
        let one = policy("192.168.1.4:8080");
        assert!(one.check_host(Some("192.168.1.4:8080")).is_ok());
        assert!(one.check_host(Some("192.168.1.5:8080")).is_err());
    }

    #[test]
    fn origins_are_this_server_on_its_port_or_configured_never_null() {
        let p = policy("127.0.0.1:8080");
        for ok in [
            "http://127.0.0.1:8080",
            "http://localhost:8080",
            "https://drones.lab:8080",
            "http://localhost:5173",
        ] {
            assert!(p.check_origin(Some(ok)).is_ok(), "{ok}");
        }
        for bad in [
            "null",
            "http://evil.example:8080",
            "http://localhost:3000",
            "http://localhost",
            "file://",
            "ftp://localhost:8080",
        ] {
            let e = p.check_origin(Some(bad)).unwrap_err();
            assert_eq!(e.code, ErrorCode::ForbiddenOrigin, "{bad}");
        }
        assert!(p.check_origin(None).is_ok());
    }

    #[test]
    fn state_changes_need_json_and_no_cross_site_fetch() {
        let p = policy("127.0.0.1:8080");
        let json = Some("application/json");
        assert!(p.check_state_change(None, None, json).is_ok());
        assert!(
            p.check_state_change(
                None,
                Some("same-origin"),
                Some("Application/JSON; charset=utf-8")
            )
            .is_ok()
        );
        for ct in [
            None,
            Some("text/plain"),
            Some("application/x-www-form-urlencoded"),
        ] {
            let e = p.check_state_change(None, None, ct).unwrap_err();
            assert_eq!(e.code, ErrorCode::UnsupportedMediaType, "{ct:?}");
        }
        let e = p
            .check_state_change(None, Some("cross-site"), json)
            .unwrap_err();
        assert_eq!(e.code, ErrorCode::ForbiddenOrigin);
        let e = p.check_state_change(Some("null"), None, json).unwrap_err();
        assert_eq!(e.code, ErrorCode::ForbiddenOrigin);
    }
}
