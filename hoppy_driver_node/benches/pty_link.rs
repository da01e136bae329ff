//! Driver <-> fake microcontroller over a real pty: sustained frame rate, round-trip latency
//! and fault detection counts. A bench binary that prints its numbers (no timed asserts).
//!
//! `cargo bench -p hoppy_driver_node --bench pty_link [-- SECONDS]`

#[allow(dead_code)]
#[path = "../tests/common/rig.rs"]
mod rig;

use hoppy_driver_node::fake_mcu::Fault;
use rig::Rig;
use std::time::Instant;

fn main() {
    let secs: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10);
    let mut r = Rig::new("bench");
    r.ready();
    r.run_ms(200, |l, now| l.core_mut().set_command(now, [2.0, -2.0]));

    // 1. Sustained rate and round trip.
    let d0 = r.link.core().diagnostics(r.now()).decoder;
    let m0 = r.mcu.stats();
    let t0 = Instant::now();
    let mut rtts = Vec::new();
    let mut last_count = r.link.core().rtt().count();
    r.run_ms(secs * 1000, |l, now| {
        l.core_mut().set_command(now, [2.0, -2.0]);
        let rtt = l.core().rtt();
        if rtt.count() != last_count {
            last_count = rtt.count();
            rtts.push(rtt.last_us());
        }
    });
    let wall = t0.elapsed().as_secs_f64();
    // One-way sensor latency: MCU tick time of a frame -> host decoded it (same process, so
    // both clocks are CLOCK_MONOTONIC).
    let boot = r.mcu.boot_instant().expect("ticking");
    let origin = r.clock.origin();
    let mut one_way: Vec<i64> = r
        .samples
        .iter()
        .filter(|s| s.host_time_ns > 0)
        .map(|s| {
            let host = origin + std::time::Duration::from_nanos(s.host_time_ns - 1_000_000_000);
            let mcu = boot + std::time::Duration::from_nanos(s.mcu_time_ns);
            if host >= mcu {
                (host - mcu).as_micros() as i64
            } else {
                -((mcu - host).as_micros() as i64)
            }
        })
        .collect();
    let n_skip = one_way.len().saturating_sub((secs * 1000) as usize);
    one_way.drain(..n_skip);
    one_way.sort_unstable();
    let qo = |p: f64| one_way[((one_way.len() - 1) as f64 * p).round() as usize];
    let d1 = r.link.core().diagnostics(r.now()).decoder;
    let m1 = r.mcu.stats();
    let got = d1.frames - d0.frames;
    let sent = m1.frames_sent - m0.frames_sent;
    rtts.sort_unstable();
    let q = |p: f64| rtts[((rtts.len() - 1) as f64 * p).round() as usize];
    println!("== sustained link over a pty, {secs} s ==");
    println!(
        "fake MCU ticks/s        {:.1}",
        (m1.ticks - m0.ticks) as f64 / wall
    );
    println!("frames received/s       {:.1}", got as f64 / wall);
    println!("received / sent         {:.5}", got as f64 / sent as f64);
    println!("lost by sequence        {}", d1.lost - d0.lost);
    println!("rejected                {}", d1.rejected() - d0.rejected());
    println!(
        "sensor stalls           {}",
        r.link.core().counters().sensor_stalls
    );
    println!(
        "sensor frame one-way (MCU tick -> decoded by the driver), n={}: p50 {} us, p90 {} us, p99 {} us, max {} us",
        one_way.len(),
        qo(0.5),
        qo(0.9),
        qo(0.99),
        qo(1.0)
    );
    println!(
        "round trip (host command -> MCU applies -> echo received), n={}: p50 {} us, p90 {} us, p99 {} us, max {} us",
        rtts.len(),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );

    // 2. Fault detection counts.
    let base = r.link.core().diagnostics(r.now());
    let n = 20;
    for _ in 0..n {
        for f in [
            Fault::Drop(3),
            Fault::Corrupt(2),
            Fault::Truncate(1),
            Fault::Garbage(40),
            Fault::CorruptRx(1),
        ] {
            r.mcu.inject(f);
            r.run_ms(15, |l, now| l.core_mut().set_command(now, [2.0, -2.0]));
        }
    }
    r.run_ms(100, |l, now| l.core_mut().set_command(now, [2.0, -2.0]));
    let st = r.mcu.stats();
    let d = r.link.core().diagnostics(r.now());
    let lost = d.decoder.lost - base.decoder.lost;
    let rej = d.decoder.rejected() - base.decoder.rejected();
    println!("== fault detection, {n} rounds ==");
    println!("| fault | injected | detected by the driver |");
    println!("|---|---|---|");
    println!("| dropped sensor frames | {} | lost (seq gaps) {} of {} expected (drop+corrupt+truncate) |", st.dropped, lost, st.dropped + st.corrupted + st.truncated);
    println!("| corrupted sensor frames | {} | rejected: cobs {} crc {} truncated {} malformed {} oversized {} = {} |", st.corrupted, d.decoder.cobs - base.decoder.cobs, d.decoder.crc - base.decoder.crc, d.decoder.truncated - base.decoder.truncated, d.decoder.malformed - base.decoder.malformed, d.decoder.oversized - base.decoder.oversized, rej);
    println!(
        "| truncated sensor frames | {} | (in the rejected total above) |",
        st.truncated
    );
    println!("| garbage bursts | {} | (in the rejected total above: {} beyond the corrupted + truncated frames) |", st.garbage_bursts, rej.saturating_sub(st.corrupted + st.truncated));
    println!(
        "| corrupted commands | {} | firmware rejected {}, driver saw the RX-error flag {} times |",
        st.corrupted_rx,
        st.firmware.rx_errors,
        d.counters.mcu_rx_errors - base.counters.mcu_rx_errors
    );
    println!(
        "| fake MCU write overflow bytes | {} | |",
        st.bytes_overflowed
    );
    println!(
        "stream still enabled after all that: {}",
        r.link.core().enabled()
    );
}
