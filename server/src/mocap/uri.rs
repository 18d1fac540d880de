//! Motion-capture URIs: which source to read and how.
//!
//! ```text
//! natnet://HOST[:CMDPORT][?data_port=N&multicast=GROUP|off&local=IP&version=M.m]
//! vicon-udp://[ADDR]:PORT            vicon-udp://ADDR     vicon-udp://
//! replay:FILE[?loop=0|1&speed=F]      replay:///abs/path   (a leading `//` is dropped)
//! sim                                 sim://
//! ```
//!
//! NatNet options (all optional):
//! - `CMDPORT`: the server's command port, default 1510;
//! - `data_port`: the local UDP port frames arrive on, default 1511 (`0`: any free port, see
//!   [`MocapHandle::local_data_addr`](super::MocapHandle::local_data_addr));
//! - `multicast`: the group to join for frames, default `239.255.42.99`; `off` (or `none`,
//!   `unicast`, `0`) receives unicast frames on `data_port` instead;
//! - `local`: the local IPv4 address to bind and to join the group on, default any;
//! - `version`: the NatNet version to parse frames as (`3.0` … `4.1`), default: what the
//!   server's `NAT_SERVERINFO` says.
//!
//! Vicon: `ADDR` is the local address to bind (default `0.0.0.0`) or a multicast group to join;
//! `PORT` defaults to 51001 (`0`: any free port). Replay: `loop=1` plays the file again and
//! again; `speed` scales the pace (2 = twice as fast, default 1).

use std::fmt;
use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;
use std::str::FromStr;

use super::natnet::{self, NatNetVersion};
use super::vicon;

/// A motion-capture source, parsed from its URI.
#[derive(Debug, Clone, PartialEq)]
pub enum MocapUri {
    /// OptiTrack NatNet (`natnet://`).
    NatNet(NatNetConfig),
    /// Vicon Tracker UDP object stream (`vicon-udp://`).
    ViconUdp(ViconConfig),
    /// A recorded JSON-lines pose file (`replay:`).
    Replay(ReplayConfig),
    /// The simulator's ground truth (`sim`); started by the runtime, not by [`super::start`].
    Sim,
}

/// Settings of a NatNet source.
#[derive(Debug, Clone, PartialEq)]
pub struct NatNetConfig {
    /// The server's host name or IPv4 address.
    pub host: String,
    /// The server's command port (default 1510).
    pub command_port: u16,
    /// The local port frames arrive on (default 1511; 0: any free port).
    pub data_port: u16,
    /// The multicast group to join; `None`: unicast.
    pub multicast: Option<Ipv4Addr>,
    /// The local address to bind and join on; `None`: any.
    pub local: Option<IpAddr>,
    /// The version to parse as; `None`: from `NAT_SERVERINFO`.
    pub version: Option<NatNetVersion>,
}

/// Settings of a Vicon UDP source.
#[derive(Debug, Clone, PartialEq)]
pub struct ViconConfig {
    /// The local address to bind, or a multicast group to join.
    pub addr: IpAddr,
    /// The UDP port (default 51001; 0: any free port).
    pub port: u16,
}

/// Settings of a replay source.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// The JSON-lines file.
    pub path: PathBuf,
    /// Play the file again after its end.
    pub looping: bool,
    /// Pace factor (> 0; 1 = as recorded).
    pub speed: f64,
}

/// A URI that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad motion-capture URI {uri:?}: {reason}")]
pub struct MocapUriError {
    /// The URI as given.
    pub uri: String,
    /// What is wrong with it.
    pub reason: String,
}

fn split_query(rest: &str) -> (&str, Option<&str>) {
    match rest.split_once('?') {
        Some((a, q)) => (a, Some(q)),
        None => (rest, None),
    }
}

