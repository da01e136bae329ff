//! Offered QoS profiles as rosbag2 stores them (metadata.yaml and MCAP channel metadata).

use std::fmt::Write as _;

use crate::yaml::Node;

/// A QoS duration in seconds and nanoseconds, as rmw stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QosDuration {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds past `sec`.
    pub nsec: u64,
}

impl QosDuration {
    /// rmw's "infinite" duration (`RMW_DURATION_INFINITE`: 9223372036 s 854775807 ns), the
    /// value Jazzy writes for unset deadline, lifespan and lease duration.
    pub const INFINITE: Self = Self {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };
}

impl Default for QosDuration {
    /// [`QosDuration::INFINITE`].
    fn default() -> Self {
        Self::INFINITE
    }
}

macro_rules! qos_enum {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $int:literal, $text:literal;)* }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[non_exhaustive]
        pub enum $name {
            $($(#[$vdoc])* $variant,)*
        }
        impl $name {
            /// The name rosbag2 (metadata version 9) writes, e.g. `reliable`.
            pub fn as_str(self) -> &'static str {
                match self { $(Self::$variant => $text,)* }
            }
            /// Parses a name (any case) or the rmw integer value older bags store.
            pub fn parse(text: &str) -> Option<Self> {
                let lower = text.trim().to_ascii_lowercase();
                match lower.as_str() {
                    $($text => Some(Self::$variant),)*
                    _ => lower.parse::<i64>().ok().and_then(Self::from_int),
                }
            }
            /// Maps the rmw enum's integer value.
            pub fn from_int(value: i64) -> Option<Self> {
                match value { $($int => Some(Self::$variant),)* _ => None }
            }
        }
    };
}

qos_enum!(
    /// History policy.
    History {
        /// Use the middleware's default.
        SystemDefault = 0, "system_default";
        /// Keep the last `depth` samples.
        KeepLast = 1, "keep_last";
        /// Keep all samples.
        KeepAll = 2, "keep_all";
        /// Not known (what DDS discovery reports for a remote publisher).
        Unknown = 3, "unknown";
    }
);

qos_enum!(
    /// Reliability policy.
    Reliability {
        /// Use the middleware's default.
        SystemDefault = 0, "system_default";
        /// Reliable delivery.
        Reliable = 1, "reliable";
        /// Best effort.
        BestEffort = 2, "best_effort";
        /// Not known.
        Unknown = 3, "unknown";
        /// Match the best the peers offer.
        BestAvailable = 4, "best_available";
    }
);

qos_enum!(
    /// Durability policy.
    Durability {
        /// Use the middleware's default.
        SystemDefault = 0, "system_default";
        /// Late joiners get the last samples.
        TransientLocal = 1, "transient_local";
        /// No samples for late joiners.
        Volatile = 2, "volatile";
        /// Not known.
        Unknown = 3, "unknown";
        /// Match the best the peers offer.
        BestAvailable = 4, "best_available";
    }
);

qos_enum!(
    /// Liveliness policy.
    Liveliness {
        /// Use the middleware's default.
        SystemDefault = 0, "system_default";
        /// Asserted by the middleware.
        Automatic = 1, "automatic";
        /// Asserted per topic by the publisher.
        ManualByTopic = 3, "manual_by_topic";
        /// Not known.
        Unknown = 4, "unknown";
        /// Match the best the peers offer.
        BestAvailable = 5, "best_available";
    }
);

/// One offered QoS profile, with the fields and order rosbag2 writes.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct QosProfile {
    /// History policy. Default [`History::Unknown`] (what `ros2 bag record` stores for a
    /// discovered publisher, since DDS discovery does not carry history and depth).
    pub history: History,
    /// History depth. Default 0 (see `history`).
    pub depth: u32,
    /// Reliability. Default [`Reliability::Reliable`].
    pub reliability: Reliability,
    /// Durability. Default [`Durability::Volatile`].
    pub durability: Durability,
    /// Deadline. Default infinite.
    pub deadline: QosDuration,
    /// Lifespan. Default infinite.
    pub lifespan: QosDuration,
    /// Liveliness. Default [`Liveliness::Automatic`].
    pub liveliness: Liveliness,
    /// Liveliness lease duration. Default infinite.
    pub liveliness_lease_duration: QosDuration,
    /// Whether ROS namespace conventions are bypassed. Default false.
    pub avoid_ros_namespace_conventions: bool,
}

