//! [`BagWriter`]: records CDR messages into a rosbag2 bag with MCAP storage.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};

use crate::error::io_err;
use crate::metadata::{BagMetadata, FileInformation, TopicMetadata, TopicWithCount, METADATA_FILE};
use crate::qos::{qos_profiles_to_yaml, QosProfile};
use crate::sink::{SafeFile, Tail};
use crate::{Error, Result};

/// Chunk compression of the MCAP storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Compression {
    /// No compression (what `ros2 bag record` does by default).
    #[default]
    None,
    /// Zstandard chunks.
    Zstd,
    /// LZ4 frame chunks.
    Lz4,
}

impl std::str::FromStr for Compression {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "" | "none" => Ok(Self::None),
            "zstd" => Ok(Self::Zstd),
            "lz4" => Ok(Self::Lz4),
            other => Err(Error::InvalidOption {
                option: "compression",
                reason: format!("{other:?} is not one of none, zstd, lz4"),
            }),
        }
    }
}

/// Options of a [`BagWriter`]; `Default` plus setters, like `mcap::WriteOptions`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriterOptions {
    /// Chunk compression. Default [`Compression::None`].
    pub compression: Compression,
    /// Uncompressed chunk size that closes a chunk, bytes. Default 768 KiB (rosbag2's MCAP
    /// default). A kill loses at most the open chunk.
    pub chunk_size: u64,
    /// Closes a chunk once it spans this much log time, ns. Default 1 s, so a kill loses at
    /// most about a second of data. `None`: by size only.
    pub chunk_duration_ns: Option<u64>,
    /// Starts a new storage file once the current one reaches this many bytes. Default none.
    pub max_file_size: Option<u64>,
    /// Starts a new storage file once it spans this much log time, ns. Default none.
    pub max_file_duration_ns: Option<u64>,
    /// `custom_data` of `metadata.yaml`. Default empty.
    pub custom_data: BTreeMap<String, String>,
    /// `ros_distro` of `metadata.yaml`. Default `jazzy`.
    pub ros_distro: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            compression: Compression::None,
            chunk_size: 768 * 1024,
            chunk_duration_ns: Some(1_000_000_000),
            max_file_size: None,
            max_file_duration_ns: None,
            custom_data: BTreeMap::new(),
            ros_distro: "jazzy".to_owned(),
        }
    }
}

impl WriterOptions {
    /// The defaults.
    pub fn new() -> Self {
        Self::default()
    }
    /// Sets [`Self::compression`].
    pub fn compression(mut self, compression: Compression) -> Self {
        self.compression = compression;
        self
    }
    /// Sets [`Self::chunk_size`].
    pub fn chunk_size(mut self, bytes: u64) -> Self {
        self.chunk_size = bytes;
        self
    }
    /// Sets [`Self::chunk_duration_ns`].
    pub fn chunk_duration_ns(mut self, ns: Option<u64>) -> Self {
        self.chunk_duration_ns = ns;
        self
    }
    /// Sets [`Self::max_file_size`].
    pub fn max_file_size(mut self, bytes: Option<u64>) -> Self {
        self.max_file_size = bytes;
        self
    }
    /// Sets [`Self::max_file_duration_ns`].
    pub fn max_file_duration_ns(mut self, ns: Option<u64>) -> Self {
        self.max_file_duration_ns = ns;
        self
    }
    /// Adds one `custom_data` entry.
    pub fn custom_data(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.custom_data.insert(key.into(), value.into());
        self
    }

    fn validate(&self) -> Result<()> {
        if self.chunk_size == 0 {
            return Err(Error::InvalidOption {
                option: "chunk_size",
                reason: "must be positive".into(),
            });
        }
        if self.max_file_size == Some(0) || self.max_file_duration_ns == Some(0) {
            return Err(Error::InvalidOption {
                option: "max_file_size/max_file_duration_ns",
                reason: "must be positive when set".into(),
            });
        }
        Ok(())
    }
}

