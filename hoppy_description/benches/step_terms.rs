//! Everything one simulator step needs (M, bias, Jhc, dJhc dq, toe terms) for one state, and
//! its parts.
//!
//! ```sh
//! cargo bench -p hoppy_description --bench step_terms
//! ```
//!
//! Two measurements: criterion's wall clock, and this thread's CPU time (a custom criterion
//! `Measurement` over `CLOCK_THREAD_CPUTIME_ID`), which excludes the time the thread spends
//! descheduled; on a shared, oversubscribed machine only the latter is meaningful.
//! The Pinocchio comparison (same state, same machine, same run) is `benches/pinocchio/run.sh`.
//!
//! Results (criterion's median estimate; 2-core KVM Xeon 2.1 GHz, shared):
//!
//! | version | load avg | step_terms cpu | wall | mass_matrix cpu | bias cpu | coriolis_matrix cpu |
//! |---|---|---|---|---|---|---|
//! | 0.1.0 | 12.5-16.7 | 531 ns | 2.55 us | 329 ns | 402 ns | 1.03 us |
//! | 0.1.0, fast kernel | 6-7 | 613 ns (generic path 748 ns, `FastChain::terms` 588 ns) | | 258 ns | 305 ns | 1.36 us |
//!
//! Thread-CPU time still varies up to 2x between runs on this shared machine (the other
//! vCPU's load slows this one): compare within a row, e.g. generic / fast = 1.22 above.

use std::hint::black_box;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hoppy_description::fast::BoomLeg;
use hoppy_description::{FastChain, HoppyModel, Q};
use nalgebra::Vector3;

/// CPU time of the calling thread, ns.
struct ThreadCpu;

fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a Linux constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

impl Measurement for ThreadCpu {
    type Intermediate = f64;
    type Value = f64;
    fn start(&self) -> f64 {
        thread_cpu_ns()
    }
    fn end(&self, start: f64) -> f64 {
        thread_cpu_ns() - start
    }
    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn to_f64(&self, v: &f64) -> f64 {
        *v
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuFormatter
    }
}

struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = if typical < 1e3 {
            (1.0, "ns cpu")
        } else if typical < 1e6 {
            (1e3, "us cpu")
        } else {
            (1e6, "ms cpu")
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Bytes(n) | Throughput::BytesDecimal(n) | Throughput::Elements(n) => *n,
        } as f64;
        values.iter_mut().for_each(|v| *v = n * 1e9 / *v);
        "per cpu second"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

/// The first state of tests/data/original_model_states.json.
fn state() -> (Q, Q, Vector3<f64>) {
    (
        Q::new(
            0.6775473400341059,
            0.1625452250432301,
            0.6106187833140417,
            -1.9902236974849152,
        ),
        Q::new(
            1.309460196965679,
            2.190022693670043,
            -0.9920601539101996,
            -1.6103900804665918,
        ),
        Vector3::new(0.4427015199938702, 0.288621572926457, 0.0),
    )
}

fn wall(c: &mut Criterion) {
    let model = HoppyModel::packaged().expect("packaged model");
    let (q, dq, pf) = state();
    c.bench_function("wall/step_terms", |b| {
        b.iter(|| model.step_terms(black_box(&q), black_box(&dq), Some(black_box(&pf))))
    });
}

fn cpu(c: &mut Criterion<ThreadCpu>) {
    let model = HoppyModel::packaged().expect("packaged model");
    let (q, dq, pf) = state();
    c.bench_function("cpu/step_terms (M + bias + Jhc + dJhc dq)", |b| {
        b.iter(|| model.step_terms(black_box(&q), black_box(&dq), Some(black_box(&pf))))
    });
    c.bench_function("cpu/step_terms_generic (Chain path)", |b| {
        b.iter(|| model.step_terms_generic(black_box(&q), black_box(&dq), Some(black_box(&pf))))
    });
    let fast = FastChain::new(
        model.chain(),
        &model.gravity_vector(),
        model.toe_frame(),
        &Vector3::zeros(),
    );
    c.bench_function("cpu/FastChain::terms (kernel alone)", |b| {
        b.iter(|| fast.terms(black_box(&q), black_box(&dq)))
    });
    let closed = BoomLeg::from_chain(&fast).expect("HOPPY's shape");
    c.bench_function("cpu/BoomLeg::terms (closed form alone)", |b| {
        b.iter(|| closed.terms(black_box(&q), black_box(&dq)))
    });
    c.bench_function("cpu/mass_matrix (FK + CRBA)", |b| {
        b.iter(|| model.mass_matrix(black_box(&q)))
    });
    c.bench_function("cpu/bias (FK + RNEA)", |b| {
        b.iter(|| model.bias(black_box(&q), black_box(&dq)))
    });
    c.bench_function("cpu/toe_jacobian (FK + J)", |b| {
        b.iter(|| model.toe_jacobian(black_box(&q)))
    });
    c.bench_function("cpu/coriolis_matrix (Christoffel)", |b| {
        b.iter(|| model.coriolis_matrix(black_box(&q), black_box(&dq)))
    });
}

criterion_group!(wall_group, wall);
criterion_group! {
    name = cpu_group;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = cpu
}
criterion_main!(wall_group, cpu_group);
