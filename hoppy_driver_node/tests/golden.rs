//! Golden vectors shared by the Rust codec and the portable C module: Rust encode == golden
//! bytes == C encode, both decode each other's frames with the same counters, and the C
//! watchdog zeroes the outputs as PROTOCOL.md says. The C code is compiled with the system
//! C compiler (`$CC`, else `cc`) twice: with 8-bit bytes and with 16-bit bytes (as on C2000).

#[allow(dead_code)]
mod common;

use common::golden::{fields, golden_frames, golden_text, hex, parse_fields, unhex};
use hoppy_driver_node::protocol::{encode_frame, Decoder, Frame};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const GOLDEN: &str = include_str!("data/golden_frames.txt");

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Compiles the harness; `byte_type` overrides `HP_BYTE_T`.
fn build_harness(tag: &str, byte_type: Option<&str>) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hoppy_proto_c_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("hp_harness");
    let fw = crate_dir().join("firmware");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let mut cmd = Command::new(&cc);
    cmd.args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1"])
        .arg(format!("-I{}", fw.display()))
        .arg(fw.join("hoppy_proto.c"))
        .arg(fw.join("test/hp_harness.c"))
        .arg("-o")
        .arg(&exe);
    if let Some(t) = byte_type {
        cmd.arg(format!("-DHP_BYTE_T={t}"));
    }
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("no C compiler `{cc}` (set CC): {e}"));
    assert!(
        out.status.success(),
        "C build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

fn run_harness(exe: &Path, input: &str) -> Vec<String> {
    // Another test thread forking while the compiler's output file was still open makes exec
    // fail with ETXTBSY for a moment: retry a few times.
    let mut tries = 0;
    let mut child = loop {
        match Command::new(exe)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
        {
            Ok(c) => break c,
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy && tries < 50 => {
                tries += 1;
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            Err(e) => panic!("running the C harness {}: {e}", exe.display()),
        }
    };
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

/// The two harnesses, compiled once per test process. Test threads run in parallel: when
/// each compiled its own copy into the same path, one could exec the file while another's
/// linker was rewriting it (EACCES, seen in CI).
fn harnesses() -> Vec<PathBuf> {
    static BUILT: std::sync::OnceLock<Vec<PathBuf>> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            vec![
                build_harness("u8", None),
                build_harness("u16", Some("uint16_t")),
            ]
        })
        .clone()
}

/// (fields, wire bytes) per golden line.
fn golden_lines() -> Vec<(String, Vec<u8>)> {
    GOLDEN
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (lhs, rhs) = l.split_once(" = ").unwrap();
            let (_, f) = lhs.split_once(' ').unwrap();
            (f.to_string(), unhex(rhs).unwrap())
        })
        .collect()
}

fn rust_decode(bytes: &[u8]) -> (Vec<Frame>, Decoder) {
    let mut dec = Decoder::new();
    dec.push(bytes);
    let mut frames = Vec::new();
    while let Some(r) = dec.next_frame() {
        if let Ok(f) = r {
            frames.push(f);
        }
    }
    (frames, dec)
}

fn stats_line(dec: &Decoder) -> String {
    let s = dec.stats();
    format!(
        "S {} {} {} {} {} {} {} {}",
        s.frames, s.cobs, s.crc, s.truncated, s.oversized, s.malformed, s.lost, s.seq_resets
    )
}

#[test]
fn golden_file_is_what_the_rust_encoder_writes() {
    assert_eq!(
        GOLDEN,
        golden_text(),
        "golden_frames.txt is stale: run tests/data/generate.sh"
    );
    assert_eq!(golden_lines().len(), golden_frames().len());
}

#[test]
fn rust_decodes_golden_bytes() {
    for ((text, wire), (name, frame)) in golden_lines().iter().zip(golden_frames()) {
        let (got, dec) = rust_decode(wire);
        assert_eq!(got, vec![frame], "{name}");
        assert_eq!(&fields(&frame), text, "{name}");
        assert_eq!(parse_fields(text), Some(frame), "{name}");
        assert_eq!(dec.stats().rejected(), 0);
    }
}