/// A topic to record: everything rosbag2 stores about it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Fully qualified topic name, e.g. `/joint_states`.
    pub name: String,
    /// ROS type name, e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// The `ros2msg` definition: the type's `.msg` text followed by each dependency as
    /// `====...====\nMSG: pkg/Type\n<text>` (what rosbag2 stores as the MCAP schema).
    pub schema_text: String,
    /// QoS profiles offered by the publishers. Default: one reliable volatile profile.
    pub qos: Vec<QosProfile>,
    /// RIHS01 type hash, or empty.
    pub type_hash: String,
}

impl TopicInfo {
    /// A topic with the default QoS and no type hash.
    pub fn new(
        name: impl Into<String>,
        type_name: impl Into<String>,
        schema_text: impl Into<String>,
    ) -> Self {
        Self {
            name: name.into(),
            type_name: type_name.into(),
            schema_text: schema_text.into(),
            qos: vec![QosProfile::default()],
            type_hash: String::new(),
        }
    }

    /// Replaces the offered QoS profiles.
    pub fn with_qos(mut self, qos: Vec<QosProfile>) -> Self {
        self.qos = qos;
        self
    }

    /// Sets the RIHS01 type hash.
    pub fn with_type_hash(mut self, hash: impl Into<String>) -> Self {
        self.type_hash = hash.into();
        self
    }

    fn validate(&self) -> Result<()> {
        let bad = |reason: &str| Error::InvalidTopic {
            topic: self.name.clone(),
            reason: reason.to_owned(),
        };
        if !self.name.starts_with('/') || self.name.len() < 2 {
            return Err(bad(
                "topic names must be fully qualified, like /joint_states",
            ));
        }
        let parts: Vec<&str> = self.type_name.split('/').collect();
        if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
            return Err(bad("type names look like pkg/msg/Type"));
        }
        Ok(())
    }
}

#[derive(Debug)]
struct TopicState {
    info: TopicInfo,
    /// Messages committed to storage.
    count: u64,
}

/// Time range and count of a set of messages.
#[derive(Debug, Clone, Copy, Default)]
struct Span {
    first: Option<u64>,
    last: u64,
    count: u64,
}

impl Span {
    fn add(&mut self, t: u64) {
        self.first = Some(self.first.map_or(t, |f| f.min(t)));
        self.last = self.last.max(t);
        self.count += 1;
    }
    fn merge(&mut self, other: &Span) {
        if let Some(f) = other.first {
            self.first = Some(self.first.map_or(f, |s| s.min(f)));
            self.last = self.last.max(other.last);
            self.count += other.count;
        }
    }
    fn info(&self, path: &str) -> FileInformation {
        FileInformation {
            path: path.to_owned(),
            starting_time_ns: self.first.unwrap_or(i64::MAX as u64),
            duration_ns: self.first.map_or(0, |f| self.last - f),
            message_count: self.count,
        }
    }
}

struct OpenFile {
    writer: mcap::Writer<Tail>,
    tail: Tail,
    file: SafeFile,
    name: String,
    /// MCAP channel id per topic index.
    channels: Vec<u16>,
    sequence: Vec<u32>,
    committed: Span,
    pending: Span,
    pending_counts: Vec<u64>,
    /// Uncompressed bytes in the open chunk (estimate).
    chunk_bytes: u64,
    chunk_first: Option<u64>,
}

enum State {
    Open(Box<OpenFile>),
    Failed(String),
    Finished,
}

