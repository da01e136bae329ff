//! [`DriverCore`]: frames and host events in, samples, frames to send and diagnostics out.

use super::contact::{ContactDetector, ContactEvent};
use super::diagnostics::{Diagnostics, FaultCounters, LinkState, RateMeter, RttStats, ZeroReason};
use super::joints::{counts_to_rad, Calibration, ClockUnwrapper, JointVelocity};
use super::params::{ms_to_ns, CalibrationMode, DriverParams};
use crate::protocol::{status, Command, DecoderStats, DeviceInfo, EStop, Frame, Hello, Payload};
use crate::protocol::{Sensor, PROTOCOL_VERSION};
use crate::DriverError;
use serde::Serialize;
use tracing::{debug, info, warn};

/// One calibrated joint sample, ready for `/joint_states` and `/contact`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorSample {
    /// Host time at receipt, ns.
    pub host_time_ns: u64,
    /// Microcontroller time of the sample (unwrapped), ns.
    pub mcu_time_ns: u64,
    /// [hip, knee] angles, rad.
    pub position: [f64; 2],
    /// [hip, knee] filtered-derivative velocities, rad/s.
    pub velocity: [f64; 2],
    /// [hip, knee] joint torque from the measured current, kT N i, N m.
    pub effort: [f64; 2],
    /// Debounced contact.
    pub in_contact: bool,
    /// Contact transition on this sample.
    pub contact_event: ContactEvent,
    /// Touchdowns so far.
    pub hop_index: u32,
    /// Raw contact ADC value.
    pub contact_adc: u16,
}

/// Output of the core, drained by the adapter with [`DriverCore::take_events`].
#[derive(Debug, Clone, PartialEq)]
pub enum CoreEvent {
    /// Encode and write this payload to the port.
    Send(Payload),
    /// Publish this sample.
    Sample(SensorSample),
    /// Close the port and reconnect (with backoff).
    Reconnect {
        /// Why.
        reason: String,
    },
}

/// The driver's state machine. See the module docs of [`crate::core`].
#[derive(Debug, Clone)]
pub struct DriverCore {
    params: DriverParams,
    link: LinkState,
    connected_at_ns: u64,
    last_hello_ns: u64,
    device: Option<DeviceInfo>,
    calibration: Option<Calibration>,
    startup_capture_pending: bool,
    velocity: [JointVelocity; 2],
    clock: ClockUnwrapper,
    last_mcu: Option<(u32, u64)>,
    last_counts: Option<[i32; 2]>,
    contact: ContactDetector,
    command: Option<([f64; 2], u64)>,
    enabled: bool,
    estop: bool,
    faulted: bool,
    stale: bool,
    last_sensor_ns: Option<u64>,
    last_cmd_sent_ns: Option<u64>,
    last_status: u8,
    last_faults: u8,
    last_echo_seq: Option<u16>,
    currents: [f64; 2],
    applied: [f64; 2],
    zero_reason: ZeroReason,
    counters: FaultCounters,
    decoder: DecoderStats,
    rate: RateMeter,
    rtt: RttStats,
    reconnect_delay_ms: u64,
    last_error: String,
    events: Vec<CoreEvent>,
}

fn host_us(now_ns: u64) -> u32 {
    (now_ns / 1000) as u32
}

impl DriverCore {
    /// A core with validated parameters, disconnected.
    ///
    /// # Errors
    /// [`DriverError::InvalidParam`] from [`DriverParams::validate`].
    pub fn new(params: DriverParams) -> Result<Self, DriverError> {
        params.validate()?;
        let calibration = match params.joints.calibration {
            CalibrationMode::Offsets => Some(Calibration {
                hip_zero_counts: params.joints.hip_zero_counts,
                knee_zero_counts: params.joints.knee_zero_counts,
            }),
            _ => None,
        };
        let velocity = [
            params.joints.velocity_filter(),
            params.joints.velocity_filter(),
        ];
        Ok(Self {
            startup_capture_pending: params.joints.calibration == CalibrationMode::AtStartup,
            contact: ContactDetector::new(params.contact),
            params,
            link: LinkState::Disconnected,
            connected_at_ns: 0,
            last_hello_ns: 0,
            device: None,
            calibration,
            velocity,
            clock: ClockUnwrapper::default(),
            last_mcu: None,
            last_counts: None,
            command: None,
            enabled: false,
            estop: false,
            faulted: false,
            stale: false,
            last_sensor_ns: None,
            last_cmd_sent_ns: None,
            last_status: 0,
            last_faults: 0,
            last_echo_seq: None,
            currents: [0.0; 2],
            applied: [0.0; 2],
            zero_reason: ZeroReason::Link,
            counters: FaultCounters::default(),
            decoder: DecoderStats::default(),
            rate: RateMeter::default(),
            rtt: RttStats::default(),
            reconnect_delay_ms: 0,
            last_error: String::new(),
            events: Vec::new(),
        })
    }

