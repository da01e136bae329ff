//! Our own messages, package `hoppy_msgs` (`msg/*.msg`).

use crate::builtin_interfaces::Time;
use crate::std_msgs::Header;

ros_message! {
    /// `hoppy_msgs/msg/Contact`: foot contact state, on `/contact`.
    pub struct Contact = "hoppy_msgs/msg/Contact" {
        /// Stamp of the sample; frame `toe`.
        pub header: Header,
        /// True while the toe is on the ground.
        pub in_contact: bool,
        /// Normal ground reaction force (N); NaN when unknown.
        pub normal_force: f64,
        /// `EVENT_*`: a transition on this sample, or none.
        pub event: u8,
        /// Current hop index (incremented at touchdown, 0 before the first).
        pub hop_index: u32,
        /// `SOURCE_*`: where the contact state comes from.
        pub source: u8,
    }
    consts {
        /// No transition on this sample.
        EVENT_NONE: u8 = 0;
        /// First sample in contact.
        EVENT_TOUCHDOWN: u8 = 1;
        /// First sample out of contact.
        EVENT_LIFTOFF: u8 = 2;
        /// Source not known.
        SOURCE_UNKNOWN: u8 = 0;
        /// Simulator ground truth.
        SOURCE_SIMULATED: u8 = 1;
        /// The foot switch of the real robot.
        SOURCE_FOOT_SWITCH: u8 = 2;
        /// Estimated (e.g. from motor currents).
        SOURCE_ESTIMATED: u8 = 3;
    }
}

ros_message! {
    /// `hoppy_msgs/msg/MotorVoltage`: motor voltage command, on `/motor_voltage`.
    pub struct MotorVoltage = "hoppy_msgs/msg/MotorVoltage" {
        /// Stamp of the joint-state sample the command was computed from.
        pub header: Header,
        /// Joint names (`hip_joint`, `knee_joint`).
        pub name: Vec<String>,
        /// Terminal voltage per joint (V).
        pub volts: Vec<f64>,
    }
}

ros_message! {
    /// `hoppy_msgs/msg/HopSummary`: one completed hop, on `/hop_summary`.
    pub struct HopSummary = "hoppy_msgs/msg/HopSummary" {
        /// Stamp: the liftoff that closed the stance phase.
        pub header: Header,
        /// Hop index (1 for the first touchdown).
        pub hop_index: u32,
        /// Touchdown time.
        pub touchdown_stamp: Time,
        /// Liftoff time.
        pub liftoff_stamp: Time,
        /// Stance duration (s).
        pub stance_duration: f64,
        /// Flight duration before this touchdown (s); NaN for the first hop.
        pub flight_duration: f64,
        /// Hip apex height of the preceding flight (m).
        pub apex_height: f64,
        /// Forward hip speed at touchdown (m/s).
        pub touchdown_speed: f64,
        /// Forward hip speed at liftoff (m/s).
        pub liftoff_speed: f64,
        /// Mean forward speed over the hop cycle (m/s); NaN for the first hop and for a hop
        /// completed in the same simulator step as the one before it.
        pub mean_speed: f64,
        /// Peak normal force in stance (N); NaN when unknown.
        pub peak_normal_force: f64,
        /// Electrical energy of both motors over the cycle (J); NaN when unknown.
        pub electrical_energy: f64,
    }
}

impl Contact {
    /// Whether `event` is one of the defined `EVENT_*` values.
    pub fn event_is_known(&self) -> bool {
        self.event <= Self::EVENT_LIFTOFF
    }
}
