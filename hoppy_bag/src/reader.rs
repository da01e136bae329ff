//! [`BagReader`]: reads rosbag2 bags with MCAP storage, ours or `ros2 bag record`'s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::read::{ChunkReader, LinearReader, Options};
use mcap::records::Record;

use crate::error::io_err;
use crate::metadata::{BagMetadata, TopicMetadata, TopicWithCount, METADATA_FILE};
use crate::qos::qos_profiles_from_yaml;
use crate::{Error, Result, TopicInfo};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One message of a bag, borrowed from the reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BagMessage<'a> {
    /// Topic name.
    pub topic: &'a str,
    /// ROS type name of the topic.
    pub type_name: &'a str,
    /// Receive (log) time, ns.
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// The CDR bytes, encapsulation header included.
    pub data: &'a [u8],
}

#[derive(Debug)]
struct Stored {
    topic: usize,
    log: u64,
    publish: u64,
    data: Vec<u8>,
}

/// A problem the reader worked around.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ReadWarning {
    /// The last storage file is damaged or cut short; messages up to there were read.
    TruncatedLastFile {
        /// The file.
        path: PathBuf,
        /// Messages read from it.
        messages: u64,
        /// What the MCAP reader reported.
        reason: String,
    },
    /// A storage file has no summary: its writer was stopped before closing it.
    UnfinishedFile {
        /// The file.
        path: PathBuf,
        /// Messages read from it.
        messages: u64,
    },
    /// There is no metadata.yaml; topics come from the MCAP channels.
    NoMetadataFile {
        /// The bag directory.
        path: PathBuf,
    },
    /// metadata.yaml counts differ from the messages in storage (normal after a crash).
    CountMismatch {
        /// Messages according to metadata.yaml.
        metadata: u64,
        /// Messages found.
        found: u64,
    },
}

impl std::fmt::Display for ReadWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::TruncatedLastFile {
                path,
                messages,
                reason,
            } => write!(
                f,
                "{} is truncated ({reason}); read the {messages} messages before the damage",
                path.display()
            ),
            Self::UnfinishedFile { path, messages } => write!(
                f,
                "{} was not closed (recorder stopped early?); read {messages} messages, the last \
                 chunk may be missing",
                path.display()
            ),
            Self::NoMetadataFile { path } => write!(
                f,
                "{} has no metadata.yaml; topics taken from the MCAP files",
                path.display()
            ),
            Self::CountMismatch { metadata, found } => write!(
                f,
                "metadata.yaml lists {metadata} messages, storage holds {found}"
            ),
        }
    }
}

/// A whole bag in memory, messages sorted by log time.
///
/// # Examples
/// ```
/// let err = hoppy_bag::BagReader::open("/nonexistent/bag").unwrap_err();
/// assert!(matches!(err, hoppy_bag::Error::NotABag { .. }));
/// ```
#[derive(Debug)]
pub struct BagReader {
    path: PathBuf,
    metadata: BagMetadata,
    topics: Vec<TopicInfo>,
    counts: Vec<u64>,
    messages: Vec<Stored>,
    warnings: Vec<ReadWarning>,
}

struct FileContent {
    /// Per channel id: topic, type, schema text, channel metadata.
    channels: BTreeMap<u16, ChannelInfo>,
    messages: Vec<(u16, u64, u64, Vec<u8>)>,
    damage: Option<String>,
    finished: bool,
}

#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    type_name: String,
    schema_text: String,
    encoding: String,
    metadata: BTreeMap<String, String>,
}