    /// The parameters in force.
    pub fn params(&self) -> &DriverParams {
        &self.params
    }

    /// Drains the pending outputs, in order.
    pub fn take_events(&mut self) -> Vec<CoreEvent> {
        std::mem::take(&mut self.events)
    }

    /// The port was opened: start the handshake.
    pub fn on_connected(&mut self, now_ns: u64) {
        if self.connected_at_ns != 0 || self.counters.port_losses > 0 {
            self.counters.reconnects += 1;
        }
        self.link = LinkState::Handshaking;
        self.connected_at_ns = now_ns.max(1);
        self.reconnect_delay_ms = 0;
        self.send_hello(now_ns);
    }

    /// The port was lost or closed: disable and wait for [`on_connected`](Self::on_connected).
    pub fn on_disconnected(&mut self, now_ns: u64, reason: &str) {
        if self.link != LinkState::Disconnected {
            self.counters.port_losses += 1;
            warn!(reason, "link lost");
        }
        self.link = LinkState::Disconnected;
        self.disable("link lost");
        self.last_error = reason.to_string();
        self.last_sensor_ns = None;
        self.update_zero_reason(now_ns);
    }

    /// The adapter's reconnect backoff, for diagnostics.
    pub fn set_reconnect_delay_ms(&mut self, delay_ms: u64) {
        self.reconnect_delay_ms = delay_ms;
    }

    /// The decoder's counters, for diagnostics (the adapter owns the decoder).
    pub fn set_decoder_stats(&mut self, stats: DecoderStats) {
        self.decoder = stats;
    }

    /// A frame the decoder rejected (already counted in its stats); a version mismatch
    /// during the handshake fails it.
    pub fn on_decode_error(&mut self, now_ns: u64, err: &DriverError) {
        debug!(%err, "frame rejected");
        if let DriverError::Version { got, .. } = err {
            if self.link == LinkState::Handshaking {
                self.fail_handshake(
                    now_ns,
                    format!("device speaks protocol v{got}, we speak v{PROTOCOL_VERSION}"),
                );
            }
        }
    }

    /// A decoded frame received at `now_ns`.
    pub fn on_frame(&mut self, now_ns: u64, frame: &Frame) {
        match frame.payload {
            Payload::DeviceInfo(info) => self.on_device_info(now_ns, info),
            Payload::Sensor(s) => self.on_sensor(now_ns, &s),
            Payload::Heartbeat(h) => {
                // An idle heartbeat while we think it streams: the microcontroller restarted
                // (its encoder counts too). Handshake again on the same port; DeviceInfo's
                // clock then tells the reset apart.
                if h.state == 0 && matches!(self.link, LinkState::Streaming | LinkState::Stalled) {
                    warn!("microcontroller is idle again: re-handshaking");
                    self.link = LinkState::Handshaking;
                    self.connected_at_ns = now_ns.max(1);
                    self.disable("mcu idle");
                    self.send_hello(now_ns);
                }
            }
            Payload::Hello(_) | Payload::Command(_) | Payload::EStop(_) => {
                self.counters.unexpected_frames += 1;
            }
        }
    }