/// The `key=value` pairs of a query, rejecting keys not in `known` and repeated keys.
fn options<'a>(query: Option<&'a str>, known: &[&str]) -> Result<Vec<(&'a str, &'a str)>, String> {
    let mut out: Vec<(&str, &str)> = Vec::new();
    let Some(query) = query else { return Ok(out) };
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let Some((key, value)) = pair.split_once('=') else {
            return Err(format!("option {pair:?} has no value (expected key=value)"));
        };
        if !known.contains(&key) {
            return Err(format!(
                "unknown option {key:?} (known: {})",
                known.join(", ")
            ));
        }
        if out.iter().any(|(k, _)| *k == key) {
            return Err(format!("option {key:?} is given twice"));
        }
        if value.is_empty() {
            return Err(format!("option {key:?} has an empty value"));
        }
        out.push((key, value));
    }
    Ok(out)
}

fn port(text: &str, what: &str) -> Result<u16, String> {
    text.parse::<u16>()
        .map_err(|_| format!("bad {what} {text:?} (expected 0..=65535)"))
}

fn flag(text: &str, what: &str) -> Result<bool, String> {
    match text {
        "1" | "true" | "yes" | "on" => Ok(true),
        "0" | "false" | "no" | "off" => Ok(false),
        _ => Err(format!("bad {what} {text:?} (expected 0 or 1)")),
    }
}

fn parse_natnet(rest: &str) -> Result<NatNetConfig, String> {
    let (authority, query) = split_query(rest);
    let authority = authority.strip_suffix('/').unwrap_or(authority);
    if authority.contains('/') {
        return Err("a NatNet URI has no path (natnet://HOST[:CMDPORT][?options])".into());
    }
    if authority.starts_with('[') {
        return Err("IPv6 NatNet servers are not supported".into());
    }
    let (host, command_port) = match authority.rsplit_once(':') {
        Some((host, p)) => (host, port(p, "command port")?),
        None => (authority, natnet::DEFAULT_COMMAND_PORT),
    };
    if host.is_empty() {
        return Err("the NatNet server's host is missing (natnet://HOST[:CMDPORT])".into());
    }
    if command_port == 0 {
        return Err("the command port cannot be 0".into());
    }
    let mut config = NatNetConfig {
        host: host.to_string(),
        command_port,
        data_port: natnet::DEFAULT_DATA_PORT,
        multicast: Some(natnet::DEFAULT_MULTICAST_GROUP),
        local: None,
        version: None,
    };
    for (key, value) in options(query, &["data_port", "multicast", "local", "version"])? {
        match key {
            "data_port" => config.data_port = port(value, "data_port")?,
            "multicast" => {
                config.multicast = match value {
                    "off" | "none" | "unicast" | "0" | "false" => None,
                    _ => {
                        let group: Ipv4Addr = value.parse().map_err(|_| {
                            format!("bad multicast group {value:?} (an IPv4 address or off)")
                        })?;
                        if !group.is_multicast() {
                            return Err(format!(
                                "{group} is not a multicast address (224.0.0.0/4)"
                            ));
                        }
                        Some(group)
                    }
                }
            }
            "local" => {
                let ip: Ipv4Addr = value
                    .parse()
                    .map_err(|_| format!("bad local address {value:?} (an IPv4 address)"))?;
                config.local = Some(IpAddr::V4(ip));
            }
            "version" => {
                let v: NatNetVersion = value.parse()?;
                if !v.is_supported() {
                    return Err(format!("NatNet {v} is not supported (3.0 or later)"));
                }
                config.version = Some(v);
            }
            _ => {}
        }
    }
    Ok(config)
}

