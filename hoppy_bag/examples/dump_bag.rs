//! Prints every message of a bag, one line each: `topic<TAB>type<TAB>log_ns<TAB>publish_ns<TAB>hex`,
//! after `# warning: ...` lines for what the reader worked around. Used by
//! `tests/python/test_bag_readers.py` to check `BagReader` on bags written by `rosbags`.
//!
//! ```text
//! dump_bag BAG
//! ```

use std::fmt::Write as _;
use std::io::Write as _;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: dump_bag BAG");
        std::process::exit(2);
    };
    let bag = match hoppy_bag::BagReader::open(&path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("dump_bag: {e}");
            std::process::exit(1);
        }
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for w in bag.warnings() {
        let _ = writeln!(out, "# warning: {w}");
    }
    for m in bag.messages() {
        let mut hex = String::with_capacity(m.data.len() * 2);
        for b in m.data {
            let _ = write!(hex, "{b:02x}");
        }
        let _ = writeln!(
            out,
            "{}\t{}\t{}\t{}\t{hex}",
            m.topic, m.type_name, m.log_time_ns, m.publish_time_ns
        );
    }
}