    /// Timers: handshake retries and timeout, sensor stall, idle zero commands. Call at
    /// least every millisecond.
    pub fn poll(&mut self, now_ns: u64) {
        let s = self.params.safety;
        let l = &self.params.link;
        match self.link {
            LinkState::Disconnected => {}
            LinkState::Handshaking => {
                if now_ns.saturating_sub(self.connected_at_ns) > ms_to_ns(l.handshake_timeout_ms) {
                    self.fail_handshake(now_ns, "no DeviceInfo (handshake timeout)".into());
                } else if now_ns.saturating_sub(self.last_hello_ns)
                    >= ms_to_ns(l.handshake_retry_ms)
                {
                    self.send_hello(now_ns);
                }
            }
            LinkState::Streaming => {
                let last = self.last_sensor_ns.unwrap_or(self.connected_at_ns);
                if now_ns.saturating_sub(last) > ms_to_ns(s.sensor_timeout_ms) {
                    self.link = LinkState::Stalled;
                    self.counters.sensor_stalls += 1;
                    self.last_error = "sensor stream stalled".into();
                    warn!("microcontroller stalled: no sensor frame");
                    self.disable("stall");
                }
            }
            LinkState::Stalled => {
                let last = self.last_sensor_ns.unwrap_or(self.connected_at_ns);
                if now_ns.saturating_sub(last) > ms_to_ns(l.handshake_timeout_ms) {
                    self.request_reconnect("stalled longer than the handshake timeout".into());
                }
            }
        }
        // Whatever the state, while no sensor frame paces the commands, keep telling the
        // microcontroller "zero volts" (its watchdog would zero them too).
        if matches!(self.link, LinkState::Streaming | LinkState::Stalled) {
            let quiet = self
                .last_cmd_sent_ns
                .is_none_or(|t| now_ns.saturating_sub(t) >= ms_to_ns(s.idle_command_period_ms));
            if quiet {
                self.send_command(now_ns);
            }
        }
        self.update_zero_reason(now_ns);
    }

    /// A new `/motor_voltage` command [hip, knee] in volts. NaN or infinite values are
    /// rejected (counted, and the stored command is dropped so zero volts go out).
    pub fn set_command(&mut self, now_ns: u64, volts: [f64; 2]) {
        if volts.iter().all(|v| v.is_finite()) {
            self.command = Some((volts, now_ns));
        } else {
            self.counters.nan_commands += 1;
            self.command = None;
            warn!(?volts, "non-finite command rejected");
        }
        self.update_zero_reason(now_ns);
    }

    /// Enables or disables the motors.
    ///
    /// # Errors
    /// [`DriverError::Refused`] when enabling while uncalibrated, e-stopped or not streaming.
    pub fn set_enable(&mut self, now_ns: u64, enable: bool) -> Result<(), DriverError> {
        if !enable {
            self.disable("requested");
            self.update_zero_reason(now_ns);
            return Ok(());
        }
        let refuse = |reason: &str| DriverError::Refused {
            reason: reason.to_string(),
        };
        if self.estop {
            return Err(refuse("e-stop latched: release it first"));
        }
        if self.calibration.is_none() {
            return Err(refuse(
                "encoders not calibrated: call calibrate at the pose",
            ));
        }
        if self.link != LinkState::Streaming {
            return Err(refuse("microcontroller not streaming"));
        }
        self.enabled = true;
        self.faulted = false;
        info!("motors enabled");
        self.update_zero_reason(now_ns);
        Ok(())
    }

    /// Engages (latched, disables) or releases the software e-stop; also tells the
    /// microcontroller. Releasing does not enable.
    pub fn set_estop(&mut self, now_ns: u64, engage: bool) {
        self.estop = engage;
        if engage {
            self.disable("e-stop");
            warn!("e-stop engaged");
        }
        if self.link != LinkState::Disconnected {
            self.events.push(CoreEvent::Send(Payload::EStop(EStop {
                engage: u8::from(engage),
            })));
        }
        self.update_zero_reason(now_ns);
    }

