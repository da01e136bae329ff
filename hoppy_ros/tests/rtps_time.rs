//! The patched RustDDS reads RTPS timestamps (INFO_TS, reception times) from the system
//! clock directly (third_party/README.md, change 19): they must still be that clock, in RTPS
//! units (seconds since 1970 and 2^-32 s fractions).

use std::time::{SystemTime, UNIX_EPOCH};

fn unix_seconds() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("the clock is after 1970")
        .as_secs_f64()
}

#[test]
fn rtps_timestamps_are_the_system_clock_in_rtps_units() {
    for _ in 0..1000 {
        let before = unix_seconds();
        let ticks = rustdds::Timestamp::now().to_ticks();
        let after = unix_seconds();
        let seconds = (ticks >> 32) as f64 + (ticks & 0xFFFF_FFFF) as f64 / 4_294_967_296.0;
        // One fraction tick is 0.23 ns; allow the truncations of both clocks' readings.
        assert!(
            seconds >= before - 1e-6 && seconds <= after + 1e-6,
            "{before} <= {seconds} <= {after}"
        );
    }
}
