//! The ROS 2 Jazzy environment: `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`,
//! `ROS_STATIC_PEERS` and the deprecated `ROS_LOCALHOST_ONLY`. ros2-client reads none of them;
//! [`RosEnv::from_env`] does, and [`RosEnv::participant_builder`] applies them to RustDDS.
//!
//! | variable | values | effect here |
//! |---|---|---|
//! | `ROS_DOMAIN_ID` | 0..=232 (default 0) | DDS domain (ports) |
//! | `ROS_AUTOMATIC_DISCOVERY_RANGE` | `SUBNET` (default), `LOCALHOST`, `OFF`, `SYSTEM_DEFAULT` | `LOCALHOST`: no multicast at all (`with_multicast_networks([])`), discovery by unicast to this host's SPDP ports, to the static peers, and from whoever contacts the participant, every interface advertised, as Jazzy's rmw does; `OFF`: no interface and no localhost discovery, so the participant finds nobody; `SUBNET`/`SYSTEM_DEFAULT`: every interface, multicast |
//! | `ROS_STATIC_PEERS` | `host;host;…` | the participant also announces itself (SPDP) by unicast to each host's well-known SPDP ports (participant ids 0-11 of the domain; RustDDS patch 15), with `SUBNET` and `LOCALHOST`; not with `OFF` (as Jazzy). Names are resolved at start-up; IPv6 peers are skipped |
//! | `ROS_LOCALHOST_ONLY` | `1` | deprecated alias for `LOCALHOST` when the range is unset |
//!
//! ```
//! use hoppy_ros::env::{DiscoveryRange, RosEnv};
//! let env = RosEnv::from_lookup(|k| match k {
//!     "ROS_DOMAIN_ID" => Some("7".into()),
//!     "ROS_AUTOMATIC_DISCOVERY_RANGE" => Some("localhost".into()),
//!     _ => None,
//! })?;
//! assert_eq!((env.domain_id, env.range), (7, DiscoveryRange::Localhost));
//! # Ok::<(), hoppy_ros::RosError>(())
//! ```

use std::net::{IpAddr, ToSocketAddrs};

use crate::{Result, RosError};

/// The highest domain id that maps to valid UDP ports with the default port mapping
/// (rmw limits Linux to 101 for up to 120 participants; ROS documents 0..=232 as the range).
pub const MAX_DOMAIN_ID: u16 = 232;

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every interface (the default).
    Subnet,
    /// Loopback only.
    Localhost,
    /// No automatic discovery.
    Off,
}

/// The ROS environment of a process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosEnv {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u16,
    /// Discovery range.
    pub range: DiscoveryRange,
    /// `ROS_STATIC_PEERS`, as given.
    pub static_peers: Vec<String>,
}