    /// Takes the current encoder counts as the calibration pose.
    ///
    /// # Errors
    /// [`DriverError::Refused`] while enabled or before any sensor frame.
    pub fn calibrate(&mut self, now_ns: u64) -> Result<Calibration, DriverError> {
        if self.enabled {
            return Err(DriverError::Refused {
                reason: "disable the motors before calibrating".into(),
            });
        }
        let counts = self.last_counts.ok_or_else(|| DriverError::Refused {
            reason: "no sensor frame yet".into(),
        })?;
        let cal = Calibration {
            hip_zero_counts: counts[0],
            knee_zero_counts: counts[1],
        };
        self.calibration = Some(cal);
        self.velocity.iter_mut().for_each(JointVelocity::reset);
        info!(?cal, "encoders calibrated");
        self.update_zero_reason(now_ns);
        Ok(cal)
    }

    /// The calibration in force.
    pub fn calibration(&self) -> Option<Calibration> {
        self.calibration
    }

    /// Link state.
    pub fn link(&self) -> LinkState {
        self.link
    }

    /// Whether the motors are enabled.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The handshake's DeviceInfo.
    pub fn device(&self) -> Option<&DeviceInfo> {
        self.device.as_ref()
    }

    /// Why the command is zero right now (or `Active`).
    pub fn zero_reason(&self) -> ZeroReason {
        self.zero_reason
    }

    /// Fault counters.
    pub fn counters(&self) -> &FaultCounters {
        &self.counters
    }

    /// Round-trip statistics.
    pub fn rtt(&self) -> &RttStats {
        &self.rtt
    }

    /// A diagnostics snapshot at `now_ns`.
    pub fn diagnostics(&self, now_ns: u64) -> Diagnostics {
        Diagnostics {
            link: self.link,
            firmware_id: self.device.map(|d| d.firmware_id_str()).unwrap_or_default(),
            calibrated: self.calibration.is_some(),
            enabled: self.enabled,
            estop: self.estop,
            zero_reason: self.zero_reason,
            applied_volts: self.applied,
            frame_rate_hz: self.rate.rate_hz(now_ns),
            decoder: self.decoder,
            rtt_last_us: f64::from(self.rtt.last_us()),
            rtt_p50_us: self.rtt.quantile_us(0.5),
            rtt_p99_us: self.rtt.quantile_us(0.99),
            currents_a: self.currents,
            mcu_status: self.last_status,
            mcu_faults: self.last_faults,
            counters: self.counters,
            reconnect_delay_ms: self.reconnect_delay_ms,
            last_error: self.last_error.clone(),
        }
    }

    /// The voltages (and enable bit) to send now, with the reason when zeroed. Pure apart
    /// from the soft-limit counter; does not send.
    fn safe_command(&mut self, now_ns: u64) -> ([f64; 2], bool, ZeroReason) {
        let reason = self.gate(now_ns);
        if reason != ZeroReason::Active {
            return ([0.0; 2], false, reason);
        }
        let Some((volts, _)) = self.command else {
            return ([0.0; 2], false, ZeroReason::NoCommand);
        };
        let vmax = self.params.safety.max_volts;
        let mut v = volts.map(|x| x.clamp(-vmax, vmax));
        if let (Some(cal), Some(counts)) = (self.calibration, self.last_counts) {
            let q = counts_to_rad(&self.params.joints, &cal, counts);
            let limits = [
                self.params.joints.hip_limits_rad,
                self.params.joints.knee_limits_rad,
            ];
            for j in 0..2 {
                let past_max = q[j] >= limits[j][1] && v[j] > 0.0;
                let past_min = q[j] <= limits[j][0] && v[j] < 0.0;
                if past_max || past_min {
                    v[j] = 0.0;
                    self.counters.limit_clamps += 1;
                }
            }
        }
        (v, true, ZeroReason::Active)
    }

    /// The first reason to send zero volts, or `Active`.
    fn gate(&mut self, now_ns: u64) -> ZeroReason {
        if self.estop {
            return ZeroReason::EStop;
        }
        if self.link != LinkState::Streaming {
            return ZeroReason::Link;
        }
        if self.faulted {
            return ZeroReason::Fault;
        }
        if self.calibration.is_none() {
            return ZeroReason::Uncalibrated;
        }
        if !self.enabled {
            return ZeroReason::Disabled;
        }
        let Some((_, t)) = self.command else {
            return ZeroReason::NoCommand;
        };
        let stale = now_ns.saturating_sub(t) > ms_to_ns(self.params.safety.command_timeout_ms);
        if stale && !self.stale {
            self.counters.command_timeouts += 1;
            warn!("motor command stale: zero volts");
        }
        self.stale = stale;
        if stale {
            ZeroReason::Stale
        } else {
            ZeroReason::Active
        }
    }

