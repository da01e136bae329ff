//! QoS profiles as named constants matching rclcpp, and the profile of each HOPPY topic.
//!
//! | constant | reliability | durability | history | rclcpp equivalent |
//! |---|---|---|---|---|
//! | [`SENSOR_DATA`] | best effort | volatile | keep last 5 | `SensorDataQoS` |
//! | [`DEFAULT`] | reliable | volatile | keep last 10 | `QoS(10)` / `SystemDefaultsQoS` |
//! | [`SENSOR_STREAM`] | reliable | volatile | keep last 5 | writer for sensor topics: matches best-effort *and* reliable readers |
//! | [`RECORDER_STREAM`] | reliable | volatile | keep last 1000 | a recorder's reader of the sensor topics |
//! | [`LATCHED`] | reliable | transient local | keep last 1 | `QoS(1).transient_local()` (`/robot_description`, `/tf_static`) |
//! | [`CLOCK`] | best effort | volatile | keep last 1 | `ClockQoS` |
//! | [`TF`] | reliable | volatile | keep last 100 | `tf2_ros::DynamicBroadcasterQoS` |
//! | [`TF_STATIC`] | reliable | transient local | keep last 1 | `tf2_ros::StaticBroadcasterQoS` |
//! | [`ROSOUT`] | reliable | transient local | keep last 1000, lifespan 10 s | `rcl_qos_profile_rosout_default` (Jazzy) |
//! | [`PARAMETER_EVENTS`] | reliable | volatile | keep last 1000 | `rmw_qos_profile_parameter_events` |
//! | [`SERVICES`] | reliable | volatile | keep last 10 | `rmw_qos_profile_services_default` |
//!
//! A best-effort reader matches a reliable writer, never the reverse; a transient-local
//! reader does not match a volatile writer. Reliable writers here never block a control
//! loop: when the send window is full, `publish` fails at once ([`WhenFull::Fail`]) and the
//! wrapper counts the drop.

use std::time::Duration;

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

const fn profile(reliable: bool, transient_local: bool, depth: usize) -> QosProfile {
    let base = QosProfile::subscription_default();
    let base = if reliable {
        base.reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
    } else {
        base.reliability(Reliability::BestEffort)
    };
    let base = if transient_local {
        base.durability(Durability::TransientLocal)
    } else {
        base.durability(Durability::Volatile)
    };
    base.history(History::KeepLast { depth })
}

/// rclcpp `SensorDataQoS`: best effort, volatile, keep last 5.
pub const SENSOR_DATA: QosProfile = profile(false, false, 5);
/// rclcpp default: reliable, volatile, keep last 10.
pub const DEFAULT: QosProfile = profile(true, false, 10);
/// Writer profile for sensor topics (`/joint_states`, `/contact`, `/motor_voltage`):
/// reliable, so that reliable *and* best-effort readers match; keep last 5.
pub const SENSOR_STREAM: QosProfile = profile(true, false, 5);
/// Reader profile of a recorder of the 1 kHz sensor topics: reliable, volatile, keep last
/// 1000. A reader keeps only its depth between takes, and a lockstep loop publishes at several
/// kHz: with 5, a recorder thread held up for a few milliseconds (a chunk commit, the
/// scheduler) lost samples. Depth is not part of QoS matching, so it matches what
/// [`SENSOR_STREAM`] matches.
pub const RECORDER_STREAM: QosProfile = profile(true, false, 1000);
/// Latched: reliable, transient local, keep last 1 (`/robot_description`).
pub const LATCHED: QosProfile = profile(true, true, 1);
/// `/hop_summary`: reliable, transient local, keep last 1000 (as `/rosout`): a reader that
/// joins late (a monitor matched after the first hops of a fast lockstep run, a plot opened
/// mid-run) still gets the run's hops. Volatile readers match it and get the live ones.
pub const HOP_SUMMARY: QosProfile = profile(true, true, 1000);
/// rclcpp `ClockQoS`: best effort, volatile, keep last 1.
pub const CLOCK: QosProfile = profile(false, false, 1);
/// tf2 dynamic broadcaster: reliable, volatile, keep last 100.
pub const TF: QosProfile = profile(true, false, 100);
/// tf2 static broadcaster: reliable, transient local, keep last 1.
pub const TF_STATIC: QosProfile = profile(true, true, 1);
/// `/rosout` in Jazzy: reliable, transient local, keep last 1000, lifespan 10 s.
pub const ROSOUT: QosProfile = profile(true, true, 1000).lifespan(Some(Duration::from_secs(10)));
/// `/parameter_events`: reliable, volatile, keep last 1000.
pub const PARAMETER_EVENTS: QosProfile = profile(true, false, 1000);
/// Services: reliable, volatile, keep last 10.
pub const SERVICES: QosProfile = profile(true, false, 10);