#[test]
fn c_encode_equals_golden_and_c_decodes_rust_frames() {
    for exe in harnesses() {
        let lines = golden_lines();
        let mut input = String::new();
        for (text, wire) in &lines {
            input.push_str(&format!("E {text}\nD {}\n", hex(wire)));
        }
        let out = run_harness(&exe, &input);
        assert_eq!(out.len(), lines.len() * 3, "{out:?}");
        for (i, (text, wire)) in lines.iter().enumerate() {
            assert_eq!(out[3 * i], format!("H {}", hex(wire)), "C encode of {text}");
            assert_eq!(out[3 * i + 1], format!("F {text}"), "C decode of {text}");
            assert_eq!(out[3 * i + 2], "S 1 0 0 0 0 0 0 0");
        }
    }
}

/// A deterministic stream mixing frames, garbage, bit flips, cut frames and seq gaps: the C
/// and Rust decoders must return the same frames and the same counters.
#[test]
fn c_and_rust_decoders_agree_on_a_damaged_stream() {
    let mut rng: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    let frames: Vec<Frame> = golden_frames().into_iter().map(|(_, f)| f).collect();
    let mut wire = Vec::new();
    for i in 0..400u32 {
        let mut f = frames[(next() % frames.len() as u64) as usize];
        f.seq = (i + (i / 50) * 3) as u16; // a gap of 3 every 50 frames
        let mut one = Vec::new();
        encode_frame(&f, &mut one);
        match next() % 10 {
            0 => {
                let j = (next() % (one.len() as u64 - 1)) as usize;
                one[j] ^= 1 << (next() % 8); // bit flip (may create a 0x00: resync)
            }
            1 => {
                let cut = (next() % (one.len() as u64 - 1)) as usize;
                one.drain(cut..one.len() - 1); // lose the tail, keep the delimiter
            }
            2 => {
                let n = next() % 80;
                wire.extend((0..n).map(|_| next() as u8)); // garbage before the frame
                wire.push(0);
            }
            _ => {}
        }
        wire.extend(one);
    }
    let (rust_frames, dec) = rust_decode(&wire);
    assert!(dec.stats().rejected() > 20, "{:?}", dec.stats());
    assert!(dec.stats().lost > 0);
    for exe in harnesses() {
        let out = run_harness(&exe, &format!("D {}\n", hex(&wire)));
        let c_frames: Vec<Frame> = out
            .iter()
            .filter_map(|l| l.strip_prefix("F "))
            .map(|t| parse_fields(t).unwrap())
            .collect();
        assert_eq!(c_frames, rust_frames);
        assert_eq!(out.last().unwrap(), &stats_line(&dec));
    }
}

#[test]
fn c_watchdog_zeroes_outputs() {
    let script = "\
WI 50000
WO 0 0
WC 1000 1 1 5000 -20000
WO 1500 0
WO 51000 0
WO 51001 0
WC 52000 2 1 3000 3000
WO 52500 4
WO 53000 0
WC 53000 3 0 3000 3000
WO 53100 0
WC 54000 4 1 1000 1000
WE 1
WO 54100 0
WC 54200 5 1 1000 1000
WO 54300 0
WE 0
WO 54400 0
WC 54500 6 1 1000 1000
WO 54600 0
WS 1
WS 5000
WS 0
WC 4294967000 7 1 700 700
WO 100 0
WO 1000000 0
";
    let expected = [
        "O 0 0 4",         // no command yet: watchdog
        "O 5000 -12000 2", // clamped to 12 V, live
        "O 5000 -12000 2", // exactly 50 ms old: still inside the timeout
        "O 0 0 4",         // 50.001 ms: tripped
        "O 0 0 0",         // a live fault: zero, not live (the fault is in the faults byte)
        "O 3000 3000 2",   // fault gone, command 1 ms old: live again
        "O 0 0 0",         // enable = 0: zero, watchdog fine
        "O 0 0 8",         // e-stop engaged
        "O 0 0 8",         // commands not applied while latched
        "O 0 0 0",         // released: zero until a new enabled command
        "O 1000 1000 2",   // new enabled command
        "M 5",
        "M 1000",
        "M 1000",
        "O 700 700 2", // microsecond clock wrapped: age 396 us
        "O 0 0 4",
    ];
    for exe in harnesses() {
        let out = run_harness(&exe, script);
        let got: Vec<&str> = out.iter().map(String::as_str).collect();
        assert_eq!(got, expected);
    }
}