    fn update_zero_reason(&mut self, now_ns: u64) {
        self.zero_reason = self.gate(now_ns);
        if self.zero_reason == ZeroReason::Active && self.command.is_none() {
            self.zero_reason = ZeroReason::NoCommand;
        }
    }

    fn send_command(&mut self, now_ns: u64) {
        let (v, enable, reason) = self.safe_command(now_ns);
        self.zero_reason = reason;
        self.applied = v;
        let mv = v.map(|x| {
            (x * 1000.0)
                .round()
                .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        });
        self.events.push(CoreEvent::Send(Payload::Command(Command {
            host_time_us: host_us(now_ns),
            hip_mv: mv[0],
            knee_mv: mv[1],
            flags: if enable { Command::ENABLE } else { 0 },
        })));
        self.last_cmd_sent_ns = Some(now_ns);
    }

    fn send_hello(&mut self, now_ns: u64) {
        self.last_hello_ns = now_ns;
        self.events.push(CoreEvent::Send(Payload::Hello(Hello {
            host_time_us: host_us(now_ns),
            watchdog_ms: self.params.safety.mcu_watchdog_ms,
        })));
    }

    fn disable(&mut self, why: &str) {
        if self.enabled {
            info!(why, "motors disabled");
        }
        self.enabled = false;
    }

    fn request_reconnect(&mut self, reason: String) {
        self.last_error.clone_from(&reason);
        self.events.push(CoreEvent::Reconnect { reason });
        self.link = LinkState::Disconnected;
        self.disable("reconnect");
    }

    fn fail_handshake(&mut self, _now_ns: u64, reason: String) {
        self.counters.handshake_failures += 1;
        warn!(%reason, "handshake failed");
        self.request_reconnect(format!("handshake: {reason}"));
    }

    fn on_device_info(&mut self, now_ns: u64, info: DeviceInfo) {
        let want = self.params.joints.counts_per_rev_x10();
        if [info.hip_cpr_x10, info.knee_cpr_x10] != want {
            self.fail_handshake(
                now_ns,
                format!(
                    "device counts per rev x10 {:?}, parameters say {:?}",
                    [info.hip_cpr_x10, info.knee_cpr_x10],
                    want
                ),
            );
            return;
        }
        if let Some((last_raw, _)) = self.last_mcu {
            if info.t_us < last_raw && last_raw - info.t_us < (1 << 31) {
                self.on_mcu_reset();
            }
        }
        if self.link == LinkState::Handshaking {
            info!(firmware = %info.firmware_id_str(), watchdog_ms = info.watchdog_ms, "handshake done");
        }
        self.device = Some(info);
        self.link = LinkState::Streaming;
        self.last_sensor_ns = Some(now_ns);
        self.velocity.iter_mut().for_each(JointVelocity::reset);
        if self.estop {
            self.events
                .push(CoreEvent::Send(Payload::EStop(EStop { engage: 1 })));
        }
        self.update_zero_reason(now_ns);
    }

    fn on_mcu_reset(&mut self) {
        self.counters.mcu_resets += 1;
        warn!("microcontroller reset detected: encoder counts restarted, calibration dropped");
        self.last_error = "microcontroller reset: calibrate again".into();
        self.calibration = None;
        self.startup_capture_pending = false;
        self.disable("mcu reset");
        self.clock.reset();
        self.last_mcu = None;
        self.velocity.iter_mut().for_each(JointVelocity::reset);
    }