impl BagReader {
    /// Opens a bag directory (or a single `.mcap` file, or a bag's `metadata.yaml`).
    ///
    /// A damaged or truncated *last* file is read up to the damage, with a
    /// [`ReadWarning`] (see [`Self::warnings`]); damage in an earlier file is an error.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let not_a_bag = |reason: &str| Error::NotABag {
            path: path.to_owned(),
            reason: reason.to_owned(),
        };
        let mut warnings = Vec::new();
        let (meta, files) = if path.is_file() {
            if path.file_name().is_some_and(|n| n == METADATA_FILE) {
                let dir = path.parent().unwrap_or(Path::new("."));
                let (meta, files) = read_metadata(dir)?;
                (Some(meta), files)
            } else if path.extension().is_some_and(|e| e == "mcap") {
                (None, vec![path.to_owned()])
            } else {
                return Err(not_a_bag("a file that is neither metadata.yaml nor .mcap"));
            }
        } else if path.is_dir() {
            if path.join(METADATA_FILE).is_file() {
                let (meta, files) = read_metadata(path)?;
                (Some(meta), files)
            } else {
                let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                    .map_err(io_err("read", path))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
                    .collect();
                if files.is_empty() {
                    return Err(not_a_bag("no metadata.yaml and no .mcap files"));
                }
                files.sort_by_key(|p| split_index(p));
                warnings.push(ReadWarning::NoMetadataFile {
                    path: path.to_owned(),
                });
                (None, files)
            }
        } else {
            return Err(not_a_bag("no such file or directory"));
        };

        let mut me = Self {
            path: path.to_owned(),
            metadata: meta.clone().unwrap_or_default(),
            topics: Vec::new(),
            counts: Vec::new(),
            messages: Vec::new(),
            warnings,
        };
        let mut by_name: BTreeMap<String, usize> = BTreeMap::new();
        if let Some(meta) = &meta {
            for t in &meta.topics_with_message_count {
                let m = &t.topic_metadata;
                by_name.insert(m.name.clone(), me.topics.len());
                me.topics.push(TopicInfo {
                    name: m.name.clone(),
                    type_name: m.type_name.clone(),
                    schema_text: String::new(),
                    qos: m.offered_qos_profiles.clone(),
                    type_hash: m.type_description_hash.clone(),
                });
                me.counts.push(0);
            }
        }

        let n = files.len();
        for (i, file) in files.iter().enumerate() {
            let bytes = std::fs::read(file).map_err(io_err("read", file))?;
            let content = read_file(&bytes);
            let read = content.messages.len() as u64;
            if let Some(reason) = &content.damage {
                if meta.is_none() && n == 1 && content.channels.is_empty() && read == 0 {
                    return Err(Error::NotABag {
                        path: path.to_owned(),
                        reason: format!("{}: {reason}", file.display()),
                    });
                }
                if i + 1 < n {
                    return Err(Error::Truncated {
                        path: file.clone(),
                        offset: 0,
                        size: bytes.len() as u64,
                        messages: read,
                        reason: reason.clone(),
                    });
                }
                let w = ReadWarning::TruncatedLastFile {
                    path: file.clone(),
                    messages: read,
                    reason: reason.clone(),
                };
                tracing::warn!("{w}");
                me.warnings.push(w);
            } else if !content.finished {
                let w = ReadWarning::UnfinishedFile {
                    path: file.clone(),
                    messages: read,
                };
                tracing::warn!("{w}");
                me.warnings.push(w);
            }
            let mut local: BTreeMap<u16, usize> = BTreeMap::new();
            for (id, ch) in &content.channels {
                if ch.encoding != "cdr" {
                    return Err(Error::Unsupported {
                        path: file.clone(),
                        what: "message encoding",
                        value: ch.encoding.clone(),
                    });
                }
                let index = *by_name.entry(ch.topic.clone()).or_insert_with(|| {
                    me.topics.push(TopicInfo {
                        name: ch.topic.clone(),
                        type_name: ch.type_name.clone(),
                        schema_text: String::new(),
                        qos: ch
                            .metadata
                            .get("offered_qos_profiles")
                            .and_then(|q| qos_profiles_from_yaml(q))
                            .unwrap_or_default(),
                        type_hash: ch
                            .metadata
                            .get("topic_type_hash")
                            .cloned()
                            .unwrap_or_default(),
                    });
                    me.counts.push(0);
                    me.topics.len() - 1
                });
                let topic = &mut me.topics[index];
                if topic.schema_text.is_empty() {
                    topic.schema_text = ch.schema_text.clone();
                }
                local.insert(*id, index);
            }
            for (channel, log, publish, data) in content.messages {
                let Some(&topic) = local.get(&channel) else {
                    continue;
                };
                me.counts[topic] += 1;
                me.messages.push(Stored {
                    topic,
                    log,
                    publish,
                    data,
                });
            }
        }
        me.messages.sort_by_key(|m| m.log);
        let found = me.messages.len() as u64;
        match &meta {
            Some(meta) if meta.message_count != found => {
                me.warnings.push(ReadWarning::CountMismatch {
                    metadata: meta.message_count,
                    found,
                });
            }
            Some(_) => {}
            None => {
                // Describe the bag from what was found.
                me.metadata.message_count = found;
                if let (Some(first), Some(last)) = (me.messages.first(), me.messages.last()) {
                    me.metadata.starting_time_ns = first.log;
                    me.metadata.duration_ns = last.log - first.log;
                }
                me.metadata.relative_file_paths = files
                    .iter()
                    .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect();
                me.metadata.topics_with_message_count = me
                    .topics
                    .iter()
                    .zip(&me.counts)
                    .map(|(t, &c)| TopicWithCount {
                        topic_metadata: TopicMetadata {
                            name: t.name.clone(),
                            type_name: t.type_name.clone(),
                            serialization_format: "cdr".into(),
                            offered_qos_profiles: t.qos.clone(),
                            type_description_hash: t.type_hash.clone(),
                        },
                        message_count: c,
                    })
                    .collect();
            }
        }
        Ok(me)
    }

    /// The path given to [`Self::open`].
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The bag's metadata (from metadata.yaml, or reconstructed if there is none).
    pub fn metadata(&self) -> &BagMetadata {
        &self.metadata
    }

    /// The topics, with schema text from storage where a file had their channel.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// One topic by name, or [`Error::UnknownTopic`].
    pub fn topic(&self, name: &str) -> Result<&TopicInfo> {
        self.index_of(name).map(|i| &self.topics[i])
    }

    /// Messages found in storage on a topic, or [`Error::UnknownTopic`].
    pub fn message_count(&self, topic: &str) -> Result<u64> {
        self.index_of(topic).map(|i| self.counts[i])
    }

    /// Problems worked around while opening (truncated last file, unfinished file, ...).
    pub fn warnings(&self) -> &[ReadWarning] {
        &self.warnings
    }

    /// All messages in log-time order.
    pub fn messages(&self) -> impl Iterator<Item = BagMessage<'_>> + '_ {
        self.messages.iter().map(|m| self.view(m))
    }

    /// The messages on the given topics in log-time order; an unknown topic is an error.
    pub fn messages_on(
        &self,
        topics: &[&str],
    ) -> Result<impl Iterator<Item = BagMessage<'_>> + '_> {
        let wanted = topics
            .iter()
            .map(|t| self.index_of(t))
            .collect::<Result<Vec<_>>>()?;
        Ok(self
            .messages
            .iter()
            .filter(move |m| wanted.contains(&m.topic))
            .map(|m| self.view(m)))
    }

    fn view<'a>(&'a self, m: &'a Stored) -> BagMessage<'a> {
        let t = &self.topics[m.topic];
        BagMessage {
            topic: &t.name,
            type_name: &t.type_name,
            log_time_ns: m.log,
            publish_time_ns: m.publish,
            data: &m.data,
        }
    }

    fn index_of(&self, name: &str) -> Result<usize> {
        self.topics
            .iter()
            .position(|t| t.name == name)
            .ok_or_else(|| Error::UnknownTopic {
                topic: name.to_owned(),
                known: self.topics.iter().map(|t| t.name.clone()).collect(),
            })
    }
}

