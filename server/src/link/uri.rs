//! Link URIs: which link to open and how (as documented publicly: the cflib link URI format).
//!
//! Grammar (one URI per link; options after `?`, separated by `&`):
//!
//! ```text
//! radio://<dongle>/<channel>/<rate>[/<address>][?safelink=0|1&timeout=<ms>&broadcast=0|1]
//! radiobroadcast://<dongle>/<channel>/<rate>
//! udp://<host>:<port>
//!
//! dongle  = decimal index (0 = first Crazyradio found) | serial number (not all digits)
//! channel = 0..=125
//! rate    = 250K | 1M | 2M            (case-insensitive)
//! address = 1..=10 hex digits, left-padded with zeros to 5 bytes; default E7E7E7E7E7
//! ```
//!
//! `radio://0/80/2M/FFE7E7E7E7?broadcast=1` is the same link as `radiobroadcast://0/80/2M`:
//! no acknowledgements, no safelink, address `FF E7 E7 E7 E7`.

use std::fmt;
use std::net::SocketAddr;
use std::str::FromStr;

use super::{LinkError, RadioAddress};

/// The radio data rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataRate {
    /// 250 kbit/s (Crazyradio PA only).
    Kbps250,
    /// 1 Mbit/s.
    Mbps1,
    /// 2 Mbit/s (the Crazyflie default).
    Mbps2,
}

impl DataRate {
    /// The `wValue` of the Crazyradio's SET_DATA_RATE request.
    pub fn wire_value(self) -> u16 {
        match self {
            Self::Kbps250 => 0,
            Self::Mbps1 => 1,
            Self::Mbps2 => 2,
        }
    }

    fn parse(text: &str) -> Option<Self> {
        match text.to_ascii_uppercase().as_str() {
            "250K" => Some(Self::Kbps250),
            "1M" => Some(Self::Mbps1),
            "2M" => Some(Self::Mbps2),
            _ => None,
        }
    }
}

impl fmt::Display for DataRate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Kbps250 => "250K",
            Self::Mbps1 => "1M",
            Self::Mbps2 => "2M",
        })
    }
}

/// Which Crazyradio a URI names.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Dongle {
    /// The n-th Crazyradio found, from 0.
    Index(usize),
    /// The Crazyradio with this USB serial number.
    Serial(String),
}

impl fmt::Display for Dongle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Index(n) => write!(f, "{n}"),
            Self::Serial(s) => f.write_str(s),
        }
    }
}

/// A parsed `radio://` or `radiobroadcast://` URI.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RadioUri {
    /// Which dongle.
    pub dongle: Dongle,
    /// RF channel, 0..=125 (2400 + channel MHz).
    pub channel: u8,
    /// Data rate.
    pub rate: DataRate,
    /// The default drone address of this link (unicast) or the broadcast address.
    pub address: RadioAddress,
    /// Safelink (duplicate-free delivery) for unicast packets. Always false for broadcast.
    pub safelink: bool,
    /// Broadcast only: no acknowledgements, packets go to every drone on the channel.
    pub broadcast: bool,
    /// A drone that acknowledges nothing for this long is reported as lost [ms].
    pub timeout_ms: u32,
}

/// A parsed link URI.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkUri {
    /// A Crazyradio over USB.
    Radio(RadioUri),
    /// CRTP over UDP, one packet per datagram (cflib's UDP driver).
    Udp(SocketAddr),
}

/// The default drone address, `E7E7E7E7E7`.
pub const DEFAULT_ADDRESS: RadioAddress = RadioAddress([0xE7; 5]);
/// Default of the `timeout` option [ms] (crazyflie-link's default).
pub const DEFAULT_TIMEOUT_MS: u32 = 1000;
/// Highest channel of the Crazyradio PA.
pub const MAX_CHANNEL: u8 = 125;

fn bad(uri: &str, reason: impl Into<String>) -> LinkError {
    LinkError::BadUri {
        uri: uri.to_owned(),
        reason: reason.into(),
    }
}

fn parse_bool(uri: &str, key: &str, value: &str) -> Result<bool, LinkError> {
    match value {
        "1" => Ok(true),
        "0" => Ok(false),
        _ => Err(bad(
            uri,
            format!("option {key} must be 0 or 1, not {value:?}"),
        )),
    }
}

impl FromStr for LinkUri {
    type Err = LinkError;

