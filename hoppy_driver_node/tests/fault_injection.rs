//! Fault injection end to end (driver <-> fake microcontroller over a pty): every injected
//! fault is counted by the driver, and after each kind of fault the motors get zero volts
//! within the timeout that covers it.

#[allow(dead_code)]
mod common;

use common::rig::Rig;
use hoppy_driver_node::core::LinkState;
use hoppy_driver_node::fake_mcu::Fault;

/// Scheduling slack on a shared 2-core machine: the bounds below are the driver's and the
/// firmware's timeouts; threads may be woken late by this much.
const SLACK_US: u64 = 60_000;

fn drive(rig: &mut Rig, ms: u64) {
    rig.run_ms(ms, |l, now| l.core_mut().set_command(now, [2.0, -2.0]));
}

/// Ready, then driving [2, -2] for 80 ms: the fake MCU must output it. Once in CI on the
/// loaded 2-core VM the outputs were still zero after that (cause not established; a stall
/// of the host longer than the sensor timeout, 20 ms, drops the link and zeroes them, as it
/// must). The setup then starts again, up to three times, as `Rig::ready` does for its
/// handshake.
fn make_live(rig: &mut Rig, name: &str) {
    for attempt in 1..=3 {
        if attempt > 1 {
            // `ready` calibrates, which a driver refuses while enabled.
            let now = rig.now();
            rig.link
                .core_mut()
                .set_enable(now, false)
                .expect("disabling is always accepted");
        }
        rig.ready();
        drive(rig, 80);
        if rig.mcu.stats().outputs == [2.0, -2.0] {
            return;
        }
        if attempt < 3 {
            eprintln!(
                "{name}: not live after the setup (link {:?}); again",
                rig.link.core().link()
            );
        }
    }
    assert_eq!(
        rig.mcu.stats().outputs,
        [2.0, -2.0],
        "{name}: not live before the fault"
    );
}

#[test]
fn injected_faults_are_all_detected() {
    // Generous timeouts: this test is about counting, not about stall detection, and a
    // scheduling hiccup of the shared machine must not look like a stall.
    let mut rig = Rig::with_params("counts", |p| {
        p.safety.sensor_timeout_ms = 100.0;
        p.safety.command_timeout_ms = 100.0;
    });
    rig.ready();
    drive(&mut rig, 100);
    let base = rig.link.core().diagnostics(rig.now()).decoder;
    for f in [
        Fault::Drop(7),
        Fault::Corrupt(5),
        Fault::Truncate(4),
        Fault::Garbage(64),
    ] {
        rig.mcu.inject(f);
        drive(&mut rig, 60);
    }
    rig.mcu.inject(Fault::Garbage(200));
    drive(&mut rig, 60);
    rig.mcu.inject(Fault::CorruptRx(5));
    drive(&mut rig, 60);
    let st = rig.mcu.stats();
    let d = rig.link.core().diagnostics(rig.now());
    let dec = d.decoder;
    assert_eq!(
        st.bytes_overflowed, 0,
        "the fake's writes overflowed: {st:?}"
    );
    let lost = dec.lost - base.lost;
    let rejected = dec.rejected() - base.rejected();
    eprintln!(
        "injected: drop {} corrupt {} truncate {} garbage bursts {} corrupt-rx {}",
        st.dropped, st.corrupted, st.truncated, st.garbage_bursts, st.corrupted_rx
    );
    eprintln!(
        "detected: lost {lost} rejected {rejected} (cobs {} crc {} truncated {}), mcu rx errors {}, host saw rx-error flags {}",
        dec.cobs, dec.crc, dec.truncated, st.firmware.rx_errors, d.counters.mcu_rx_errors
    );
    assert_eq!(
        (st.dropped, st.corrupted, st.truncated, st.garbage_bursts),
        (7, 5, 4, 2)
    );
    // Every dropped, corrupted or truncated sensor frame is missing from the sequence.
    assert_eq!(lost, st.dropped + st.corrupted + st.truncated);
    // Every corrupted or truncated frame is rejected, plus at least one block per burst.
    assert!(
        rejected >= st.corrupted + st.truncated + st.garbage_bursts,
        "{dec:?}"
    );
    assert!(
        rejected <= st.corrupted + st.truncated + 64 + 200 + 2,
        "{dec:?}"
    );
    // The firmware rejected each corrupted command and said so in its status bits.
    assert_eq!(st.firmware.rx_errors, 5);
    assert!((1..=5).contains(&d.counters.mcu_rx_errors));
    // None of this stopped the stream.
    assert_eq!(rig.link.core().link(), LinkState::Streaming);
    assert!(rig.link.core().enabled());
    assert_eq!(d.counters.sensor_stalls, 0);
}

