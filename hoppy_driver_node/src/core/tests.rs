//! DriverCore unit tests with a mock clock (u64 ns).

use super::*;
use crate::protocol::{status, Command, DeviceInfo, Frame, Payload, Sensor};

const MS: u64 = 1_000_000;

struct Rig {
    core: DriverCore,
    now: u64,
    seq: u16,
    t_us: u32,
    counts: [i32; 2],
    faults: u8,
    status: u8,
    currents_ma: [i16; 2],
    adc: u16,
    echo: (u16, u32),
}

impl Rig {
    fn new(params: DriverParams) -> Self {
        Self {
            core: DriverCore::new(params).unwrap(),
            now: 1_000 * MS,
            seq: 0,
            t_us: 5_000_000,
            counts: [0, 0],
            faults: 0,
            status: 0,
            currents_ma: [0, 0],
            adc: 0,
            echo: (0, 0),
        }
    }

    fn device_info() -> DeviceInfo {
        DeviceInfo {
            t_us: 1,
            firmware_id: DeviceInfo::make_firmware_id("test"),
            hip_cpr_x10: 7532,
            knee_cpr_x10: 8064,
            sensor_rate_hz: 1000,
            watchdog_ms: 50,
        }
    }

    fn frame(&mut self, payload: Payload) {
        self.seq = self.seq.wrapping_add(1);
        let f = Frame {
            seq: self.seq,
            payload,
        };
        self.core.on_frame(self.now, &f);
    }

    /// Connected, handshaken, calibrated at counts 0, enabled.
    fn ready() -> Self {
        let mut r = Self::new(DriverParams::default());
        r.core.on_connected(r.now);
        let mut info = Self::device_info();
        info.t_us = r.t_us;
        r.frame(Payload::DeviceInfo(info));
        r.sensor();
        r.core.calibrate(r.now).unwrap();
        r.core.set_enable(r.now, true).unwrap();
        r.core.take_events();
        r
    }

    /// Advances 1 ms and delivers one sensor frame; returns the events.
    fn sensor(&mut self) -> Vec<CoreEvent> {
        self.now += MS;
        self.t_us = self.t_us.wrapping_add(1000);
        let s = Sensor {
            t_us: self.t_us,
            hip_counts: self.counts[0],
            knee_counts: self.counts[1],
            hip_current_ma: self.currents_ma[0],
            knee_current_ma: self.currents_ma[1],
            contact_adc: self.adc,
            status: self.status,
            faults: self.faults,
            cmd_seq: self.echo.0,
            cmd_host_time_us: self.echo.1,
        };
        self.frame(Payload::Sensor(s));
        self.core.poll(self.now);
        self.core.take_events()
    }

    fn poll_ms(&mut self, ms: u64) -> Vec<CoreEvent> {
        let mut ev = Vec::new();
        for _ in 0..ms {
            self.now += MS;
            self.core.poll(self.now);
            ev.extend(self.core.take_events());
        }
        ev
    }
}

fn commands(ev: &[CoreEvent]) -> Vec<Command> {
    ev.iter()
        .filter_map(|e| match e {
            CoreEvent::Send(Payload::Command(c)) => Some(*c),
            _ => None,
        })
        .collect()
}

fn last_command(ev: &[CoreEvent]) -> Command {
    *commands(ev).last().expect("a command was sent")
}

fn samples(ev: &[CoreEvent]) -> Vec<SensorSample> {
    ev.iter()
        .filter_map(|e| match e {
            CoreEvent::Sample(s) => Some(*s),
            _ => None,
        })
        .collect()
}

#[test]
fn handshake_retries_then_times_out() {
    let mut r = Rig::new(DriverParams::default());
    r.core.on_connected(r.now);
    let ev = r.core.take_events();
    assert!(matches!(ev[..], [CoreEvent::Send(Payload::Hello(h))] if h.watchdog_ms == 50));
    let ev = r.poll_ms(100);
    assert_eq!(ev.len(), 1, "one Hello resend after 100 ms: {ev:?}");
    let ev = r.poll_ms(1901);
    let hellos = ev
        .iter()
        .filter(|e| matches!(e, CoreEvent::Send(Payload::Hello(_))))
        .count();
    assert_eq!(hellos, 19);
    assert!(matches!(ev.last(), Some(CoreEvent::Reconnect { .. })));
    assert_eq!(r.core.counters().handshake_failures, 1);
    assert_eq!(r.core.link(), LinkState::Disconnected);
}