    fn from_str(uri: &str) -> Result<Self, LinkError> {
        let (scheme, rest) = uri
            .split_once("://")
            .ok_or_else(|| bad(uri, "expected SCHEME://…"))?;
        match scheme {
            "radio" => parse_radio(uri, rest, false).map(Self::Radio),
            "radiobroadcast" => parse_radio(uri, rest, true).map(Self::Radio),
            "udp" => {
                let addr = rest
                    .parse::<SocketAddr>()
                    .map_err(|_| bad(uri, "expected udp://HOST:PORT with a numeric IP address"))?;
                Ok(Self::Udp(addr))
            }
            other => Err(bad(
                uri,
                format!("unknown scheme {other:?} (radio, radiobroadcast or udp)"),
            )),
        }
    }
}

fn parse_radio(uri: &str, rest: &str, broadcast_scheme: bool) -> Result<RadioUri, LinkError> {
    let (path, query) = match rest.split_once('?') {
        Some((path, query)) => (path, Some(query)),
        None => (rest, None),
    };
    let parts: Vec<&str> = path.split('/').collect();
    let (dongle, channel, rate, address) = match parts.as_slice() {
        [d, c, r] => (*d, *c, *r, None),
        [d, c, r, a] if !broadcast_scheme => (*d, *c, *r, Some(*a)),
        _ if broadcast_scheme => {
            return Err(bad(uri, "expected radiobroadcast://DONGLE/CHANNEL/RATE"));
        }
        _ => return Err(bad(uri, "expected radio://DONGLE/CHANNEL/RATE[/ADDRESS]")),
    };
    let dongle = if dongle.is_empty() {
        return Err(bad(uri, "empty dongle"));
    } else if dongle.bytes().all(|b| b.is_ascii_digit()) {
        Dongle::Index(
            dongle
                .parse()
                .map_err(|_| bad(uri, "dongle index too large"))?,
        )
    } else {
        Dongle::Serial(dongle.to_owned())
    };
    let channel: u8 = channel
        .parse()
        .ok()
        .filter(|&c| c <= MAX_CHANNEL)
        .ok_or_else(|| {
            bad(
                uri,
                format!("channel must be 0..={MAX_CHANNEL}, not {channel:?}"),
            )
        })?;
    let rate = DataRate::parse(rate)
        .ok_or_else(|| bad(uri, format!("rate must be 250K, 1M or 2M, not {rate:?}")))?;
    let address = match address {
        None if broadcast_scheme => RadioAddress::BROADCAST,
        None => DEFAULT_ADDRESS,
        Some(hex) => RadioAddress::from_hex(hex).ok_or_else(|| {
            bad(
                uri,
                format!("address must be 1 to 10 hex digits, not {hex:?}"),
            )
        })?,
    };
    let mut out = RadioUri {
        dongle,
        channel,
        rate,
        address,
        safelink: false,
        broadcast: broadcast_scheme,
        timeout_ms: DEFAULT_TIMEOUT_MS,
    };
    let mut safelink = None;
    for option in query.into_iter().flat_map(|q| q.split('&')) {
        let (key, value) = option
            .split_once('=')
            .ok_or_else(|| bad(uri, format!("option {option:?} is not KEY=VALUE")))?;
        match key {
            "safelink" => safelink = Some(parse_bool(uri, key, value)?),
            "broadcast" => out.broadcast = parse_bool(uri, key, value)?,
            "timeout" => {
                out.timeout_ms = value
                    .parse()
                    .ok()
                    .filter(|&t| t > 0)
                    .ok_or_else(|| bad(uri, "timeout must be a positive number of ms"))?;
            }
            other => {
                return Err(bad(
                    uri,
                    format!("unknown option {other:?} (safelink, timeout, broadcast)"),
                ));
            }
        }
    }
    if out.broadcast && safelink == Some(true) {
        return Err(bad(
            uri,
            "safelink needs acknowledgements: not with broadcast",
        ));
    }
    out.safelink = !out.broadcast && safelink.unwrap_or(true);
    Ok(out)
}