/// Writes a rosbag2 bag (Jazzy layout, MCAP storage) that stays readable if the process dies.
///
/// # Examples
/// ```
/// # let dir = std::env::temp_dir().join(format!("hoppy_bag_doc_{}", std::process::id()));
/// # let _ = std::fs::remove_dir_all(&dir);
/// use hoppy_bag::{BagReader, BagWriter, TopicInfo, WriterOptions};
/// let mut bag = BagWriter::create(&dir, WriterOptions::default())?;
/// bag.add_topic(TopicInfo::new("/chatter", "std_msgs/msg/String", "string data\n"))?;
/// // CDR: encapsulation header, then the string length (with NUL) and bytes.
/// bag.write("/chatter", 1_000, &[0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0])?;
/// assert!(bag.write("/other", 2_000, &[0, 1, 0, 0]).is_err());
/// bag.finish()?;
/// let read = BagReader::open(&dir)?;
/// assert_eq!(read.metadata().message_count, 1);
/// assert_eq!(read.messages().next().unwrap().data[8..10], *b"hi");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), hoppy_bag::Error>(())
/// ```
pub struct BagWriter {
    dir: PathBuf,
    /// Rewrites metadata.yaml off the recording thread (a rename over an existing file can
    /// block for milliseconds on ext4).
    meta: Option<MetaThread>,
    stem: String,
    options: WriterOptions,
    topics: Vec<TopicState>,
    by_name: HashMap<String, usize>,
    /// Finished files.
    done: Vec<FileInformation>,
    state: State,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("dir", &self.dir)
            .field("topics", &self.topics.len())
            .field(
                "files",
                &(self.done.len() + usize::from(matches!(self.state, State::Open(_)))),
            )
            .finish()
    }
}

fn mcap_err(path: &Path) -> impl FnOnce(mcap::McapError) -> Error + '_ {
    move |source| Error::Mcap {
        path: path.to_owned(),
        source,
    }
}