fn parse_vicon(rest: &str) -> Result<ViconConfig, String> {
    let (authority, query) = split_query(rest);
    options(query, &[])?;
    let authority = authority.strip_suffix('/').unwrap_or(authority);
    if authority.contains('/') {
        return Err("a Vicon URI has no path (vicon-udp://[ADDR]:PORT)".into());
    }
    let (addr, port_text) = match authority.rsplit_once(':') {
        Some((a, p)) => (a, Some(p)),
        None => (authority, None),
    };
    let addr = if addr.is_empty() {
        vicon::ANY
    } else {
        IpAddr::V4(
            addr.parse::<Ipv4Addr>()
                .map_err(|_| format!("bad local address {addr:?} (an IPv4 address)"))?,
        )
    };
    let port = match port_text {
        Some(p) => port(p, "port")?,
        None => vicon::DEFAULT_PORT,
    };
    Ok(ViconConfig { addr, port })
}

fn parse_replay(rest: &str) -> Result<ReplayConfig, String> {
    let (path, query) = match rest.rsplit_once('?') {
        Some((p, q)) => (p, Some(q)),
        None => (rest, None),
    };
    let path = path.strip_prefix("//").unwrap_or(path);
    if path.is_empty() {
        return Err("the replay file is missing (replay:FILE)".into());
    }
    let mut config = ReplayConfig {
        path: PathBuf::from(path),
        looping: false,
        speed: 1.0,
    };
    for (key, value) in options(query, &["loop", "speed"])? {
        match key {
            "loop" => config.looping = flag(value, "loop")?,
            "speed" => {
                config.speed = value
                    .parse::<f64>()
                    .ok()
                    .filter(|s| s.is_finite() && *s > 0.0)
                    .ok_or_else(|| format!("bad speed {value:?} (a number > 0)"))?;
            }
            _ => {}
        }
    }
    Ok(config)
}

impl FromStr for MocapUri {
    type Err = MocapUriError;

    fn from_str(uri: &str) -> Result<Self, Self::Err> {
        let text = uri.trim();
        let result = if let Some(rest) = text.strip_prefix("natnet://") {
            parse_natnet(rest).map(Self::NatNet)
        } else if let Some(rest) = text.strip_prefix("vicon-udp://") {
            parse_vicon(rest).map(Self::ViconUdp)
        } else if let Some(rest) = text.strip_prefix("replay:") {
            parse_replay(rest).map(Self::Replay)
        } else if text == "sim" || text == "sim://" {
            Ok(Self::Sim)
        } else if text.is_empty() {
            Err("empty URI".to_string())
        } else {
            Err("unknown scheme (expected natnet://, vicon-udp://, replay: or sim)".to_string())
        };
        result.map_err(|reason| MocapUriError {
            uri: uri.to_string(),
            reason,
        })
    }
}

