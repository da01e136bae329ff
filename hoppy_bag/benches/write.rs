//! Cost of recording HOPPY's 1 kHz traffic: `cargo bench -p hoppy_bag --bench write`.
//!
//! Each 1 ms step writes /joint_states (232 B), /contact (64 B), /motor_voltage (88 B) and
//! /clock (12 B), the messages the nodes publish at 1 kHz. The bench writes 20 s of traffic as
//! fast as it can and prints, per chunk compression: the time per step (mean, p99, max: the
//! max includes chunk commits and metadata.yaml rewrites) and how many times faster than real
//! time the writer is. `HOPPY_BENCH_VERBOSE=1` also lists the steps over 500 us (commits).
//!
//! Results, 2-core shared box, release, while other builds ran (README.md "Measured"):
//!
//! ```text
//! compression  mean_us/step  p99_us  max_us  x_realtime  MB_written
//! none                 7.78     6.4   13386         113       11.69
//! zstd                 8.50     5.2   12449         107        1.75
//! lz4                 13.42    14.4   36069          68        2.11
//! ```

use std::time::Instant;

use hoppy_bag::{BagWriter, Compression, TopicInfo, WriterOptions};

const STEPS: u64 = 20_000;

fn payload(len: usize, seed: u64) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    out.extend((0..len - 4).map(|i| ((i as u64 * 31 + seed * 7) % 251) as u8));
    out
}

fn main() {
    let topics = [
        ("/joint_states", "sensor_msgs/msg/JointState", 232),
        ("/contact", "hoppy_msgs/msg/Contact", 64),
        ("/motor_voltage", "hoppy_msgs/msg/MotorVoltage", 88),
        ("/clock", "rosgraph_msgs/msg/Clock", 12),
    ];
    println!("compression  mean_us/step  p99_us  max_us  x_realtime  MB_written");
    for (name, compression) in [
        ("none", Compression::None),
        ("zstd", Compression::Zstd),
        ("lz4", Compression::Lz4),
    ] {
        let dir =
            std::env::temp_dir().join(format!("hoppy_bag_bench_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut bag = match BagWriter::create(&dir, WriterOptions::new().compression(compression)) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("cannot create {}: {e}", dir.display());
                return;
            }
        };
        for (topic, ty, _) in topics {
            if let Err(e) = bag.add_topic(TopicInfo::new(topic, ty, "")) {
                eprintln!("{e}");
                return;
            }
        }
        let payloads: Vec<Vec<Vec<u8>>> = topics
            .iter()
            .map(|(_, _, len)| (0..16).map(|s| payload(*len, s)).collect())
            .collect();
        let mut per_step = Vec::with_capacity(STEPS as usize);
        let start = Instant::now();
        for k in 0..STEPS {
            let t0 = Instant::now();
            for (i, (topic, _, _)) in topics.iter().enumerate() {
                if let Err(e) = bag.write(topic, k * 1_000_000, &payloads[i][(k % 16) as usize]) {
                    eprintln!("{e}");
                    return;
                }
            }
            per_step.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        if let Err(e) = bag.finish() {
            eprintln!("{e}");
            return;
        }
        let wall = start.elapsed().as_secs_f64();
        let slow: Vec<String> = per_step
            .iter()
            .filter(|&&u| u > 500.0)
            .map(|u| format!("{u:.0}"))
            .collect();
        if std::env::var_os("HOPPY_BENCH_VERBOSE").is_some() {
            eprintln!("{name}: steps over 500 us: {slow:?}");
        }
        per_step.sort_by(f64::total_cmp);
        let mean = per_step.iter().sum::<f64>() / per_step.len() as f64;
        let p99 = per_step[per_step.len() * 99 / 100];
        let max = per_step[per_step.len() - 1];
        let bytes: u64 = std::fs::read_dir(&dir)
            .map(|d| {
                d.filter_map(|e| e.ok()?.metadata().ok())
                    .map(|m| m.len())
                    .sum()
            })
            .unwrap_or(0);
        println!(
            "{name:<11}  {mean:>12.2}  {p99:>6.1}  {max:>6.0}  {:>10.0}  {:>10.2}",
            STEPS as f64 * 1e-3 / wall,
            bytes as f64 / 1e6
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
