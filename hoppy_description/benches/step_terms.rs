//! Everything one simulator step needs (M, bias, Jhc, dJhc dq, toe terms) for one state,
//! and its parts.
//!
//! ```sh
//! cargo bench -p hoppy_description --bench step_terms
//! ```
//!
//! The Pinocchio comparison (same state, same machine, same run) is `benches/pinocchio/run.sh`.
//! Results (median of criterion's estimate, 2-core KVM Xeon 2.1 GHz, shared and noisy):
//! see README.md "Performance".

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hoppy_description::{HoppyModel, Q};
use nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    let model = HoppyModel::packaged().expect("packaged model");
    let q = Q::new(
        0.6775473400341059,
        0.1625452250432301,
        0.6106187833140417,
        -1.9902236974849152,
    );
    let dq = Q::new(
        1.309460196965679,
        2.190022693670043,
        -0.9920601539101996,
        -1.6103900804665918,
    );
    let pf = Vector3::new(0.4427015199938702, 0.288621572926457, 0.0);

    c.bench_function("step_terms (M + bias + Jhc + dJhc dq)", |b| {
        b.iter(|| model.step_terms(black_box(&q), black_box(&dq), Some(black_box(&pf))))
    });
    c.bench_function("mass_matrix (CRBA)", |b| {
        b.iter(|| model.mass_matrix(black_box(&q)))
    });
    c.bench_function("bias (RNEA)", |b| {
        b.iter(|| model.bias(black_box(&q), black_box(&dq)))
    });
    c.bench_function("toe_jacobian", |b| {
        b.iter(|| model.toe_jacobian(black_box(&q)))
    });
    c.bench_function("coriolis_matrix (Christoffel)", |b| {
        b.iter(|| model.coriolis_matrix(black_box(&q), black_box(&dq)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
