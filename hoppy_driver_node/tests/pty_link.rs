//! The driver against the fake microcontroller over real pseudo-terminals: handshake,
//! command round trip, the port vanishing and coming back, reconnect backoff.

#[allow(dead_code)]
mod common;

use common::rig::{params, Rig};
use hoppy_driver_node::core::{DriverCore, LinkState, ZeroReason};
use hoppy_driver_node::fake_mcu::{FakeMcu, Fault};
use hoppy_driver_node::link::DriverLink;
use hoppy_driver_node::transport::SerialConnector;
use hoppy_test_support::TempDir;
use std::time::Duration;

#[test]
fn handshake_then_commands_reach_the_motors() {
    let mut rig = Rig::new("cmd");
    rig.ready();
    let d = rig.link.core().device().copied().unwrap();
    assert_eq!(d.firmware_id_str(), "fake-mcu-1");
    rig.run_ms(300, |l, now| l.core_mut().set_command(now, [3.0, -2.0]));
    let st = rig.mcu.stats();
    assert_eq!(st.outputs, [3.0, -2.0], "{st:?}");
    assert!(st.live_ticks > 100);
    // The plant moved the way the volts push, and the driver saw it.
    let last = rig.samples.last().copied().unwrap();
    let first = rig.samples[0];
    assert!(last.position[0] > first.position[0] && last.position[1] < first.position[1]);
    let diag = rig.link.core().diagnostics(rig.now());
    assert!(
        diag.rtt_p50_us > 0.0 && rig.link.core().rtt().count() > 100,
        "{diag:?}"
    );
    assert_eq!(diag.zero_reason, ZeroReason::Active);
}

#[test]
fn port_vanishes_and_comes_back() {
    let mut rig = Rig::new("vanish");
    rig.ready();
    let before = rig.mcu.path();
    rig.run_ms(50, |l, now| l.core_mut().set_command(now, [2.0, 2.0]));
    rig.mcu.inject(Fault::Disconnect(300));
    let lost = rig.run_until(1000, |l| l.core().counters().port_losses >= 1);
    assert!(
        lost,
        "loss not detected: {:?}",
        rig.link.core().diagnostics(rig.now())
    );
    assert!(!rig.link.core().enabled(), "a lost port disables");
    let back = rig.run_until(5000, |l| l.core().link() == LinkState::Streaming);
    assert!(back, "{:?}", rig.link.core().diagnostics(rig.now()));
    // A new pty behind the same link (the kernel may reuse the pts number).
    assert_eq!(rig.mcu.stats().disconnects, 1);
    assert!(before.starts_with("/dev/pts"));
    let c = rig.link.core().counters();
    assert!(c.reconnects >= 1, "{c:?}");
    // The microcontroller zeroed its outputs while the host was gone.
    let st = rig.mcu.stats();
    assert_eq!(st.outputs, [0.0, 0.0]);
    let z = st.zero_latency_us.unwrap();
    assert!(
        z <= 150_000,
        "zeroed {z} us after the disconnect (watchdog 50 ms)"
    );
    // Re-enable and drive again.
    let now = rig.now();
    rig.link.core_mut().set_enable(now, true).unwrap();
    rig.run_ms(100, |l, now| l.core_mut().set_command(now, [1.5, 1.5]));
    assert_eq!(rig.mcu.stats().outputs, [1.5, 1.5]);
}

#[test]
fn missing_port_backs_off_then_connects_when_it_appears() {
    let dir = TempDir::new("driver_backoff");
    let link_path = dir.path().join("late_mcu");
    let p = params(&link_path.display().to_string());
    let connector = SerialConnector {
        path: p.link.port.clone(),
        baud: p.link.baud,
        read_timeout: Duration::from_millis(1),
    };
    let mut link = DriverLink::new(connector, DriverCore::new(p).unwrap());
    let clock = hoppy_driver_node::clock::MonotonicClock::new();
    let t0 = std::time::Instant::now();
    while t0.elapsed() < Duration::from_millis(800) {
        link.step(&clock);
    }
    // 50, 100, 200, 400 ms delays: about 4-5 attempts in 800 ms, not hundreds.
    let failures = link.connect_failures();
    assert!((3..=6).contains(&failures), "{failures} attempts");
    let delay = link.core().diagnostics(0).reconnect_delay_ms;
    assert!(delay >= 200, "{delay}");
    let mcu = FakeMcu::open(Some(&link_path)).unwrap();
    let t1 = std::time::Instant::now();
    while t1.elapsed() < Duration::from_secs(5) && link.core().link() != LinkState::Streaming {
        link.step(&clock);
    }
    assert_eq!(link.core().link(), LinkState::Streaming);
    drop(mcu);
    // Removing the port (the link and the pty are gone) is detected.
    let t2 = std::time::Instant::now();
    while t2.elapsed() < Duration::from_secs(2) && link.core().counters().port_losses == 0 {
        link.step(&clock);
    }
    assert_eq!(link.core().counters().port_losses, 1);
}