impl fmt::Display for LinkUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Udp(addr) => write!(f, "udp://{addr}"),
            Self::Radio(r) if r.broadcast && r.address == RadioAddress::BROADCAST => {
                write!(f, "radiobroadcast://{}/{}/{}", r.dongle, r.channel, r.rate)
            }
            Self::Radio(r) => {
                write!(
                    f,
                    "radio://{}/{}/{}/{}",
                    r.dongle, r.channel, r.rate, r.address
                )?;
                let mut sep = '?';
                let mut opt = |f: &mut fmt::Formatter<'_>, text: String| {
                    let r = write!(f, "{sep}{text}");
                    sep = '&';
                    r
                };
                if r.broadcast {
                    opt(f, "broadcast=1".into())?;
                } else if !r.safelink {
                    opt(f, "safelink=0".into())?;
                }
                if r.timeout_ms != DEFAULT_TIMEOUT_MS {
                    opt(f, format!("timeout={}", r.timeout_ms))?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn radio(uri: &str) -> RadioUri {
        match uri.parse::<LinkUri>() {
            Ok(LinkUri::Radio(r)) => r,
            other => panic!("{uri}: {other:?}"),
        }
    }

    #[test]
    fn full_radio_uri_parses() {
        let r = radio("radio://0/80/2M/E7E7E7E7E7");
        assert_eq!(r.dongle, Dongle::Index(0));
        assert_eq!(r.channel, 80);
        assert_eq!(r.rate, DataRate::Mbps2);
        assert_eq!(r.address, RadioAddress([0xE7; 5]));
        assert!(r.safelink);
        assert!(!r.broadcast);
        assert_eq!(r.timeout_ms, 1000);
    }

    #[test]
    fn address_defaults_and_is_left_padded() {
        assert_eq!(radio("radio://0/80/2M").address, DEFAULT_ADDRESS);
        assert_eq!(
            radio("radio://1/0/250k/1").address,
            RadioAddress([0, 0, 0, 0, 1])
        );
        assert_eq!(
            radio("radio://0/125/1M/e7e7e7e701").address,
            RadioAddress([0xE7, 0xE7, 0xE7, 0xE7, 0x01])
        );
    }

    #[test]
    fn options_parse() {
        let r = radio("radio://0/80/2M/E7E7E7E7E7?safelink=0&timeout=250");
        assert!(!r.safelink);
        assert_eq!(r.timeout_ms, 250);
        let b = radio("radio://0/80/2M/FFE7E7E7E7?broadcast=1");
        assert!(b.broadcast && !b.safelink);
        assert_eq!(b, radio("radiobroadcast://0/80/2M"));
    }

    #[test]
    fn broadcast_scheme_uses_the_broadcast_address() {
        let r = radio("radiobroadcast://0/80/2M");
        assert_eq!(r.address, RadioAddress([0xFF, 0xE7, 0xE7, 0xE7, 0xE7]));
        assert!(r.broadcast && !r.safelink);
    }

    #[test]
    fn dongle_serial_is_accepted() {
        assert_eq!(
            radio("radio://ABC123/80/2M").dongle,
            Dongle::Serial("ABC123".into())
        );
    }

    #[test]
    fn udp_uri_parses() {
        assert_eq!(
            "udp://127.0.0.1:19850".parse::<LinkUri>().ok(),
            Some(LinkUri::Udp("127.0.0.1:19850".parse().unwrap()))
        );
    }

    #[test]
    fn bad_uris_are_rejected_with_a_reason() {
        for uri in [
            "",
            "radio:/0/80/2M",
            "usb://0",
            "radio://0/80",
            "radio://0/126/2M",
            "radio://0/-1/2M",
            "radio://0/80/3M",
            "radio://0/80/2M/E7E7E7E7E7E7",
            "radio://0/80/2M/XYZ",
            "radio://0/80/2M/",
            "radio:///80/2M",
            "radio://0/80/2M/E7E7E7E7E7/extra",
            "radio://0/80/2M?safelink=2",
            "radio://0/80/2M?safelink",
            "radio://0/80/2M?timeout=0",
            "radio://0/80/2M?rate_limit=100",
            "radio://0/80/2M/FFE7E7E7E7?broadcast=1&safelink=1",
            "radiobroadcast://0/80/2M/E7E7E7E7E7",
            "udp://localhost",
            "udp://127.0.0.1",
            "udp://127.0.0.1:99999",
        ] {
            match uri.parse::<LinkUri>() {
                Err(LinkError::BadUri { uri: u, reason }) => {
                    assert_eq!(u, uri);
                    assert!(!reason.is_empty());
                }
                other => panic!("{uri:?} gave {other:?}"),
            }
        }
    }

    #[test]
    fn display_round_trips() {
        for uri in [
            "radio://0/80/2M/E7E7E7E7E7",
            "radio://2/10/1M/00000000AB?safelink=0&timeout=50",
            "radiobroadcast://0/80/2M",
            "radio://0/80/2M/E7E7E7E7E7?broadcast=1",
            "udp://127.0.0.1:19850",
        ] {
            let parsed: LinkUri = uri.parse().unwrap();
            assert_eq!(parsed.to_string(), uri);
            assert_eq!(parsed.to_string().parse::<LinkUri>().unwrap(), parsed);
        }
    }
}