impl Default for QosProfile {
    fn default() -> Self {
        Self {
            history: History::Unknown,
            depth: 0,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

impl QosProfile {
    /// A reliable, volatile profile (the default).
    pub fn reliable() -> Self {
        Self::default()
    }

    /// A best-effort, volatile profile (sensor data, `/clock`).
    pub fn best_effort() -> Self {
        Self {
            reliability: Reliability::BestEffort,
            ..Self::default()
        }
    }

    /// A reliable, transient-local profile (`/tf_static`, `/robot_description`).
    pub fn transient_local() -> Self {
        Self {
            durability: Durability::TransientLocal,
            ..Self::default()
        }
    }

    /// Writes the profile as the items of a YAML block sequence, yaml-cpp style: the first
    /// line gets `- ` at column `indent`, the rest are indented by `indent + 2`.
    pub(crate) fn write_yaml_item(&self, out: &mut String, indent: usize) {
        let pad = " ".repeat(indent);
        let inner = " ".repeat(indent + 2);
        let dur = |out: &mut String, key: &str, d: QosDuration| {
            let _ = writeln!(
                out,
                "{inner}{key}:\n{inner}  sec: {}\n{inner}  nsec: {}",
                d.sec, d.nsec
            );
        };
        let _ = writeln!(out, "{pad}- history: {}", self.history.as_str());
        let _ = writeln!(out, "{inner}depth: {}", self.depth);
        let _ = writeln!(out, "{inner}reliability: {}", self.reliability.as_str());
        let _ = writeln!(out, "{inner}durability: {}", self.durability.as_str());
        dur(out, "deadline", self.deadline);
        dur(out, "lifespan", self.lifespan);
        let _ = writeln!(out, "{inner}liveliness: {}", self.liveliness.as_str());
        dur(
            out,
            "liveliness_lease_duration",
            self.liveliness_lease_duration,
        );
        let _ = writeln!(
            out,
            "{inner}avoid_ros_namespace_conventions: {}",
            self.avoid_ros_namespace_conventions
        );
    }

    /// Parses one profile from a YAML mapping, accepting names or the integer values of
    /// metadata versions before 9. Unknown or missing policies become `Unknown`/defaults.
    pub(crate) fn from_yaml(node: &Node) -> Option<Self> {
        let map = node.as_mapping()?;
        let text = |key: &str| -> Option<String> {
            map.get(key).and_then(|v| match v {
                Node::String(s) => Some(s.clone()),
                Node::Number(n) => Some(n.to_string()),
                _ => None,
            })
        };
        let dur = |key: &str| -> QosDuration {
            let get = |k: &str| map.get(key)?.as_mapping()?.get(k)?.as_u64();
            match (get("sec"), get("nsec")) {
                (Some(sec), Some(nsec)) => QosDuration { sec, nsec },
                _ => QosDuration::INFINITE,
            }
        };
        Some(Self {
            history: text("history")
                .and_then(|t| History::parse(&t))
                .unwrap_or(History::Unknown),
            depth: map
                .get("depth")
                .and_then(Node::as_u64)
                .and_then(|d| u32::try_from(d).ok())
                .unwrap_or(0),
            reliability: text("reliability")
                .and_then(|t| Reliability::parse(&t))
                .unwrap_or(Reliability::Unknown),
            durability: text("durability")
                .and_then(|t| Durability::parse(&t))
                .unwrap_or(Durability::Unknown),
            deadline: dur("deadline"),
            lifespan: dur("lifespan"),
            liveliness: text("liveliness")
                .and_then(|t| Liveliness::parse(&t))
                .unwrap_or(Liveliness::Unknown),
            liveliness_lease_duration: dur("liveliness_lease_duration"),
            avoid_ros_namespace_conventions: matches!(
                map.get("avoid_ros_namespace_conventions"),
                Some(Node::Bool(true))
            ),
        })
    }
}

/// The profiles as the YAML text rosbag2 stores in the MCAP channel metadata key
/// `offered_qos_profiles` (a serialized block sequence; `[]` when empty).
///
/// # Examples
/// ```
/// use hoppy_bag::{qos_profiles_to_yaml, qos_profiles_from_yaml, QosProfile};
/// let text = qos_profiles_to_yaml(&[QosProfile::best_effort()]);
/// assert!(text.starts_with("- history: unknown\n  depth: 0\n  reliability: best_effort\n"));
/// assert_eq!(qos_profiles_from_yaml(&text), Some(vec![QosProfile::best_effort()]));
/// ```
pub fn qos_profiles_to_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]".to_owned();
    }
    let mut out = String::new();
    for p in profiles {
        p.write_yaml_item(&mut out, 0);
    }
    // yaml-cpp's Dump does not end with a newline.
    out.truncate(out.trim_end().len());
    out
}