/// The QoS our nodes use on each HOPPY topic, for writers and for readers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicQos {
    /// Topic name.
    pub topic: &'static str,
    /// ROS type.
    pub type_name: &'static str,
    /// Writer profile.
    pub writer: QosProfile,
    /// Reader profile.
    pub reader: QosProfile,
}

/// The per-topic table (also in the README).
pub fn topic_table() -> Vec<TopicQos> {
    let t = |topic, type_name, writer, reader| TopicQos {
        topic,
        type_name,
        writer,
        reader,
    };
    vec![
        t(
            "/joint_states",
            "sensor_msgs/msg/JointState",
            SENSOR_STREAM,
            SENSOR_DATA,
        ),
        t(
            "/contact",
            "hoppy_msgs/msg/Contact",
            SENSOR_STREAM,
            SENSOR_DATA,
        ),
        t(
            "/motor_voltage",
            "hoppy_msgs/msg/MotorVoltage",
            SENSOR_STREAM,
            SENSOR_DATA,
        ),
        t("/clock", "rosgraph_msgs/msg/Clock", CLOCK, CLOCK),
        t(
            "/robot_description",
            "std_msgs/msg/String",
            LATCHED,
            LATCHED,
        ),
        t("/tf", "tf2_msgs/msg/TFMessage", TF, TF),
        t("/tf_static", "tf2_msgs/msg/TFMessage", TF_STATIC, TF_STATIC),
        t(
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            DEFAULT,
            DEFAULT,
        ),
        t(
            "/hop_summary",
            "hoppy_msgs/msg/HopSummary",
            HOP_SUMMARY,
            HOP_SUMMARY,
        ),
        t("/cmd_speed", "std_msgs/msg/Float64", DEFAULT, DEFAULT),
        t("/rosout", "rcl_interfaces/msg/Log", ROSOUT, ROSOUT),
        t(
            "/parameter_events",
            "rcl_interfaces/msg/ParameterEvent",
            PARAMETER_EVENTS,
            PARAMETER_EVENTS,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth(q: &QosProfile) -> usize {
        match q.history {
            History::KeepLast { depth } => depth,
            History::KeepAll => usize::MAX,
        }
    }

    #[test]
    fn profiles_match_rclcpp() {
        assert_eq!(SENSOR_DATA.reliability, Reliability::BestEffort);
        assert_eq!(depth(&SENSOR_DATA), 5);
        assert!(matches!(DEFAULT.reliability, Reliability::Reliable { .. }));
        assert_eq!(depth(&DEFAULT), 10);
        assert_eq!(LATCHED.durability, Durability::TransientLocal);
        assert_eq!(depth(&ROSOUT), 1000);
        assert_eq!(ROSOUT.lifespan, Some(Duration::from_secs(10)));
        assert_eq!(depth(&TF), 100);
    }

    /// Every writer/reader pair in the table must match (DDS request/offered rules).
    #[test]
    fn table_pairs_are_compatible() {
        for row in topic_table() {
            let w_rel = matches!(row.writer.reliability, Reliability::Reliable { .. });
            let r_rel = matches!(row.reader.reliability, Reliability::Reliable { .. });
            assert!(
                w_rel || !r_rel,
                "{}: reliable reader, best-effort writer",
                row.topic
            );
            let w_tl = row.writer.durability == Durability::TransientLocal;
            let r_tl = row.reader.durability == Durability::TransientLocal;
            assert!(
                w_tl || !r_tl,
                "{}: transient-local reader, volatile writer",
                row.topic
            );
        }
        // Sensor topics are readable by best-effort readers.
        for t in ["/joint_states", "/contact"] {
            let row = topic_table().into_iter().find(|r| r.topic == t).unwrap();
            assert_eq!(row.reader.reliability, Reliability::BestEffort);
        }
    }
}
