//! Codec throughput: encode and decode 1000 sensor frames (criterion).
//!
//! `cargo bench -p hoppy_driver_node --bench decode`
//! Results (2-core KVM, Xeon 2.1 GHz, shared; see README): logged in the README.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use hoppy_driver_node::protocol::{encode_frame, Decoder, Frame, Payload, Sensor};

fn frames() -> Vec<Frame> {
    (0..1000u16)
        .map(|k| Frame {
            seq: k,
            payload: Payload::Sensor(Sensor {
                t_us: u32::from(k) * 1000,
                hip_counts: i32::from(k) * 3 - 500,
                knee_counts: -i32::from(k),
                hip_current_ma: 1200,
                knee_current_ma: -800,
                contact_adc: 2000 + k % 50,
                status: 0x02,
                faults: 0,
                cmd_seq: k.wrapping_sub(1),
                cmd_host_time_us: (u32::from(k) * 1000).wrapping_sub(300),
            }),
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let fs = frames();
    let mut wire = Vec::new();
    for f in &fs {
        encode_frame(f, &mut wire);
    }
    let mut g = c.benchmark_group("codec");
    g.throughput(Throughput::Elements(fs.len() as u64));
    g.bench_function("encode_1000_sensor_frames", |b| {
        let mut out = Vec::with_capacity(wire.len());
        b.iter(|| {
            out.clear();
            for f in &fs {
                encode_frame(black_box(f), &mut out);
            }
            out.len()
        })
    });
    g.bench_function("decode_1000_sensor_frames", |b| {
        b.iter(|| {
            let mut d = Decoder::new();
            d.push(black_box(&wire));
            let mut n = 0;
            while let Some(Ok(_)) = d.next_frame() {
                n += 1;
            }
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