/// Parses the `offered_qos_profiles` text (or `None` if it is not a YAML sequence of
/// mappings). An empty string gives an empty list.
pub fn qos_profiles_from_yaml(text: &str) -> Option<Vec<QosProfile>> {
    if text.trim().is_empty() {
        return Some(Vec::new());
    }
    let value: serde_yaml::Value = serde_yaml::from_str(text).ok()?;
    match Node::from(value) {
        // A YAML document that is itself a string is not a profile list.
        Node::String(_) => None,
        node => qos_profiles_from_node(&node),
    }
}

/// Profiles from a metadata node: a sequence (version 9) or a serialized string (older).
pub(crate) fn qos_profiles_from_node(node: &Node) -> Option<Vec<QosProfile>> {
    match node {
        Node::Null => Some(Vec::new()),
        Node::String(s) => qos_profiles_from_yaml(s),
        Node::Sequence(items) => items.iter().map(QosProfile::from_yaml).collect(),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enum_names_and_integers_parse() {
        assert_eq!(History::parse("KEEP_LAST"), Some(History::KeepLast));
        assert_eq!(History::parse("1"), Some(History::KeepLast));
        assert_eq!(Liveliness::parse("3"), Some(Liveliness::ManualByTopic));
        assert_eq!(
            Reliability::parse("best_available"),
            Some(Reliability::BestAvailable)
        );
        assert_eq!(Durability::parse("bogus"), None);
    }

    #[test]
    fn old_integer_profiles_parse() {
        let text = "- history: 1\n  depth: 10\n  reliability: 2\n  durability: 1\n  deadline:\n    sec: 1\n    nsec: 5\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: true\n";
        let p = &qos_profiles_from_yaml(text).expect("parses")[0];
        assert_eq!(p.history, History::KeepLast);
        assert_eq!(p.depth, 10);
        assert_eq!(p.reliability, Reliability::BestEffort);
        assert_eq!(p.durability, Durability::TransientLocal);
        assert_eq!(p.deadline, QosDuration { sec: 1, nsec: 5 });
        assert!(p.avoid_ros_namespace_conventions);
    }

    #[test]
    fn round_trip_of_several_profiles() {
        let profiles = vec![
            QosProfile::transient_local(),
            QosProfile {
                history: History::KeepLast,
                depth: 7,
                deadline: QosDuration {
                    sec: 0,
                    nsec: 1_000_000,
                },
                ..QosProfile::best_effort()
            },
        ];
        let text = qos_profiles_to_yaml(&profiles);
        assert_eq!(qos_profiles_from_yaml(&text), Some(profiles));
        assert_eq!(qos_profiles_from_yaml("[]"), Some(vec![]));
        assert_eq!(qos_profiles_from_yaml("just text"), None);
    }
}