impl BagWriter {
    /// Creates the bag directory (which must not exist or be empty), its first storage file
    /// `<dir name>_0.mcap` and `metadata.yaml`.
    pub fn create(dir: impl AsRef<Path>, options: WriterOptions) -> Result<Self> {
        options.validate()?;
        let dir = dir.as_ref().to_owned();
        if dir.exists() {
            let mut entries = std::fs::read_dir(&dir).map_err(io_err("read", &dir))?;
            if entries.next().is_some() {
                return Err(Error::AlreadyExists { path: dir });
            }
        }
        std::fs::create_dir_all(&dir).map_err(io_err("create", &dir))?;
        let stem = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n != "." && n != "..")
            .unwrap_or_else(|| "bag".to_owned());
        let mut me = Self {
            meta: None,
            dir,
            stem,
            options,
            topics: Vec::new(),
            by_name: HashMap::new(),
            done: Vec::new(),
            state: State::Finished,
        };
        let file = me.open_file(0)?;
        me.state = State::Open(Box::new(file));
        write_metadata_file(&me.dir, &me.metadata().to_yaml())?;
        me.meta = Some(MetaThread::spawn(me.dir.clone())?);
        Ok(me)
    }

    /// The bag directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Messages accepted so far (committed or in the open chunk).
    pub fn message_count(&self) -> u64 {
        let committed: u64 = self.topics.iter().map(|t| t.count).sum();
        match &self.state {
            State::Open(f) => committed + f.pending.count,
            _ => committed,
        }
    }

    /// Adds a topic. Adding the same topic again with the same type is a no-op.
    pub fn add_topic(&mut self, topic: TopicInfo) -> Result<()> {
        self.check_open()?;
        topic.validate()?;
        if let Some(&i) = self.by_name.get(&topic.name) {
            let existing = &self.topics[i].info;
            if existing.type_name == topic.type_name && existing.schema_text == topic.schema_text {
                return Ok(());
            }
            return Err(Error::TopicConflict {
                topic: topic.name,
                existing: existing.type_name.clone(),
                requested: topic.type_name,
            });
        }
        let index = self.topics.len();
        let result = match &mut self.state {
            State::Open(f) => add_channel(f, &topic).map(|id| {
                f.channels.push(id);
                f.sequence.push(0);
                f.pending_counts.push(0);
            }),
            _ => Ok(()),
        };
        self.guard(result)?;
        self.by_name.insert(topic.name.clone(), index);
        self.topics.push(TopicState {
            info: topic,
            count: 0,
        });
        Ok(())
    }

    /// Records one message; `log_time_ns` is also its publish time.
    pub fn write(&mut self, topic: &str, log_time_ns: u64, cdr: &[u8]) -> Result<()> {
        self.write_with_publish_time(topic, log_time_ns, log_time_ns, cdr)
    }

    /// Records one message with distinct receive (log) and publish times, ns.
    pub fn write_with_publish_time(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        self.check_open()?;
        let index = *self.by_name.get(topic).ok_or_else(|| Error::UnknownTopic {
            topic: topic.to_owned(),
            known: self.topics.iter().map(|t| t.info.name.clone()).collect(),
        })?;
        if cdr.len() < 4 {
            return Err(Error::BadMessage {
                topic: topic.to_owned(),
                len: cdr.len(),
            });
        }
        if self.split_due(log_time_ns) {
            let r = self.split();
            self.guard(r)?;
        }
        let r = self.write_inner(index, log_time_ns, publish_time_ns, cdr);
        self.guard(r)
    }

    /// Commits the open chunk to storage and rewrites `metadata.yaml`. Call it now and then
    /// when messages are sparse, so a kill loses little.
    pub fn flush(&mut self) -> Result<()> {
        self.check_open()?;
        let r = self.flush_chunk();
        self.guard(r)
    }

    /// Closes the last storage file (summary, footer) and writes the final `metadata.yaml`.
    pub fn finish(&mut self) -> Result<BagMetadata> {
        self.check_open()?;
        let r = self.close_file().and_then(|()| {
            self.state = State::Finished;
            // Wait for queued rewrites, then write the final metadata here.
            if let Some(meta) = self.meta.take() {
                meta.join()?;
            }
            write_metadata_file(&self.dir, &self.metadata().to_yaml())
        });
        self.guard(r)?;
        Ok(self.metadata())
    }

    fn check_open(&self) -> Result<()> {
        match &self.state {
            State::Open(_) => Ok(()),
            State::Failed(e) => Err(Error::WriterFailed {
                first_error: e.clone(),
            }),
            State::Finished => Err(Error::Finished),
        }
    }

    /// Marks the writer failed on an error: it refuses further writes.
    fn guard<T>(&mut self, r: Result<T>) -> Result<T> {
        if let Err(e) = &r {
            tracing::error!(bag = %self.dir.display(), error = %e, "bag writer failed");
            self.state = State::Failed(e.to_string());
        }
        r
    }

    fn open_file(&self, index: usize) -> Result<OpenFile> {
        let name = format!("{}_{index}.mcap", self.stem);
        let path = self.dir.join(&name);
        let tail = Tail::default();
        let compression = match self.options.compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("hoppy_bag ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .compression_threads(0)
            .chunk_size(None)
            .create(tail.clone())
            .map_err(mcap_err(&path))?;
        let prefix = tail.take().map_err(io_err("write", &path))?;
        let reserve = self.options.chunk_size.saturating_mul(2);
        let file = SafeFile::create(&path, &prefix, reserve)?;
        let mut f = OpenFile {
            writer,
            tail,
            file,
            name,
            channels: Vec::new(),
            sequence: Vec::new(),
            committed: Span::default(),
            pending: Span::default(),
            pending_counts: Vec::new(),
            chunk_bytes: 0,
            chunk_first: None,
        };
        for t in &self.topics {
            let id = add_channel(&mut f, &t.info)?;
            f.channels.push(id);
            f.sequence.push(0);
            f.pending_counts.push(0);
        }
        Ok(f)
    }

    fn split_due(&self, t: u64) -> bool {
        let State::Open(f) = &self.state else {
            return false;
        };
        let mut span = f.committed;
        span.merge(&f.pending);
        let Some(first) = span.first else {
            return false;
        };
        let size = f.file.committed_len() + f.chunk_bytes;
        self.options.max_file_size.is_some_and(|m| size >= m)
            || self
                .options
                .max_file_duration_ns
                .is_some_and(|d| t.saturating_sub(first) >= d)
    }

    fn split(&mut self) -> Result<()> {
        let next = self.done.len() + 1;
        self.close_file()?;
        let file = self.open_file(next)?;
        tracing::debug!(file = %file.name, "bag split");
        self.state = State::Open(Box::new(file));
        self.write_metadata()
    }

    fn write_inner(&mut self, index: usize, log: u64, publish: u64, cdr: &[u8]) -> Result<()> {
        let State::Open(f) = &mut self.state else {
            return Err(Error::Finished);
        };
        let header = MessageHeader {
            channel_id: f.channels[index],
            sequence: f.sequence[index],
            log_time: log,
            publish_time: publish,
        };
        f.sequence[index] = f.sequence[index].wrapping_add(1);
        let path = self.dir.join(&f.name);
        f.writer
            .write_to_known_channel(&header, cdr)
            .map_err(mcap_err(&path))?;
        f.pending.add(log);
        f.pending_counts[index] += 1;
        // Message record: opcode, length, channel, sequence, two times.
        f.chunk_bytes += cdr.len() as u64 + 31;
        let first = *f.chunk_first.get_or_insert(log);
        let full = f.chunk_bytes >= self.options.chunk_size
            || self
                .options
                .chunk_duration_ns
                .is_some_and(|d| log.saturating_sub(first) >= d);
        if full {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Commits the open chunk (if any) and rewrites metadata.yaml.
    fn flush_chunk(&mut self) -> Result<()> {
        let State::Open(f) = &mut self.state else {
            return Ok(());
        };
        let path = self.dir.join(&f.name);
        f.writer.flush().map_err(mcap_err(&path))?;
        let bytes = f.tail.take().map_err(io_err("write", &path))?;
        if bytes.is_empty() {
            return Ok(());
        }
        f.file.commit(&bytes)?;
        for (t, n) in self.topics.iter_mut().zip(f.pending_counts.iter_mut()) {
            t.count += std::mem::take(n);
        }
        let pending = std::mem::take(&mut f.pending);
        f.committed.merge(&pending);
        f.chunk_bytes = 0;
        f.chunk_first = None;
        self.write_metadata()
    }

    /// Finishes the open file (summary and footer) and moves it to `done`.
    fn close_file(&mut self) -> Result<()> {
        self.flush_chunk()?;
        let meta_text = {
            // The rosbag2 MCAP plugin stores the bag metadata in each file on close.
            let mut meta = self.metadata();
            if let State::Open(f) = &self.state {
                meta.files.push(f.committed.info(&f.name));
            }
            inner_metadata_yaml(&meta)
        };
        let State::Open(f) = std::mem::replace(&mut self.state, State::Finished) else {
            return Ok(());
        };
        let mut f = *f;
        let path = self.dir.join(&f.name);
        let record = Metadata {
            name: "rosbag2".to_owned(),
            metadata: BTreeMap::from([("serialized_metadata".to_owned(), meta_text)]),
        };
        f.writer.write_metadata(&record).map_err(mcap_err(&path))?;
        f.writer.finish().map_err(mcap_err(&path))?;
        let bytes = f.tail.take().map_err(io_err("write", &path))?;
        f.file.finish(&bytes)?;
        self.done.push(f.committed.info(&f.name));
        Ok(())
    }

    /// The metadata of what is committed so far.
    fn metadata(&self) -> BagMetadata {
        let mut files = self.done.clone();
        if let State::Open(f) = &self.state {
            files.push(f.committed.info(&f.name));
        }
        let mut span = Span::default();
        for file in &files {
            if file.message_count > 0 {
                span.merge(&Span {
                    first: Some(file.starting_time_ns),
                    last: file.starting_time_ns + file.duration_ns,
                    count: file.message_count,
                });
            }
        }
        BagMetadata {
            duration_ns: span.first.map_or(0, |f| span.last - f),
            starting_time_ns: span.first.unwrap_or(i64::MAX as u64),
            message_count: span.count,
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: t.info.name.clone(),
                        type_name: t.info.type_name.clone(),
                        serialization_format: "cdr".to_owned(),
                        offered_qos_profiles: t.info.qos.clone(),
                        type_description_hash: t.info.type_hash.clone(),
                    },
                    message_count: t.count,
                })
                .collect(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files,
            custom_data: self.options.custom_data.clone(),
            ros_distro: self.options.ros_distro.clone(),
            ..BagMetadata::default()
        }
    }

    /// Queues a rewrite of metadata.yaml with what is committed now.
    fn write_metadata(&self) -> Result<()> {
        let text = self.metadata().to_yaml();
        match &self.meta {
            Some(meta) => meta.send(text),
            None => write_metadata_file(&self.dir, &text),
        }
    }
}

