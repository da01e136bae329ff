//! `builtin_interfaces`: time stamps.

use std::time::{Duration as StdDuration, SystemTime, UNIX_EPOCH};

const NANOS_PER_SEC: i64 = 1_000_000_000;

ros_message! {
    /// `builtin_interfaces/msg/Time`: a point in ROS time (wall clock since the Unix epoch, or
    /// simulated time).
    pub struct Time = "builtin_interfaces/msg/Time" {
        /// Seconds; valid over all `i32` values.
        pub sec: i32,
        /// Nanoseconds in `[0, 1e9)` added to `sec`.
        pub nanosec: u32,
    }
}

ros_message! {
    /// `builtin_interfaces/msg/Duration`: a signed span of time.
    pub struct Duration = "builtin_interfaces/msg/Duration" {
        /// Seconds.
        pub sec: i32,
        /// Nanoseconds in `[0, 1e9)` added to `sec`.
        pub nanosec: u32,
    }
}

impl Time {
    /// The zero time (also what ROS uses for "not set").
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };

    /// From nanoseconds since the epoch; saturates outside the `i32` seconds range.
    ///
    /// ```
    /// use hoppy_msgs::builtin_interfaces::Time;
    /// let t = Time::from_nanos(-1_700_000_000);
    /// assert_eq!((t.sec, t.nanosec), (-2, 300_000_000));
    /// assert_eq!(t.to_nanos(), -1_700_000_000);
    /// ```
    pub fn from_nanos(nanos: i64) -> Time {
        let sec = nanos.div_euclid(NANOS_PER_SEC);
        let nanosec = nanos.rem_euclid(NANOS_PER_SEC) as u32;
        if sec > i64::from(i32::MAX) {
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            }
        } else if sec < i64::from(i32::MIN) {
            Time {
                sec: i32::MIN,
                nanosec: 0,
            }
        } else {
            Time {
                sec: sec as i32,
                nanosec,
            }
        }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
    }

    /// Seconds since the epoch as `f64`.
    pub fn to_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The wall clock time of `t`.
    pub fn from_system_time(t: SystemTime) -> Time {
        match t.duration_since(UNIX_EPOCH) {
            Ok(d) => Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)),
            Err(e) => Time::from_nanos(-i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX)),
        }
    }

    /// Whether the nanosecond part is in range (`< 1e9`), as ROS requires.
    pub fn is_valid(&self) -> bool {
        i64::from(self.nanosec) < NANOS_PER_SEC
    }
}

impl Duration {
    /// From nanoseconds; saturates outside the `i32` seconds range.
    pub fn from_nanos(nanos: i64) -> Duration {
        let t = Time::from_nanos(nanos);
        Duration {
            sec: t.sec,
            nanosec: t.nanosec,
        }
    }

    /// Nanoseconds.
    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
    }
}

impl From<StdDuration> for Duration {
    fn from(d: StdDuration) -> Duration {
        Duration::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
    }
}