#[test]
fn counts_per_rev_mismatch_fails_the_handshake() {
    let mut r = Rig::new(DriverParams::default());
    r.core.on_connected(r.now);
    let mut info = Rig::device_info();
    info.knee_cpr_x10 = 8000;
    r.frame(Payload::DeviceInfo(info));
    let ev = r.core.take_events();
    assert!(
        matches!(&ev[..], [_, CoreEvent::Reconnect { reason }] if reason.contains("counts per rev"))
    );
    assert_eq!(r.core.link(), LinkState::Disconnected);
}

#[test]
fn sensor_frames_before_handshake_are_ignored() {
    let mut r = Rig::new(DriverParams::default());
    r.core.on_connected(r.now);
    r.core.take_events();
    let ev = r.sensor();
    assert!(samples(&ev).is_empty() && commands(&ev).is_empty());
}

#[test]
fn enable_requires_calibration_and_streaming() {
    let mut r = Rig::new(DriverParams::default());
    assert!(r.core.set_enable(r.now, true).is_err());
    r.core.on_connected(r.now);
    r.frame(Payload::DeviceInfo(Rig::device_info()));
    let ev = r.sensor();
    assert!(samples(&ev).is_empty(), "uncalibrated: no joint states");
    assert_eq!(r.core.zero_reason(), ZeroReason::Uncalibrated);
    assert!(matches!(
        r.core.set_enable(r.now, true),
        Err(crate::DriverError::Refused { .. })
    ));
    r.counts = [100, -200];
    r.sensor();
    assert_eq!(
        r.core.calibrate(r.now).unwrap(),
        Calibration {
            hip_zero_counts: 100,
            knee_zero_counts: -200
        }
    );
    r.core.set_enable(r.now, true).unwrap();
    assert!(
        r.core.calibrate(r.now).is_err(),
        "no calibration while enabled"
    );
    let s = samples(&r.sensor())[0];
    let p = JointParams::default();
    assert_eq!(s.position, [p.hip_pose_rad, p.knee_pose_rad]);
}

#[test]
fn startup_calibration_takes_the_first_frame() {
    let mut params = DriverParams::default();
    params.joints.calibration = CalibrationMode::AtStartup;
    let mut r = Rig::new(params);
    r.core.on_connected(r.now);
    r.frame(Payload::DeviceInfo(Rig::device_info()));
    r.counts = [40, 50];
    r.sensor();
    assert_eq!(
        r.core.calibration(),
        Some(Calibration {
            hip_zero_counts: 40,
            knee_zero_counts: 50
        })
    );
    r.counts = [40 + 753, 50];
    let s = samples(&r.sensor())[0];
    let expect = std::f64::consts::FRAC_PI_3 + std::f64::consts::TAU * 753.0 / 753.2;
    assert!((s.position[0] - expect).abs() < 1e-12);
}

#[test]
fn offsets_mode_is_calibrated_from_parameters() {
    let mut params = DriverParams::default();
    params.joints.calibration = CalibrationMode::Offsets;
    params.joints.knee_zero_counts = 806;
    let r = Rig::new(params);
    assert_eq!(
        r.core.calibration(),
        Some(Calibration {
            hip_zero_counts: 0,
            knee_zero_counts: 806
        })
    );
}

#[test]
fn command_is_clamped_and_sent_on_each_sensor_frame() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [5.0, -20.0]);
    let c = last_command(&r.sensor());
    assert_eq!((c.hip_mv, c.knee_mv, c.enabled()), (5000, -12000, true));
    assert_eq!(r.core.zero_reason(), ZeroReason::Active);
    assert_eq!(c.host_time_us, (r.now / 1000) as u32);
}

#[test]
fn nan_command_sends_zero() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [3.0, 3.0]);
    assert_eq!(last_command(&r.sensor()).hip_mv, 3000);
    r.core.set_command(r.now, [f64::NAN, 3.0]);
    let c = last_command(&r.sensor());
    assert_eq!((c.hip_mv, c.knee_mv), (0, 0));
    assert_eq!(r.core.zero_reason(), ZeroReason::NoCommand);
    assert_eq!(r.core.counters().nan_commands, 1);
    r.core.set_command(r.now, [3.0, f64::INFINITY]);
    assert_eq!(r.core.counters().nan_commands, 2);
}