fn bad(name: &str, value: &str, reason: impl Into<String>) -> RosError {
    RosError::BadEnvironment {
        name: name.to_string(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl RosEnv {
    /// Reads the process environment.
    pub fn from_env() -> Result<RosEnv> {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads variables through `lookup` (for tests). Empty values count as unset.
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> Result<RosEnv> {
        let get = |k: &str| {
            lookup(k)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => {
                let id: u16 = v
                    .parse()
                    .map_err(|_| bad("ROS_DOMAIN_ID", &v, "not an integer"))?;
                if id > MAX_DOMAIN_ID {
                    return Err(bad(
                        "ROS_DOMAIN_ID",
                        &v,
                        format!("must be in 0..={MAX_DOMAIN_ID}"),
                    ));
                }
                id
            }
        };
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            Some(v) => match v.to_ascii_uppercase().as_str() {
                "SUBNET" | "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "OFF" => DiscoveryRange::Off,
                _ => {
                    return Err(bad(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        &v,
                        "expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT",
                    ))
                }
            },
            None => match get("ROS_LOCALHOST_ONLY").as_deref() {
                Some("1") => DiscoveryRange::Localhost,
                Some("0") | None => DiscoveryRange::Subnet,
                Some(other) => return Err(bad("ROS_LOCALHOST_ONLY", other, "expected 0 or 1")),
            },
        };
        let static_peers: Vec<String> = get("ROS_STATIC_PEERS")
            .map(|v| {
                v.split(';')
                    .map(str::trim)
                    .filter(|p| !p.is_empty())
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default();
        for peer in &static_peers {
            let host_ok = peer.parse::<IpAddr>().is_ok()
                || peer
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-');
            if !host_ok {
                return Err(bad(
                    "ROS_STATIC_PEERS",
                    peer,
                    "not an IP address or host name",
                ));
            }
        }
        Ok(RosEnv {
            domain_id,
            range,
            static_peers,
        })
    }

    /// The interface addresses the participant may use and advertise: `None` for all.
    pub fn only_networks(&self) -> Option<Vec<IpAddr>> {
        match self.range {
            DiscoveryRange::Subnet | DiscoveryRange::Localhost => None,
            DiscoveryRange::Off => Some(Vec::new()),
        }
    }

    /// The interfaces used for multicast, if not those of [`Self::only_networks`]: under
    /// `LOCALHOST` none, as Jazzy's rmw disables multicast there; discovery is then by
    /// unicast only: to this host's SPDP ports, to the static peers, and from whoever
    /// contacts the participant (a remote node that names this host as a static peer).
    pub fn multicast_networks(&self) -> Option<Vec<IpAddr>> {
        match self.range {
            DiscoveryRange::Localhost => Some(Vec::new()),
            DiscoveryRange::Subnet | DiscoveryRange::Off => None,
        }
    }

    /// The static peers' IPv4 addresses, host names resolved now; none under `OFF` (Jazzy:
    /// `OFF` discovers nobody, static peers included). A name without an IPv4 address, or
    /// an IPv6 peer, is logged and skipped: the participant's sockets are IPv4.
    pub fn static_peer_addrs(&self) -> Vec<IpAddr> {
        if self.range == DiscoveryRange::Off {
            return Vec::new();
        }
        let mut addrs = Vec::new();
        for peer in &self.static_peers {
            let found: Vec<IpAddr> = match (peer.as_str(), 0u16).to_socket_addrs() {
                Ok(it) => it.map(|a| a.ip()).filter(IpAddr::is_ipv4).collect(),
                Err(e) => {
                    tracing::warn!(peer, error = %e, "ROS_STATIC_PEERS: cannot resolve, skipped");
                    continue;
                }
            };
            if found.is_empty() {
                tracing::warn!(peer, "ROS_STATIC_PEERS: no IPv4 address, skipped");
            }
            for ip in found {
                if !addrs.contains(&ip) {
                    addrs.push(ip);
                }
            }
        }
        addrs
    }

    /// Whether RustDDS's same-host discovery (SPDP to the localhost ports) stays on.
    pub fn same_host_discovery(&self) -> bool {
        self.range != DiscoveryRange::Off
    }

    /// A RustDDS participant builder configured for this environment.
    pub fn participant_builder(&self) -> rustdds::DomainParticipantBuilder {
        let mut b = rustdds::DomainParticipantBuilder::new(self.domain_id)
            .same_host_loopback(self.same_host_discovery())
            .static_peers(self.static_peer_addrs());
        if let Some(nets) = self.only_networks() {
            b = b.with_only_networks(nets);
        }
        if let Some(nets) = self.multicast_networks() {
            b = b.with_multicast_networks(nets);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Result<RosEnv> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        RosEnv::from_lookup(move |k| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn defaults() {
        let e = env(&[]).unwrap();
        assert_eq!((e.domain_id, e.range), (0, DiscoveryRange::Subnet));
        assert_eq!(e.only_networks(), None);
        assert!(e.static_peers.is_empty());
    }

    #[test]
    fn domain_id_is_validated() {
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        assert!(env(&[("ROS_DOMAIN_ID", "233")]).is_err());
        assert!(env(&[("ROS_DOMAIN_ID", "-1")]).is_err());
        assert!(env(&[("ROS_DOMAIN_ID", "seven")]).is_err());
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
    }

    #[test]
    fn ranges_and_the_deprecated_alias() {
        let r = |p: &[(&str, &str)]| env(p).map(|e| e.range);
        assert_eq!(
            r(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap(),
            DiscoveryRange::Off
        );
        assert_eq!(
            r(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap(),
            DiscoveryRange::Localhost
        );
        // The range wins over the alias, as in Jazzy.
        assert_eq!(
            r(&[
                ("ROS_LOCALHOST_ONLY", "1"),
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            ])
            .unwrap(),
            DiscoveryRange::Subnet
        );
        assert!(r(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).is_err());
        assert!(r(&[("ROS_LOCALHOST_ONLY", "yes")]).is_err());
        let off = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap();
        assert_eq!(off.only_networks(), Some(vec![]));
        assert!(!off.same_host_discovery());
        let lo = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]).unwrap();
        assert_eq!(lo.only_networks(), None);
        assert_eq!(lo.multicast_networks(), Some(vec![]));
        assert!(lo.same_host_discovery());
    }

    #[test]
    fn static_peers() {
        let e = env(&[("ROS_STATIC_PEERS", "192.168.0.1; host-b;;::1")]).unwrap();
        assert_eq!(e.static_peers, ["192.168.0.1", "host-b", "::1"]);
        assert!(env(&[("ROS_STATIC_PEERS", "bad peer!")]).is_err());
    }

    #[test]
    fn static_peers_resolve_to_ipv4_and_not_under_off() {
        let ip = |s: &str| s.parse::<IpAddr>().unwrap();
        let e = env(&[("ROS_STATIC_PEERS", "10.0.0.7;localhost;::1;10.0.0.7")]).unwrap();
        // IPv6 skipped, duplicates once, names resolved (localhost from /etc/hosts).
        assert_eq!(e.static_peer_addrs(), [ip("10.0.0.7"), ip("127.0.0.1")]);
        let off = env(&[
            ("ROS_STATIC_PEERS", "10.0.0.7"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF"),
        ])
        .unwrap();
        assert!(off.static_peer_addrs().is_empty());
        // LOCALHOST: every interface, no multicast (as Jazzy's rmw).
        let local = env(&[
            ("ROS_STATIC_PEERS", "127.0.0.1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ])
        .unwrap();
        assert_eq!(local.only_networks(), None);
        assert_eq!(local.multicast_networks(), Some(vec![]));
        assert_eq!(local.static_peer_addrs(), [ip("127.0.0.1")]);
    }
}