/// `<stem>_<n>.mcap` sorts by n.
fn split_index(p: &Path) -> (u64, PathBuf) {
    let n = p
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(|s| s.rsplit('_').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(u64::MAX);
    (n, p.to_owned())
}

fn read_metadata(dir: &Path) -> Result<(BagMetadata, Vec<PathBuf>)> {
    let file = dir.join(METADATA_FILE);
    let text = std::fs::read_to_string(&file).map_err(io_err("read", &file))?;
    let meta = BagMetadata::from_yaml(&text, &file)?;
    if meta.storage_identifier != "mcap" {
        return Err(Error::Unsupported {
            path: dir.to_owned(),
            what: "storage",
            value: meta.storage_identifier,
        });
    }
    let mode = meta.compression_mode.to_ascii_lowercase();
    if !(mode.is_empty() || mode == "none") {
        return Err(Error::Unsupported {
            path: dir.to_owned(),
            what: "compression mode",
            value: meta.compression_mode,
        });
    }
    if let Some(t) = meta
        .topics_with_message_count
        .iter()
        .find(|t| t.topic_metadata.serialization_format != "cdr")
    {
        return Err(Error::Unsupported {
            path: dir.to_owned(),
            what: "serialization format",
            value: t.topic_metadata.serialization_format.clone(),
        });
    }
    let files = meta
        .relative_file_paths
        .iter()
        .map(|p| {
            // Like rosbag2 and rosbags: the file name, relative to the bag directory.
            let name = Path::new(p)
                .file_name()
                .map(PathBuf::from)
                .unwrap_or_else(|| p.into());
            dir.join(name)
        })
        .collect::<Vec<_>>();
    if let Some(missing) = files.iter().find(|f| !f.is_file()) {
        return Err(Error::NotABag {
            path: dir.to_owned(),
            reason: format!(
                "storage file {} listed in metadata.yaml is missing",
                missing.display()
            ),
        });
    }
    Ok((meta, files))
}

/// Reads every record up to the data end (or the damage).
fn read_file(bytes: &[u8]) -> FileContent {
    let mut out = FileContent {
        channels: BTreeMap::new(),
        messages: Vec::new(),
        damage: None,
        finished: false,
    };
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        out.damage = Some("not an MCAP file (no magic bytes)".into());
        return out;
    }
    out.finished = mcap::read::footer(bytes).is_ok_and(|f| f.summary_start != 0);
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut pending_channels: Vec<mcap::records::Channel> = Vec::new();
    let mut reached_end = false;
    let handle = |rec: Record<'_>,
                  schemas: &mut BTreeMap<u16, (String, String)>,
                  channels: &mut Vec<mcap::records::Channel>,
                  out: &mut FileContent| {
        match rec {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (header.name, String::from_utf8_lossy(&data).into_owned()),
                );
            }
            Record::Channel(c) => channels.push(c),
            Record::Message { header, data } => out.messages.push((
                header.channel_id,
                header.log_time,
                header.publish_time,
                data.into_owned(),
            )),
            _ => {}
        }
    };
    let records = match LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into()) {
        Ok(r) => r,
        Err(e) => {
            out.damage = Some(e.to_string());
            return out;
        }
    };
    for rec in records {
        match rec {
            Ok(Record::Chunk { header, data }) => {
                let reader = match ChunkReader::new(header, &data) {
                    Ok(r) => r,
                    Err(e) => {
                        out.damage = Some(e.to_string());
                        break;
                    }
                };
                // Decode the whole chunk before keeping any of it: a damaged chunk is dropped.
                let records: std::result::Result<Vec<_>, _> = reader.collect();
                match records {
                    Ok(records) => {
                        for r in records {
                            handle(r, &mut schemas, &mut pending_channels, &mut out);
                        }
                    }
                    Err(e) => {
                        out.damage = Some(format!("bad chunk: {e}"));
                        break;
                    }
                }
            }
            Ok(Record::DataEnd(_)) | Ok(Record::Footer(_)) => {
                reached_end = true;
                break;
            }
            Ok(r) => handle(r, &mut schemas, &mut pending_channels, &mut out),
            Err(e) => {
                out.damage = Some(e.to_string());
                break;
            }
        }
    }
    if !reached_end && out.damage.is_none() {
        out.damage = Some("file ends before its data end record".into());
    }
    for c in pending_channels {
        let (type_name, schema_text) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
        out.channels.insert(
            c.id,
            ChannelInfo {
                topic: c.topic,
                type_name,
                schema_text,
                encoding: c.message_encoding,
                metadata: c.metadata,
            },
        );
    }
    out
}