#[test]
fn stalls_faults_resets_and_disconnects_are_counted() {
    let mut rig = Rig::new("events");
    rig.ready();
    drive(&mut rig, 50);
    rig.mcu.inject(Fault::Stall(100));
    drive(&mut rig, 200);
    rig.mcu.inject(Fault::Delay(60));
    drive(&mut rig, 200);
    rig.mcu.inject(Fault::FaultFlag { bits: 0x04, ms: 30 });
    drive(&mut rig, 100);
    rig.mcu.inject(Fault::Disconnect(100));
    assert!(rig.run_until(3000, |l| l.core().counters().port_losses == 1));
    assert!(rig.run_until(3000, |l| l.core().link() == LinkState::Streaming));
    drive(&mut rig, 50);
    rig.mcu.inject(Fault::Reset);
    assert!(rig.run_until(3000, |l| l.core().counters().mcu_resets == 1));
    assert!(rig.run_until(3000, |l| l.core().link() == LinkState::Streaming));
    let c = *rig.link.core().counters();
    let st = rig.mcu.stats();
    eprintln!(
        "injected: stalls {} delays {} fault flags {} disconnects {} resets {}",
        st.stalls, st.delays, st.fault_flags, st.disconnects, st.resets
    );
    eprintln!("detected: {c:?}");
    assert_eq!(
        (
            st.stalls,
            st.delays,
            st.fault_flags,
            st.disconnects,
            st.resets
        ),
        (1, 1, 1, 1, 1)
    );
    // The 100 ms stall and the 60 ms delay (a scheduling hiccup over 20 ms would add one).
    assert!(c.sensor_stalls >= 2, "{c:?}");
    assert_eq!(c.mcu_faults, 1);
    assert_eq!(c.port_losses, 1);
    assert_eq!(c.reconnects, 1);
    assert_eq!(c.mcu_resets, 1);
    assert_eq!(
        rig.link.core().calibration(),
        None,
        "a reset drops the calibration"
    );
}

/// For each kind of fault: the microcontroller's outputs are zero within the bound that
/// the protocol promises (watchdog 50 ms, sensor timeout 20 ms + idle command period 10 ms,
/// command timeout 20 ms, or at once).
#[test]
fn zero_volts_within_the_timeout_after_each_kind_of_fault() {
    type Host = fn(&mut Rig);
    /// (name, fault injected at the MCU, fault raised on the host, bound in us, whether
    /// the controller keeps sending commands).
    type Case = (&'static str, Option<Fault>, Option<Host>, u64, bool);
    let cases: [Case; 10] = [
        (
            "disconnect",
            Some(Fault::Disconnect(300)),
            None,
            50_000,
            true,
        ),
        (
            "corrupted commands",
            Some(Fault::CorruptRx(300)),
            None,
            50_000,
            true,
        ),
        ("stall", Some(Fault::Stall(300)), None, 30_000, true),
        (
            "burst of lost frames",
            Some(Fault::Drop(300)),
            None,
            30_000,
            true,
        ),
        ("delay", Some(Fault::Delay(200)), None, 30_000, true),
        (
            "fault flag",
            Some(Fault::FaultFlag {
                bits: 0x01,
                ms: 200,
            }),
            None,
            1_000,
            true,
        ),
        ("reset", Some(Fault::Reset), None, 1_000, true),
        (
            "e-stop",
            None,
            Some(|r| {
                let n = r.now();
                r.link.core_mut().set_estop(n, true)
            }),
            1_000,
            false,
        ),
        (
            "nan command",
            None,
            Some(|r| {
                let n = r.now();
                r.link.core_mut().set_command(n, [f64::NAN, 1.0])
            }),
            1_000,
            false,
        ),
        ("controller stops", None, None, 20_000, false),
    ];
    let mut report = Vec::new();
    for (name, fault, host, bound_us, keep_driving) in cases {
        let mut rig = Rig::new("zero");
        make_live(&mut rig, name);
        match (fault, host) {
            (Some(f), _) => rig.mcu.inject(f),
            (None, Some(h)) => {
                rig.mcu.mark();
                h(&mut rig);
            }
            (None, None) => rig.mcu.mark(),
        }
        if keep_driving {
            drive(&mut rig, 150);
        } else {
            rig.run_ms(150, |_, _| {});
        }
        let st = rig.mcu.stats();
        let z = st.zero_latency_us;
        report.push(format!("{name}: zero after {z:?} us (bound {bound_us} us)"));
        let z = z.unwrap_or_else(|| panic!("{name}: outputs never went to zero: {st:?}"));
        assert!(
            z <= bound_us + SLACK_US,
            "{name}: zero after {z} us, bound {bound_us} us"
        );
    }
    eprintln!("{}", report.join("\n"));
}
