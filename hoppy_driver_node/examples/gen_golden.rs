//! Writes the golden frames of the protocol to stdout (see `tests/data/generate.sh`).

#[path = "../tests/common/golden.rs"]
#[allow(dead_code)]
mod golden;

fn main() {
    print!("{}", golden::golden_text());
}