    fn on_sensor(&mut self, now_ns: u64, s: &Sensor) {
        match self.link {
            LinkState::Streaming => {}
            LinkState::Stalled => {
                info!("sensor stream resumed");
                self.link = LinkState::Streaming;
                self.velocity.iter_mut().for_each(JointVelocity::reset);
            }
            // Before the handshake the counts per revolution are unconfirmed: ignore.
            LinkState::Handshaking | LinkState::Disconnected => return,
        }
        if let Some((last_raw, _)) = self.last_mcu {
            if s.t_us < last_raw && last_raw - s.t_us < (1 << 31) {
                self.on_mcu_reset();
            }
        }
        let mcu_us = self.clock.unwrap(s.t_us);
        let dt_s = self
            .last_mcu
            .map_or(0.0, |(_, prev)| mcu_us.saturating_sub(prev) as f64 * 1e-6);
        self.last_mcu = Some((s.t_us, mcu_us));
        self.last_sensor_ns = Some(now_ns);
        self.rate.tick(now_ns);

        // Round trip: the first frame echoing a new command.
        if self.last_echo_seq != Some(s.cmd_seq) && s.cmd_host_time_us != 0 {
            if self.last_echo_seq.is_some() {
                self.rtt
                    .push(host_us(now_ns).wrapping_sub(s.cmd_host_time_us));
            }
            self.last_echo_seq = Some(s.cmd_seq);
        }

        // Status and faults.
        let rising = |bit: u8, old: u8, new: u8| new & bit != 0 && old & bit == 0;
        if rising(status::WATCHDOG, self.last_status, s.status)
            && self.last_status & status::ENABLED != 0
        {
            self.counters.mcu_watchdog_trips += 1;
        }
        if s.status & status::RX_ERROR != 0 {
            self.counters.mcu_rx_errors += 1;
        }
        if s.faults != 0 && self.last_faults == 0 {
            self.counters.mcu_faults += 1;
            self.last_error = format!("microcontroller fault flags {:#04x}", s.faults);
            warn!(faults = s.faults, "microcontroller fault");
        }
        if s.faults != 0 {
            self.faulted = true;
            self.disable("mcu fault");
        }
        self.last_status = s.status;
        self.last_faults = s.faults;
        self.currents = [
            f64::from(s.hip_current_ma) * 1e-3,
            f64::from(s.knee_current_ma) * 1e-3,
        ];
        let oc = self.params.safety.overcurrent_a;
        if oc > 0.0 && self.currents.iter().any(|i| i.abs() > oc) {
            if self.enabled || !self.faulted {
                self.counters.overcurrent_trips += 1;
                self.last_error = format!("over-current {:?} A", self.currents);
                warn!(currents = ?self.currents, "over-current trip");
            }
            self.faulted = true;
            self.disable("over-current");
        }

        let counts = [s.hip_counts, s.knee_counts];
        self.last_counts = Some(counts);
        if self.startup_capture_pending {
            self.startup_capture_pending = false;
            self.calibration = Some(Calibration {
                hip_zero_counts: counts[0],
                knee_zero_counts: counts[1],
            });
            info!(?counts, "calibrated at start-up pose");
        }
        let in_contact_before = self.contact.in_contact();
        let event = self.contact.update(
            s.contact_adc,
            s.status & status::CONTACT_SWITCH != 0,
            mcu_us * 1000,
        );
        debug_assert!(
            event == ContactEvent::None || in_contact_before != self.contact.in_contact()
        );
        if let Some(cal) = self.calibration {
            let j = &self.params.joints;
            let q = counts_to_rad(j, &cal, counts);
            let v = [
                self.velocity[0].update(q[0], dt_s),
                self.velocity[1].update(q[1], dt_s),
            ];
            let effort = [
                j.torque_constant * j.hip_gear_ratio * self.currents[0],
                j.torque_constant * j.knee_gear_ratio * self.currents[1],
            ];
            self.events.push(CoreEvent::Sample(SensorSample {
                host_time_ns: now_ns,
                mcu_time_ns: mcu_us * 1000,
                position: q,
                velocity: v,
                effort,
                in_contact: self.contact.in_contact(),
                contact_event: event,
                hop_index: self.contact.hop_index(),
                contact_adc: s.contact_adc,
            }));
        }
        self.send_command(now_ns);
    }
}