/// Writes metadata.yaml atomically (temporary file, then rename).
fn write_metadata_file(dir: &Path, text: &str) -> Result<()> {
    let tmp = dir.join(".metadata.yaml.tmp");
    std::fs::write(&tmp, text).map_err(io_err("write", &tmp))?;
    let dst = dir.join(METADATA_FILE);
    std::fs::rename(&tmp, &dst).map_err(io_err("rename", &dst))
}

/// A thread that writes the latest queued metadata text; its first error is reported on
/// the next send or on join.
struct MetaThread {
    tx: Option<std::sync::mpsc::Sender<String>>,
    handle: Option<std::thread::JoinHandle<Result<()>>>,
    failed: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl MetaThread {
    fn spawn(dir: PathBuf) -> Result<Self> {
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let failed = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = failed.clone();
        let handle = std::thread::Builder::new()
            .name("bag-metadata".into())
            .spawn(move || {
                while let Ok(mut text) = rx.recv() {
                    // Only the newest snapshot matters.
                    while let Ok(newer) = rx.try_recv() {
                        text = newer;
                    }
                    if let Err(e) = write_metadata_file(&dir, &text) {
                        flag.store(true, std::sync::atomic::Ordering::Release);
                        return Err(e);
                    }
                }
                Ok(())
            })
            .map_err(io_err("spawn metadata thread for", PathBuf::new()))?;
        Ok(Self {
            tx: Some(tx),
            handle: Some(handle),
            failed,
        })
    }

    fn send(&self, text: String) -> Result<()> {
        let dead = self.failed.load(std::sync::atomic::Ordering::Acquire)
            || self.tx.as_ref().is_none_or(|tx| tx.send(text).is_err());
        if dead {
            return Err(Error::Io {
                action: "rewrite",
                path: PathBuf::from(METADATA_FILE),
                source: std::io::Error::other("metadata writer thread failed"),
            });
        }
        Ok(())
    }

    fn join(mut self) -> Result<()> {
        self.tx = None;
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(Error::Io {
                action: "rewrite",
                path: PathBuf::from(METADATA_FILE),
                source: std::io::Error::other("metadata writer thread panicked"),
            }),
            None => Ok(()),
        }
    }
}

