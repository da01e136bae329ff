//! Arbitrary bytes, pushed in two pieces: the decoder must never panic, its byte counter
//! must match, and re-encoding every frame it accepts must decode to the same frame.
#![no_main]

use hoppy_driver_node::protocol::{encode_frame, Decoder};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| usize::from(b)).min(data.len());
    let mut dec = Decoder::new();
    let mut frames = Vec::new();
    for piece in [&data[..split], &data[split..]] {
        dec.push(piece);
        while let Some(r) = dec.next_frame() {
            if let Ok(f) = r {
                frames.push(f);
            }
        }
    }
    assert_eq!(dec.stats().bytes, data.len() as u64);
    for f in frames {
        let mut wire = Vec::new();
        encode_frame(&f, &mut wire);
        let mut d = Decoder::new();
        d.push(&wire);
        assert_eq!(d.next_frame().and_then(Result::ok), Some(f));
    }
});
