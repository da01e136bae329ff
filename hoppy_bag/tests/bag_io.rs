//! Writer/reader behaviour at the process boundary: round trips for every compression and
//! split option, a writer killed with SIGKILL, truncated files, and the clear errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hoppy_bag::{
    BagReader, BagWriter, Compression, Error, QosProfile, ReadWarning, TopicInfo, WriterOptions,
};

const STRING_DEF: &str = "string data\n";

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hoppy_bag_it_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// CDR of std_msgs/String with `text`.
fn string_cdr(text: &str) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    out.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.push(0);
    out
}

fn text_of(cdr: &[u8]) -> String {
    let len = u32::from_le_bytes(cdr[4..8].try_into().unwrap()) as usize;
    String::from_utf8(cdr[8..8 + len - 1].to_vec()).unwrap()
}

/// Writes `n` messages alternating over /a and /b at 1 ms steps, text = index.
fn write_bag(dir: &Path, options: WriterOptions, n: u64) -> BagWriter {
    let mut bag = BagWriter::create(dir, options).unwrap();
    bag.add_topic(TopicInfo::new("/a", "std_msgs/msg/String", STRING_DEF))
        .unwrap();
    bag.add_topic(
        TopicInfo::new("/b", "std_msgs/msg/String", STRING_DEF)
            .with_qos(vec![QosProfile::best_effort()]),
    )
    .unwrap();
    for i in 0..n {
        let topic = if i % 2 == 0 { "/a" } else { "/b" };
        bag.write(
            topic,
            1_000_000 * i,
            &string_cdr(&format!("{i:06} {}", "x".repeat(200))),
        )
        .unwrap();
    }
    bag
}

fn check_prefix(bag: &BagReader, n: u64) {
    let got: Vec<(String, u64, String)> = bag
        .messages()
        .map(|m| {
            (
                m.topic.to_owned(),
                m.log_time_ns,
                text_of(m.data)[..6].to_owned(),
            )
        })
        .collect();
    assert_eq!(got.len() as u64, n);
    for (i, (topic, t, text)) in got.iter().enumerate() {
        assert_eq!(topic, if i % 2 == 0 { "/a" } else { "/b" });
        assert_eq!(*t, 1_000_000 * i as u64);
        assert_eq!(text, &format!("{i:06}"));
    }
}