impl Drop for MetaThread {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if matches!(self.state, State::Open(_)) {
            if let Err(e) = self.finish() {
                tracing::warn!(bag = %self.dir.display(), error = %e, "finishing bag on drop failed");
            }
        }
    }
}

fn add_channel(f: &mut OpenFile, topic: &TopicInfo) -> Result<u16> {
    let schema = f
        .writer
        .add_schema(&topic.type_name, "ros2msg", topic.schema_text.as_bytes())
        .map_err(|source| Error::Mcap {
            path: PathBuf::from(&f.name),
            source,
        })?;
    let metadata = BTreeMap::from([
        (
            "offered_qos_profiles".to_owned(),
            qos_profiles_to_yaml(&topic.qos),
        ),
        ("topic_type_hash".to_owned(), topic.type_hash.clone()),
    ]);
    f.writer
        .add_channel(schema, &topic.name, "cdr", &metadata)
        .map_err(|source| Error::Mcap {
            path: PathBuf::from(&f.name),
            source,
        })
}

/// The metadata mapping without the `rosbag2_bagfile_information` root (what rosbag2 stores in
/// the MCAP `rosbag2` metadata record).
fn inner_metadata_yaml(meta: &BagMetadata) -> String {
    let text = meta.to_yaml();
    let mut out = String::with_capacity(text.len());
    for line in text.lines().skip(1) {
        out.push_str(line.strip_prefix("  ").unwrap_or(line));
        out.push('\n');
    }
    out
}