#[test]
fn stale_command_sends_zero_after_the_timeout() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [4.0, 4.0]);
    let mut sent = Vec::new();
    for _ in 0..25 {
        sent.push(last_command(&r.sensor()));
    }
    // 20 ms timeout: frames 1..20 are at most 20 ms after the command.
    assert!(sent[..20].iter().all(|c| c.hip_mv == 4000), "{sent:?}");
    assert!(sent[20..].iter().all(|c| c.hip_mv == 0 && c.knee_mv == 0));
    assert_eq!(r.core.zero_reason(), ZeroReason::Stale);
    assert_eq!(r.core.counters().command_timeouts, 1);
    r.core.set_command(r.now, [1.0, 1.0]);
    assert_eq!(last_command(&r.sensor()).hip_mv, 1000);
}

#[test]
fn fault_flag_zeroes_and_requires_re_enable() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [6.0, 6.0]);
    assert_eq!(last_command(&r.sensor()).hip_mv, 6000);
    r.faults = status::FAULT_KNEE_DRIVER;
    let c = last_command(&r.sensor());
    assert_eq!((c.hip_mv, c.knee_mv, c.enabled()), (0, 0, false));
    assert!(!r.core.enabled());
    r.faults = 0;
    r.core.set_command(r.now, [6.0, 6.0]);
    let c = last_command(&r.sensor());
    assert_eq!(c.hip_mv, 0, "fault latched until re-enabled");
    assert_eq!(r.core.counters().mcu_faults, 1);
    r.core.set_enable(r.now, true).unwrap();
    assert_eq!(last_command(&r.sensor()).hip_mv, 6000);
}

#[test]
fn over_current_trips() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [6.0, 6.0]);
    r.currents_ma = [26_000, 0];
    let c = last_command(&r.sensor());
    assert_eq!(c.hip_mv, 0);
    assert_eq!(r.core.counters().overcurrent_trips, 1);
    assert_eq!(r.core.zero_reason(), ZeroReason::Fault);
}

#[test]
fn estop_latches_and_is_forwarded() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [6.0, 6.0]);
    r.core.set_estop(r.now, true);
    let ev = r.core.take_events();
    assert!(matches!(ev[..], [CoreEvent::Send(Payload::EStop(e))] if e.engage == 1));
    r.core.set_command(r.now, [6.0, 6.0]);
    assert_eq!(last_command(&r.sensor()).hip_mv, 0);
    assert!(r.core.set_enable(r.now, true).is_err());
    r.core.set_estop(r.now, false);
    assert_eq!(
        last_command(&r.sensor()).hip_mv,
        0,
        "release does not enable"
    );
    r.core.set_enable(r.now, true).unwrap();
    assert_eq!(last_command(&r.sensor()).hip_mv, 6000);
}

#[test]
fn stall_zeroes_via_idle_commands_and_recovers() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [6.0, 6.0]);
    r.sensor();
    let ev = r.poll_ms(25);
    assert_eq!(r.core.link(), LinkState::Stalled);
    assert_eq!(r.core.counters().sensor_stalls, 1);
    let cmds = commands(&ev);
    // Idle commands every 10 ms; those after the 20 ms stall detection are zero.
    assert!(!cmds.is_empty());
    assert_eq!(
        *cmds.last().unwrap(),
        Command {
            host_time_us: cmds.last().unwrap().host_time_us,
            ..Command::default()
        }
    );
    r.sensor();
    assert_eq!(r.core.link(), LinkState::Streaming);
    assert!(!r.core.enabled(), "a stall disables");
    // A stall longer than the handshake timeout asks for a reconnect.
    let ev = r.poll_ms(2100);
    assert!(ev.iter().any(|e| matches!(e, CoreEvent::Reconnect { .. })));
}

#[test]
fn lost_port_disables() {
    let mut r = Rig::ready();
    r.core.set_command(r.now, [6.0, 6.0]);
    r.core.on_disconnected(r.now, "gone");
    assert_eq!(r.core.zero_reason(), ZeroReason::Link);
    assert!(!r.core.enabled());
    assert_eq!(r.core.counters().port_losses, 1);
    r.core.on_connected(r.now);
    assert_eq!(r.core.counters().reconnects, 1);
}