impl fmt::Display for MocapUri {
    /// The URI in a form that parses back to the same value.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NatNet(c) => {
                write!(
                    f,
                    "natnet://{}:{}?data_port={}",
                    c.host, c.command_port, c.data_port
                )?;
                match c.multicast {
                    Some(g) => write!(f, "&multicast={g}")?,
                    None => f.write_str("&multicast=off")?,
                }
                if let Some(local) = c.local {
                    write!(f, "&local={local}")?;
                }
                if let Some(v) = c.version {
                    write!(f, "&version={v}")?;
                }
                Ok(())
            }
            Self::ViconUdp(c) => write!(f, "vicon-udp://{}:{}", c.addr, c.port),
            Self::Replay(c) => write!(
                f,
                "replay:{}?loop={}&speed={}",
                c.path.display(),
                u8::from(c.looping),
                c.speed
            ),
            Self::Sim => f.write_str("sim"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> MocapUri {
        s.parse().unwrap_or_else(|e| panic!("{e}"))
    }

    fn error(s: &str) -> String {
        s.parse::<MocapUri>().unwrap_err().to_string()
    }

    #[test]
    fn natnet_defaults() {
        let MocapUri::NatNet(c) = parse("natnet://192.168.1.5") else {
            panic!()
        };
        assert_eq!(c.host, "192.168.1.5");
        assert_eq!(c.command_port, 1510);
        assert_eq!(c.data_port, 1511);
        assert_eq!(c.multicast, Some(Ipv4Addr::new(239, 255, 42, 99)));
        assert_eq!(c.version, None);
    }

    #[test]
    fn natnet_options() {
        let MocapUri::NatNet(c) =
            parse("natnet://127.0.0.1:1600?data_port=0&multicast=off&version=4.1&local=127.0.0.1")
        else {
            panic!()
        };
        assert_eq!(c.command_port, 1600);
        assert_eq!(c.data_port, 0);
        assert_eq!(c.multicast, None);
        assert_eq!(c.version, Some(NatNetVersion::V4_1));
        assert_eq!(c.local, Some(IpAddr::V4(Ipv4Addr::LOCALHOST)));
        let MocapUri::NatNet(c) = parse("natnet://mocap.lab?multicast=239.1.2.3") else {
            panic!()
        };
        assert_eq!(c.host, "mocap.lab");
        assert_eq!(c.multicast, Some(Ipv4Addr::new(239, 1, 2, 3)));
    }

    #[test]
    fn bad_natnet_uris_say_why() {
        assert!(error("natnet://").contains("host is missing"));
        assert!(error("natnet://h:99999").contains("bad command port"));
        assert!(error("natnet://h?colour=red").contains("unknown option \"colour\""));
        assert!(error("natnet://h?multicast=10.0.0.1").contains("not a multicast"));
        assert!(error("natnet://h?version=2.10").contains("not supported"));
        assert!(error("natnet://h?version=four").contains("NatNet version"));
        assert!(error("natnet://h?data_port=1&data_port=2").contains("twice"));
        assert!(error("natnet://h?data_port").contains("no value"));
        assert!(error("natnet://h/path").contains("no path"));
    }

    #[test]
    fn vicon_forms() {
        assert_eq!(
            parse("vicon-udp://:51002"),
            MocapUri::ViconUdp(ViconConfig {
                addr: vicon::ANY,
                port: 51002
            })
        );
        assert_eq!(
            parse("vicon-udp://"),
            MocapUri::ViconUdp(ViconConfig {
                addr: vicon::ANY,
                port: 51001
            })
        );
        assert_eq!(
            parse("vicon-udp://127.0.0.1:0"),
            MocapUri::ViconUdp(ViconConfig {
                addr: IpAddr::V4(Ipv4Addr::LOCALHOST),
                port: 0
            })
        );
        assert!(error("vicon-udp://host.name:1").contains("bad local address"));
        assert!(error("vicon-udp://:x").contains("bad port"));
        assert!(error("vicon-udp://:1?a=b").contains("unknown option"));
    }

    #[test]
    fn replay_and_sim() {
        assert_eq!(
            parse("replay:poses.jsonl?loop=1&speed=2"),
            MocapUri::Replay(ReplayConfig {
                path: "poses.jsonl".into(),
                looping: true,
                speed: 2.0
            })
        );
        let MocapUri::Replay(c) = parse("replay:///tmp/a b.jsonl") else {
            panic!()
        };
        assert_eq!(c.path, PathBuf::from("/tmp/a b.jsonl"));
        assert!(!c.looping);
        assert!(error("replay:").contains("missing"));
        assert!(error("replay:x?speed=0").contains("bad speed"));
        assert!(error("replay:x?loop=maybe").contains("bad loop"));
        assert_eq!(parse("sim"), MocapUri::Sim);
        assert_eq!(parse("sim://"), MocapUri::Sim);
        assert!(error("vrpn://x").contains("unknown scheme"));
        assert!(error("").contains("empty"));
    }

    #[test]
    fn display_round_trips() {
        for uri in [
            "natnet://10.0.0.2?version=3.1&multicast=off&local=10.0.0.3",
            "natnet://h:1234?data_port=7",
            "vicon-udp://239.0.0.9:5",
            "replay:/x/y.jsonl?loop=1&speed=0.5",
            "sim",
        ] {
            let parsed = parse(uri);
            assert_eq!(parse(&parsed.to_string()), parsed, "{uri}");
        }
    }
}