#[test]
fn round_trip_for_every_compression_and_split() {
    let cases = [
        ("none", WriterOptions::new()),
        (
            "zstd",
            WriterOptions::new()
                .compression(Compression::Zstd)
                .chunk_size(20_000),
        ),
        (
            "lz4",
            WriterOptions::new()
                .compression(Compression::Lz4)
                .chunk_size(20_000),
        ),
        (
            "size",
            WriterOptions::new()
                .chunk_size(10_000)
                .max_file_size(Some(60_000)),
        ),
        (
            "time",
            WriterOptions::new().max_file_duration_ns(Some(400_000_000)),
        ),
    ];
    for (name, options) in cases {
        let dir = tmp(&format!("rt_{name}"));
        let meta = write_bag(&dir, options, 2000).finish().unwrap();
        let bag = BagReader::open(&dir).unwrap();
        assert!(bag.warnings().is_empty(), "{name}: {:?}", bag.warnings());
        check_prefix(&bag, 2000);
        assert_eq!(bag.metadata(), &meta, "{name}");
        assert_eq!(bag.message_count("/a").unwrap(), 1000);
        assert_eq!(
            bag.topic("/b").unwrap().qos,
            vec![QosProfile::best_effort()]
        );
        assert_eq!(bag.topic("/b").unwrap().schema_text, STRING_DEF);
        let files = meta.relative_file_paths.len();
        match name {
            "size" | "time" => assert!(files >= 4, "{name}: {files} files"),
            _ => assert_eq!(files, 1),
        }
        for f in &meta.relative_file_paths {
            // Finished files carry a summary and no leftover padding.
            let bytes = std::fs::read(dir.join(f)).unwrap();
            let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
            assert!(!summary.chunk_indexes.is_empty());
            let footer = mcap::read::footer(&bytes).unwrap();
            assert!(footer.summary_start > 0);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn every_commit_is_readable_while_writing() {
    let dir = tmp("live");
    let mut bag = write_bag(&dir, WriterOptions::new().chunk_size(5_000), 0);
    let mut last_seen = 0;
    for i in 0..3000u64 {
        let topic = if i % 2 == 0 { "/a" } else { "/b" };
        bag.write(
            topic,
            1_000_000 * i,
            &string_cdr(&format!("{i:06} {}", "y".repeat(100))),
        )
        .unwrap();
        if i % 250 == 0 {
            let read = BagReader::open(&dir).unwrap();
            let n = read.messages().count() as u64;
            // Committed chunks only: never more than written, never fewer than before.
            assert!(n <= i + 1 && n >= last_seen, "{n} after {i}");
            assert!(
                i + 1 - n < 60,
                "open chunk holds at most ~5 kB: {n} of {}",
                i + 1
            );
            check_prefix(&read, n);
            assert!(read.warnings().iter().all(|w| matches!(
                w,
                // metadata.yaml is rewritten in the background and may lag the storage.
                ReadWarning::UnfinishedFile { .. } | ReadWarning::CountMismatch { .. }
            )));
            last_seen = n;
        }
    }
    bag.finish().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Child half of the kill test: writes until killed.
#[test]
fn kill_child_writer() {
    let Ok(dir) = std::env::var("HOPPY_BAG_KILL_CHILD") else {
        return;
    };
    let mut bag = write_bag(
        Path::new(&dir),
        WriterOptions::new()
            .compression(Compression::Zstd)
            .chunk_duration_ns(Some(50_000_000)),
        0,
    );
    for i in 0u64.. {
        let topic = if i % 2 == 0 { "/a" } else { "/b" };
        bag.write(
            topic,
            1_000_000 * i,
            &string_cdr(&format!("{i:06} {}", "x".repeat(200))),
        )
        .unwrap();
        if i % 4 == 0 {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

#[test]
fn killed_writer_leaves_a_readable_prefix() {
    let dir = tmp("kill");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "kill_child_writer",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("HOPPY_BAG_KILL_CHILD", &dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    // Wait until a few chunks are committed, then kill at an arbitrary moment.
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let n = BagReader::open(&dir)
            .map(|b| b.messages().count())
            .unwrap_or(0);
        if n > 1500 || start.elapsed() > Duration::from_secs(20) {
            break;
        }
    }
    std::thread::sleep(Duration::from_millis(23));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let bag = BagReader::open(&dir).unwrap();
    let n = bag.messages().count() as u64;
    assert!(n > 1500, "{n}");
    check_prefix(&bag, n);
    assert!(
        matches!(bag.warnings()[0], ReadWarning::UnfinishedFile { .. }),
        "{:?}",
        bag.warnings()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_last_file_is_read_up_to_the_damage() {
    let dir = tmp("trunc");
    write_bag(&dir, WriterOptions::new().chunk_size(8_000), 1000)
        .finish()
        .unwrap();
    let file = dir.join(format!(
        "{}_0.mcap",
        dir.file_name().unwrap().to_string_lossy()
    ));
    let bytes = std::fs::read(&file).unwrap();
    // Cut in the middle of the data section: a chunk is broken, no footer.
    std::fs::write(&file, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let bag = BagReader::open(&dir).unwrap();
    let n = bag.messages().count() as u64;
    assert!(n > 300 && n < 1000, "{n}");
    check_prefix(&bag, n);
    assert!(
        bag.warnings().iter().any(
            |w| matches!(w, ReadWarning::TruncatedLastFile { messages, .. } if *messages == n)
        ),
        "{:?}",
        bag.warnings()
    );
    assert!(bag.warnings()[0].to_string().contains("truncated"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_middle_file_is_an_error() {
    let dir = tmp("trunc_mid");
    let meta = write_bag(
        &dir,
        WriterOptions::new()
            .chunk_size(5_000)
            .max_file_size(Some(30_000)),
        2000,
    )
    .finish()
    .unwrap();
    assert!(meta.relative_file_paths.len() > 2);
    let first = dir.join(&meta.relative_file_paths[0]);
    let bytes = std::fs::read(&first).unwrap();
    std::fs::write(&first, &bytes[..bytes.len() / 2]).unwrap();
    let err = BagReader::open(&dir).unwrap_err();
    assert!(matches!(err, Error::Truncated { .. }), "{err}");
    assert!(err.to_string().contains("truncated"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn clear_errors_for_what_is_not_a_bag() {
    let dir = tmp("notabag");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(matches!(BagReader::open(&dir), Err(Error::NotABag { .. })));
    std::fs::write(dir.join("x.mcap"), b"hello, not mcap").unwrap();
    let err = BagReader::open(&dir).unwrap_err();
    assert!(matches!(err, Error::NotABag { .. }), "{err}");
    std::fs::write(dir.join("metadata.yaml"), "rosbag2_bagfile_information: [").unwrap();
    assert!(matches!(
        BagReader::open(&dir),
        Err(Error::BadMetadata { .. })
    ));
    std::fs::write(dir.join("metadata.yaml"), "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: sqlite3\n  relative_file_paths: []\n  message_count: 0\n").unwrap();
    let err = BagReader::open(&dir).unwrap_err();
    assert!(matches!(err, Error::Unsupported { .. }), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(matches!(BagReader::open(&dir), Err(Error::NotABag { .. })));
}

#[test]
fn a_single_mcap_file_or_a_bag_without_metadata_reads() {
    let dir = tmp("nometa");
    write_bag(&dir, WriterOptions::new(), 100).finish().unwrap();
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let bag = BagReader::open(&dir).unwrap();
    check_prefix(&bag, 100);
    assert!(matches!(
        bag.warnings()[0],
        ReadWarning::NoMetadataFile { .. }
    ));
    assert_eq!(bag.metadata().message_count, 100);
    let file = std::fs::read_dir(&dir)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    check_prefix(&BagReader::open(file).unwrap(), 100);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_topics_and_a_failed_writer() {
    let dir = tmp("unknown");
    let mut bag = write_bag(&dir, WriterOptions::new(), 10);
    let err = bag.write("/nope", 0, &string_cdr("x")).unwrap_err();
    assert!(
        matches!(&err, Error::UnknownTopic { known, .. } if known.len() == 2),
        "{err}"
    );
    assert!(matches!(
        bag.write("/a", 0, &[0, 1]),
        Err(Error::BadMessage { len: 2, .. })
    ));
    let conflict = bag.add_topic(TopicInfo::new(
        "/a",
        "std_msgs/msg/Float64",
        "float64 data\n",
    ));
    assert!(matches!(conflict, Err(Error::TopicConflict { .. })));
    assert!(bag
        .add_topic(TopicInfo::new("relative", "std_msgs/msg/String", ""))
        .is_err());
    // Pull the directory away: the next commit fails, and the writer refuses further writes.
    std::fs::remove_dir_all(&dir).unwrap();
    // metadata.yaml is rewritten in the background: the failure surfaces on a later commit.
    let mut result = Ok(());
    for i in 0..100u64 {
        bag.write("/a", 10_000_000 + i, &string_cdr("x")).unwrap();
        result = bag.flush();
        if result.is_err() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(matches!(result, Err(Error::Io { .. })), "{result:?}");
    let err = bag
        .write("/a", 20_000_000, &string_cdr("late"))
        .unwrap_err();
    assert!(matches!(err, Error::WriterFailed { .. }), "{err}");
    assert!(matches!(bag.finish(), Err(Error::WriterFailed { .. })));
    drop(bag);

    let dir = tmp("unknown_read");
    write_bag(&dir, WriterOptions::new(), 10).finish().unwrap();
    let read = BagReader::open(&dir).unwrap();
    assert!(matches!(
        read.messages_on(&["/a", "/zzz"]),
        Err(Error::UnknownTopic { .. })
    ));
    assert_eq!(read.messages_on(&["/b"]).unwrap().count(), 5);
    assert!(BagWriter::create(&dir, WriterOptions::new())
        .is_err_and(|e| matches!(e, Error::AlreadyExists { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}
