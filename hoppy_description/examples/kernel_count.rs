//! Runs one kernel many times, for instruction counting under callgrind:
//! `valgrind --tool=callgrind target/release/examples/kernel_count closed|chain [N]`.
use std::hint::black_box;

use hoppy_description::fast::{BoomLeg, FastChain};
use hoppy_description::{HoppyModel, Q};
use nalgebra::Vector3;

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "closed".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let model = HoppyModel::packaged().expect("packaged model");
    let fast = FastChain::new(
        model.chain(),
        &model.gravity_vector(),
        model.toe_frame(),
        &Vector3::zeros(),
    );
    let closed = BoomLeg::from_chain(&fast).expect("HOPPY's shape");
    let mut acc = 0.0;
    for i in 0..n {
        let x = i as f64 * 1e-5;
        let q = Q::new(0.3 + x, 0.1 - x, 1.0 + x, -1.6 - x);
        let dq = Q::new(1.0, -0.5, 2.0 + x, -3.0);
        let t = match which.as_str() {
            "closed" => closed.terms(black_box(&q), black_box(&dq)),
            _ => fast.terms(black_box(&q), black_box(&dq)),
        };
        acc += t.bias[2] + t.mass_matrix[(0, 0)];
    }
    println!("{acc}");
}