#[test]
fn soft_limits_block_only_the_outward_direction() {
    let mut r = Rig::ready();
    // Hip beyond its 2.4 rad max: pose pi/3 + counts / 753.2 * 2 pi.
    r.counts = [
        ((2.5 - std::f64::consts::FRAC_PI_3) / std::f64::consts::TAU * 753.2) as i32,
        0,
    ];
    r.core.set_command(r.now, [5.0, 5.0]);
    let c = last_command(&r.sensor());
    assert_eq!((c.hip_mv, c.knee_mv), (0, 5000));
    r.core.set_command(r.now, [-5.0, 5.0]);
    assert_eq!(last_command(&r.sensor()).hip_mv, -5000);
    assert!(r.core.counters().limit_clamps >= 1);
}

#[test]
fn mcu_reset_drops_calibration() {
    let mut r = Rig::ready();
    r.sensor();
    r.t_us = 10;
    r.sensor();
    assert_eq!(r.core.counters().mcu_resets, 1);
    assert_eq!(r.core.calibration(), None);
    assert!(!r.core.enabled());
}

#[test]
fn round_trip_from_echoed_timestamps() {
    let mut r = Rig::ready();
    r.echo = (1, (r.now / 1000) as u32);
    r.sensor();
    for k in 2..10u16 {
        let sent_us = (r.now / 1000) as u32;
        r.echo = (k, sent_us);
        r.sensor(); // arrives 1 ms after `sent_us`
    }
    assert_eq!(r.core.rtt().count(), 8);
    assert_eq!(r.core.rtt().quantile_us(0.5), 1000.0);
}

#[test]
fn velocity_and_contact_in_samples() {
    let mut r = Rig::ready();
    let mut last = None;
    for k in 0..3000 {
        // 1 count per ms on the hip: 2 pi / 753.2 * 1000 rad/s.
        r.counts = [k, 0];
        r.adc = if k > 1000 { 3000 } else { 0 };
        for s in samples(&r.sensor()) {
            last = Some(s);
        }
    }
    let s = last.unwrap();
    let want = std::f64::consts::TAU / 753.2 * 1000.0;
    assert!(
        (s.velocity[0] - want).abs() < 1e-6 * want,
        "{} vs {want}",
        s.velocity[0]
    );
    assert!(s.in_contact && s.hop_index == 1);
    let p = JointParams::default();
    assert!((s.effort[0]).abs() < 1e-12 && p.torque_constant > 0.0);
}

#[test]
fn zero_within_timeout_after_every_fault_kind() {
    // For each fault, the last command sent within the timeout after it is zero volts.
    type Inject = fn(&mut Rig);
    let faults: [(&str, Inject); 6] = [
        ("fault flag", |r| r.faults = status::FAULT_HIP_OVERCURRENT),
        ("estop", |r| r.core.set_estop(r.now, true)),
        ("nan", |r| r.core.set_command(r.now, [f64::NAN, 0.0])),
        ("disable", |r| r.core.set_enable(r.now, false).unwrap()),
        ("over-current", |r| r.currents_ma = [-30_000, 0]),
        ("stale", |_| {}),
    ];
    for (name, inject) in faults {
        let mut r = Rig::ready();
        r.core.set_command(r.now, [7.0, -7.0]);
        assert_eq!(last_command(&r.sensor()).hip_mv, 7000, "{name}");
        inject(&mut r);
        let timeout_frames = DriverParams::default().safety.command_timeout_ms as usize;
        let mut zero_after = None;
        for k in 0..=timeout_frames {
            let c = last_command(&r.sensor());
            if c.hip_mv == 0 && c.knee_mv == 0 && zero_after.is_none() {
                zero_after = Some(k);
            }
        }
        assert!(
            zero_after.is_some(),
            "{name}: no zero command within the timeout"
        );
    }
}

#[test]
fn idle_heartbeat_while_streaming_rehandshakes_and_detects_the_reset() {
    let mut r = Rig::ready();
    r.sensor();
    r.frame(Payload::Heartbeat(crate::protocol::Heartbeat {
        t_us: 100,
        state: 0,
    }));
    assert_eq!(r.core.link(), LinkState::Handshaking);
    assert!(!r.core.enabled());
    let ev = r.core.take_events();
    assert!(ev
        .iter()
        .any(|e| matches!(e, CoreEvent::Send(Payload::Hello(_)))));
    let mut info = Rig::device_info();
    info.t_us = 200;
    r.frame(Payload::DeviceInfo(info));
    assert_eq!(r.core.counters().mcu_resets, 1);
    assert_eq!(r.core.calibration(), None);
    assert_eq!(r.core.link(), LinkState::Streaming);
}
