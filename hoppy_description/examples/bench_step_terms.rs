//! `HoppyModel::step_terms` timed exactly like `benches/pinocchio/bench.cpp` times Pinocchio
//! (median wall-clock and median thread-CPU ns/call over 301 batches of 2000 calls), for the side-by-side comparison run by
//! `benches/pinocchio/run.sh`. The criterion bench `benches/step_terms.rs` is the main one.
//!
//! usage: bench_step_terms [q1 q2 q3 q4 dq1 dq2 dq3 dq4 pfx pfy pfz]

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use hoppy_description::{HoppyModel, Q};
use nalgebra::Vector3;

/// Time consumed by this thread alone (excludes time descheduled on a loaded machine), ns.
fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a Linux constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

/// (median wall ns/call, median thread-CPU ns/call) over `batches` batches of `per_batch`
/// calls.
fn time_ns(mut f: impl FnMut(), batches: usize, per_batch: usize) -> (f64, f64) {
    let mut wall = Vec::with_capacity(batches);
    let mut cpu = Vec::with_capacity(batches);
    for _ in 0..batches {
        let c0 = thread_cpu_ns();
        let t0 = Instant::now();
        for _ in 0..per_batch {
            f();
        }
        wall.push(t0.elapsed().as_nanos() as f64 / per_batch as f64);
        cpu.push((thread_cpu_ns() - c0) / per_batch as f64);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut wall), median(&mut cpu))
}

const BATCHES: usize = 301;
const PER_BATCH: usize = 2000;

fn main() -> ExitCode {
    let args: Vec<f64> = match std::env::args().skip(1).map(|a| a.parse::<f64>()).collect() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("bench_step_terms: {e}");
            return ExitCode::FAILURE;
        }
    };
    let args = if args.is_empty() {
        // first state of tests/data/original_model_states.json
        vec![
            0.6775473400341059,
            0.1625452250432301,
            0.6106187833140417,
            -1.9902236974849152,
            1.309460196965679,
            2.190022693670043,
            -0.9920601539101996,
            -1.6103900804665918,
            0.4427015199938702,
            0.288621572926457,
            0.0,
        ]
    } else {
        args
    };
    if args.len() != 11 {
        eprintln!("usage: bench_step_terms [q(4) dq(4) pf(3)]");
        return ExitCode::FAILURE;
    }
    let model = match HoppyModel::packaged() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("bench_step_terms: {e}");
            return ExitCode::FAILURE;
        }
    };
    let q = Q::from_column_slice(&args[0..4]);
    let dq = Q::from_column_slice(&args[4..8]);
    let pf = Vector3::from_column_slice(&args[8..11]);
    let step = || {
        black_box(model.step_terms(black_box(&q), black_box(&dq), Some(black_box(&pf))));
    };
    let (w_step, c_step) = time_ns(step, BATCHES, PER_BATCH);
    let (w_m, c_m) = time_ns(
        || _ = black_box(model.mass_matrix(black_box(&q))),
        BATCHES,
        PER_BATCH,
    );
    let bias = || _ = black_box(model.bias(black_box(&q), black_box(&dq)));
    let (w_b, c_b) = time_ns(bias, BATCHES, PER_BATCH);
    println!("rust step_terms wall_ns {w_step:.1} cpu_ns {c_step:.1}");
    println!("rust mass_matrix wall_ns {w_m:.1} cpu_ns {c_m:.1}");
    println!("rust bias wall_ns {w_b:.1} cpu_ns {c_b:.1}");
    let st = model.step_terms(&q, &dq, Some(&pf));
    let mut values: Vec<f64> = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            values.push(st.mass_matrix[(i, j)]);
        }
    }
    values.extend(st.bias.iter());
    if let Some(c) = st.contact {
        for i in 0..2 {
            for j in 0..4 {
                values.push(c.jacobian[(i, j)]);
            }
        }
        values.extend(c.jdot_dq.iter());
    }
    let text: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
    println!("values {}", text.join(" "));
    ExitCode::SUCCESS
}
