//! Diagnostic values the driver publishes on `/diagnostics`.

use super::params::ms_to_ns;
use crate::protocol::DecoderStats;
use serde::Serialize;

/// State of the link to the microcontroller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LinkState {
    /// No port open (waiting for the reconnect backoff).
    Disconnected,
    /// Port open, Hello sent, waiting for DeviceInfo.
    Handshaking,
    /// Sensor frames arriving.
    Streaming,
    /// Handshake done but no sensor frame within `sensor_timeout_ms`.
    Stalled,
}

/// Why the command sent to the microcontroller is zero volts (or `Active` when it is not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ZeroReason {
    /// Not zeroed: the clamped, limit-checked command is applied.
    Active,
    /// Motors not enabled.
    Disabled,
    /// Software e-stop latched.
    EStop,
    /// A fault (microcontroller fault flag, over-current) disabled the motors.
    Fault,
    /// The link is not streaming (lost port, handshake, stall).
    Link,
    /// Encoders not calibrated.
    Uncalibrated,
    /// No valid command received yet (or the last one held a NaN).
    NoCommand,
    /// The last command is older than `command_timeout_ms`.
    Stale,
}

/// Counts of faults detected since start (events, not samples).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FaultCounters {
    /// Port opens after the first.
    pub reconnects: u64,
    /// Port lost (read/write error or vanished).
    pub port_losses: u64,
    /// Handshakes that timed out or were rejected.
    pub handshake_failures: u64,
    /// Sensor stream stalls (no frame within `sensor_timeout_ms`).
    pub sensor_stalls: u64,
    /// Microcontroller fault flag raised (rising edges).
    pub mcu_faults: u64,
    /// Host-side over-current trips.
    pub overcurrent_trips: u64,
    /// Commands that went stale (rising edges).
    pub command_timeouts: u64,
    /// Commands rejected for NaN or infinite volts.
    pub nan_commands: u64,
    /// Samples where a soft joint limit zeroed a joint's voltage.
    pub limit_clamps: u64,
    /// Microcontroller resets detected (clock went backwards).
    pub mcu_resets: u64,
    /// Microcontroller watchdog trips seen in its status (rising edges).
    pub mcu_watchdog_trips: u64,
    /// Sensor frames reporting that the microcontroller rejected a frame of ours.
    pub mcu_rx_errors: u64,
    /// Frames of a kind the microcontroller should not send.
    pub unexpected_frames: u64,
}

/// Sensor frames per second over a 1 s window of microcontroller-independent host time.
#[derive(Debug, Clone, Copy, Default)]
pub struct RateMeter {
    window_start_ns: Option<u64>,
    count: u64,
    rate_hz: f64,
}

impl RateMeter {
    /// Counts one frame received at `now_ns`.
    pub fn tick(&mut self, now_ns: u64) {
        let start = *self.window_start_ns.get_or_insert(now_ns);
        self.count += 1;
        let elapsed = now_ns.saturating_sub(start);
        if elapsed >= ms_to_ns(1000.0) {
            self.rate_hz = (self.count - 1) as f64 / (elapsed as f64 * 1e-9);
            self.window_start_ns = Some(now_ns);
            self.count = 1;
        }
    }

    /// Rate over the last full window, Hz (0 before the first one, or after a 2 s gap).
    pub fn rate_hz(&self, now_ns: u64) -> f64 {
        match self.window_start_ns {
            Some(s) if now_ns.saturating_sub(s) < ms_to_ns(2000.0) => self.rate_hz,
            _ => 0.0,
        }
    }
}

/// Round-trip times (host send -> echo received), the last 1024.
#[derive(Debug, Clone, Default)]
pub struct RttStats {
    ring: Vec<u32>,
    next: usize,
    last_us: u32,
    count: u64,
}

const RTT_RING: usize = 1024;

impl RttStats {
    /// Adds one round trip, microseconds.
    pub fn push(&mut self, rtt_us: u32) {
        if self.ring.len() < RTT_RING {
            self.ring.push(rtt_us);
        } else {
            self.ring[self.next] = rtt_us;
        }
        self.next = (self.next + 1) % RTT_RING;
        self.last_us = rtt_us;
        self.count += 1;
    }

    /// Quantile `q` in [0, 1] of the stored round trips, microseconds (0 when empty).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.ring.is_empty() {
            return 0.0;
        }
        let mut v = self.ring.clone();
        v.sort_unstable();
        let idx = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
        f64::from(v[idx.min(v.len() - 1)])
    }

    /// The latest round trip, microseconds.
    pub fn last_us(&self) -> u32 {
        self.last_us
    }

    /// Round trips measured.
    pub fn count(&self) -> u64 {
        self.count
    }
}

/// A snapshot of everything the driver reports.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnostics {
    /// Link state.
    pub link: LinkState,
    /// Firmware id from the handshake ("" before).
    pub firmware_id: String,
    /// Encoders calibrated.
    pub calibrated: bool,
    /// Motors enabled (host side).
    pub enabled: bool,
    /// Software e-stop latched.
    pub estop: bool,
    /// Why the current command is zero.
    pub zero_reason: ZeroReason,
    /// Volts last sent [hip, knee].
    pub applied_volts: [f64; 2],
    /// Sensor frame rate, Hz.
    pub frame_rate_hz: f64,
    /// Decoder counters (lost, corrupt frames...).
    pub decoder: DecoderStats,
    /// Last round trip, us.
    pub rtt_last_us: f64,
    /// Median round trip over the last 1024, us.
    pub rtt_p50_us: f64,
    /// 99th percentile round trip over the last 1024, us.
    pub rtt_p99_us: f64,
    /// Motor currents [hip, knee], A.
    pub currents_a: [f64; 2],
    /// Microcontroller status bits of the last sensor frame.
    pub mcu_status: u8,
    /// Microcontroller fault bits of the last sensor frame.
    pub mcu_faults: u8,
    /// Fault counters.
    pub counters: FaultCounters,
    /// Current reconnect delay, ms (0 while connected).
    pub reconnect_delay_ms: u64,
    /// The last error, "" if none.
    pub last_error: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_meter_measures_1khz() {
        let mut r = RateMeter::default();
        for k in 0..=2500u64 {
            r.tick(k * 1_000_000);
        }
        assert!((r.rate_hz(2_500_000_000) - 1000.0).abs() < 1e-6);
        assert_eq!(r.rate_hz(10_000_000_000), 0.0);
    }

    #[test]
    fn rtt_quantiles() {
        let mut r = RttStats::default();
        for k in 1..=100 {
            r.push(k);
        }
        assert_eq!(r.quantile_us(0.5), 51.0);
        assert_eq!(r.quantile_us(0.99), 99.0);
        assert_eq!(r.last_us(), 100);
        for _ in 0..2000 {
            r.push(7);
        }
        assert_eq!(r.quantile_us(1.0), 7.0);
        assert_eq!(r.count(), 2100);
    }
}
