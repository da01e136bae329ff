//! `diagnostic_msgs`: `/diagnostics`.

use crate::std_msgs::Header;

ros_message! {
    /// `diagnostic_msgs/msg/KeyValue`.
    pub struct KeyValue = "diagnostic_msgs/msg/KeyValue" {
        /// Key.
        pub key: String,
        /// Value.
        pub value: String,
    }
}

ros_message! {
    /// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component.
    pub struct DiagnosticStatus = "diagnostic_msgs/msg/DiagnosticStatus" {
        /// `OK`, `WARN`, `ERROR` or `STALE`.
        pub level: u8 as byte,
        /// Component name.
        pub name: String,
        /// Human-readable status.
        pub message: String,
        /// Hardware identifier.
        pub hardware_id: String,
        /// Values (counters etc.).
        pub values: Vec<KeyValue>,
    }
    consts {
        /// Level: fine.
        OK: u8 = 0;
        /// Level: warning.
        WARN: u8 = 1;
        /// Level: error.
        ERROR: u8 = 2;
        /// Level: stale.
        STALE: u8 = 3;
    }
}

ros_message! {
    /// `diagnostic_msgs/msg/DiagnosticArray`.
    pub struct DiagnosticArray = "diagnostic_msgs/msg/DiagnosticArray" {
        /// Stamp.
        pub header: Header,
        /// One status per component.
        pub status: Vec<DiagnosticStatus>,
    }
}
