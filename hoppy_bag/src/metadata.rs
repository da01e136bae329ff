//! `metadata.yaml`: the rosbag2 bag description, written as ROS 2 Jazzy writes it (version 9).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::qos::{qos_profiles_from_node, QosProfile};
use crate::yaml::{scalar, Node};
use crate::{Error, Result};

/// The metadata version ROS 2 Jazzy writes (QoS as YAML sequences with policy names).
pub const METADATA_VERSION: u32 = 9;

/// The file name of the bag description inside a bag directory.
pub const METADATA_FILE: &str = "metadata.yaml";

/// A topic as described in `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicMetadata {
    /// Topic name, e.g. `/joint_states`.
    pub name: String,
    /// Message type, e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// Serialization format; always `cdr` here.
    pub serialization_format: String,
    /// The QoS profiles the publishers offered.
    pub offered_qos_profiles: Vec<QosProfile>,
    /// The type's RIHS01 hash, or empty if unknown.
    pub type_description_hash: String,
}

/// A topic with its message count.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicWithCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Messages recorded on it.
    pub message_count: u64,
}

/// One storage file of the bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileInformation {
    /// File name relative to the bag directory.
    pub path: String,
    /// Log time of its first message, ns.
    pub starting_time_ns: u64,
    /// Last minus first log time, ns.
    pub duration_ns: u64,
    /// Messages in the file.
    pub message_count: u64,
}

/// The content of `metadata.yaml` (`rosbag2_bagfile_information`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMetadata {
    /// Metadata format version ([`METADATA_VERSION`] when written here).
    pub version: u32,
    /// Storage plugin, `mcap`.
    pub storage_identifier: String,
    /// Last minus first log time over the bag, ns.
    pub duration_ns: u64,
    /// First log time, ns since the epoch (or of the sim clock). `i64::MAX` for an empty bag,
    /// as rosbag2 writes it.
    pub starting_time_ns: u64,
    /// Messages in the bag.
    pub message_count: u64,
    /// Topics in the order they were added.
    pub topics_with_message_count: Vec<TopicWithCount>,
    /// Bag-level compression format; empty (MCAP compresses chunks itself).
    pub compression_format: String,
    /// Bag-level compression mode; empty.
    pub compression_mode: String,
    /// The storage files, in order.
    pub relative_file_paths: Vec<String>,
    /// Per-file statistics.
    pub files: Vec<FileInformation>,
    /// Free key/value pairs.
    pub custom_data: BTreeMap<String, String>,
    /// ROS distribution, `jazzy`.
    pub ros_distro: String,
}

impl Default for BagMetadata {
    fn default() -> Self {
        Self {
            version: METADATA_VERSION,
            storage_identifier: "mcap".to_owned(),
            duration_ns: 0,
            starting_time_ns: i64::MAX as u64,
            message_count: 0,
            topics_with_message_count: Vec::new(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: Vec::new(),
            files: Vec::new(),
            custom_data: BTreeMap::new(),
            ros_distro: "jazzy".to_owned(),
        }
    }
}

impl BagMetadata {
    /// The YAML text of `metadata.yaml`, laid out like yaml-cpp's output in rosbag2.
    ///
    /// # Examples
    /// ```
    /// let meta = hoppy_bag::BagMetadata::default();
    /// let text = meta.to_yaml();
    /// assert!(text.starts_with("rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"));
    /// assert_eq!(hoppy_bag::BagMetadata::from_yaml(&text, "metadata.yaml".as_ref()).unwrap(), meta);
    /// ```
    pub fn to_yaml(&self) -> String {
        let mut o = String::with_capacity(2048);
        let _ = writeln!(o, "rosbag2_bagfile_information:");
        let _ = writeln!(o, "  version: {}", self.version);
        let _ = writeln!(
            o,
            "  storage_identifier: {}",
            scalar(&self.storage_identifier)
        );
        let _ = writeln!(o, "  duration:\n    nanoseconds: {}", self.duration_ns);
        let _ = writeln!(
            o,
            "  starting_time:\n    nanoseconds_since_epoch: {}",
            self.starting_time_ns
        );
        let _ = writeln!(o, "  message_count: {}", self.message_count);
        if self.topics_with_message_count.is_empty() {
            let _ = writeln!(o, "  topics_with_message_count: []");
        } else {
            let _ = writeln!(o, "  topics_with_message_count:");
            for t in &self.topics_with_message_count {
                let m = &t.topic_metadata;
                let _ = writeln!(o, "    - topic_metadata:");
                let _ = writeln!(o, "        name: {}", scalar(&m.name));
                let _ = writeln!(o, "        type: {}", scalar(&m.type_name));
                let _ = writeln!(
                    o,
                    "        serialization_format: {}",
                    scalar(&m.serialization_format)
                );
                if m.offered_qos_profiles.is_empty() {
                    let _ = writeln!(o, "        offered_qos_profiles: []");
                } else {
                    let _ = writeln!(o, "        offered_qos_profiles:");
                    for q in &m.offered_qos_profiles {
                        q.write_yaml_item(&mut o, 10);
                    }
                }
                let _ = writeln!(
                    o,
                    "        type_description_hash: {}",
                    scalar(&m.type_description_hash)
                );
                let _ = writeln!(o, "      message_count: {}", t.message_count);
            }
        }
        let _ = writeln!(
            o,
            "  compression_format: {}",
            scalar(&self.compression_format)
        );
        let _ = writeln!(o, "  compression_mode: {}", scalar(&self.compression_mode));
        if self.relative_file_paths.is_empty() {
            let _ = writeln!(o, "  relative_file_paths: []");
        } else {
            let _ = writeln!(o, "  relative_file_paths:");
            for p in &self.relative_file_paths {
                let _ = writeln!(o, "    - {}", scalar(p));
            }
        }
        if self.files.is_empty() {
            let _ = writeln!(o, "  files: []");
        } else {
            let _ = writeln!(o, "  files:");
            for f in &self.files {
                let _ = writeln!(o, "    - path: {}", scalar(&f.path));
                let _ = writeln!(
                    o,
                    "      starting_time:\n        nanoseconds_since_epoch: {}",
                    f.starting_time_ns
                );
                let _ = writeln!(o, "      duration:\n        nanoseconds: {}", f.duration_ns);
                let _ = writeln!(o, "      message_count: {}", f.message_count);
            }
        }
        if self.custom_data.is_empty() {
            let _ = writeln!(o, "  custom_data: ~");
        } else {
            let _ = writeln!(o, "  custom_data:");
            for (k, v) in &self.custom_data {
                let _ = writeln!(o, "    {}: {}", scalar(k), scalar(v));
            }
        }
        let _ = writeln!(o, "  ros_distro: {}", scalar(&self.ros_distro));
        o
    }

    /// Parses `metadata.yaml` text (any rosbag2 version up to 9). `path` only labels errors.
    pub fn from_yaml(text: &str, path: &Path) -> Result<Self> {
        let bad = |reason: String| Error::BadMetadata {
            path: path.to_owned(),
            reason,
        };
        let value: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| bad(format!("not YAML: {e}")))?;
        let root = Node::from(value);
        let info = root
            .as_mapping()
            .and_then(|m| m.get("rosbag2_bagfile_information"))
            .and_then(Node::as_mapping)
            .ok_or_else(|| bad("no rosbag2_bagfile_information mapping".into()))?;
        let get = |key: &str| info.get(key);
        let req_u64 = |key: &str| -> Result<u64> {
            get(key)
                .and_then(Node::as_u64)
                .ok_or_else(|| bad(format!("missing or non-integer `{key}`")))
        };
        let nested_u64 = |node: Option<&Node>, key: &str| -> Option<u64> {
            node?.as_mapping()?.get(key)?.as_u64()
        };
        let text_of = |node: Option<&Node>| node.and_then(Node::as_text).unwrap_or_default();

        let version =
            u32::try_from(req_u64("version")?).map_err(|_| bad("version out of range".into()))?;
        let storage_identifier = get("storage_identifier")
            .and_then(Node::as_text)
            .ok_or_else(|| bad("missing `storage_identifier`".into()))?;
        let relative_file_paths = match get("relative_file_paths") {
            Some(Node::Sequence(items)) => items
                .iter()
                .map(|n| {
                    n.as_text()
                        .ok_or_else(|| bad("non-string file path".into()))
                })
                .collect::<Result<Vec<_>>>()?,
            Some(Node::Null) | None => Vec::new(),
            Some(_) => return Err(bad("`relative_file_paths` is not a list".into())),
        };
        let mut topics = Vec::new();
        match get("topics_with_message_count") {
            Some(Node::Sequence(items)) => {
                for item in items {
                    let map = item
                        .as_mapping()
                        .ok_or_else(|| bad("topic entry is not a mapping".into()))?;
                    let tm = map
                        .get("topic_metadata")
                        .and_then(Node::as_mapping)
                        .ok_or_else(|| bad("topic entry without topic_metadata".into()))?;
                    let name = tm
                        .get("name")
                        .and_then(Node::as_text)
                        .ok_or_else(|| bad("topic without name".into()))?;
                    let type_name = tm
                        .get("type")
                        .and_then(Node::as_text)
                        .ok_or_else(|| bad(format!("topic {name} without type")))?;
                    let qos = match tm.get("offered_qos_profiles") {
                        None => Vec::new(),
                        Some(n) => qos_profiles_from_node(n).ok_or_else(|| {
                            bad(format!("topic {name}: bad offered_qos_profiles"))
                        })?,
                    };
                    topics.push(TopicWithCount {
                        topic_metadata: TopicMetadata {
                            serialization_format: text_of(tm.get("serialization_format")),
                            offered_qos_profiles: qos,
                            type_description_hash: text_of(tm.get("type_description_hash")),
                            name,
                            type_name,
                        },
                        message_count: map.get("message_count").and_then(Node::as_u64).unwrap_or(0),
                    });
                }
            }
            Some(Node::Null) | None => {}
            Some(_) => return Err(bad("`topics_with_message_count` is not a list".into())),
        }
        let mut files = Vec::new();
        if let Some(Node::Sequence(items)) = get("files") {
            for item in items {
                let map = item
                    .as_mapping()
                    .ok_or_else(|| bad("file entry is not a mapping".into()))?;
                files.push(FileInformation {
                    path: text_of(map.get("path")),
                    starting_time_ns: nested_u64(
                        map.get("starting_time"),
                        "nanoseconds_since_epoch",
                    )
                    .unwrap_or(0),
                    duration_ns: nested_u64(map.get("duration"), "nanoseconds").unwrap_or(0),
                    message_count: map.get("message_count").and_then(Node::as_u64).unwrap_or(0),
                });
            }
        }
        let custom_data = match get("custom_data") {
            Some(Node::Mapping(m)) => m
                .iter()
                .map(|(k, v)| (k.clone(), v.as_text().unwrap_or_default()))
                .collect(),
            _ => BTreeMap::new(),
        };
        Ok(Self {
            version,
            storage_identifier,
            duration_ns: nested_u64(get("duration"), "nanoseconds").unwrap_or(0),
            starting_time_ns: get("starting_time")
                .and_then(Node::as_mapping)
                .and_then(|m| m.get("nanoseconds_since_epoch"))
                .and_then(|n| n.as_u64().or_else(|| n.as_i64().map(|v| v.max(0) as u64)))
                .unwrap_or(0),
            message_count: req_u64("message_count").unwrap_or(0),
            topics_with_message_count: topics,
            compression_format: text_of(get("compression_format")),
            compression_mode: text_of(get("compression_mode")),
            relative_file_paths,
            files,
            custom_data,
            ros_distro: text_of(get("ros_distro")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A metadata.yaml as `ros2 bag record` (Jazzy, MCAP) writes it.
    const JAZZY: &str = r#"
rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 5006482935
  starting_time:
    nanoseconds_since_epoch: 1717161546419441869
  message_count: 51
  topics_with_message_count:
    - topic_metadata:
        name: /chatter
        type: std_msgs/msg/String
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
      message_count: 51
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - rosbag2_2024_05_31-15_19_06_0.mcap
  files:
    - path: rosbag2_2024_05_31-15_19_06_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1717161546419441869
      duration:
        nanoseconds: 5006482935
      message_count: 51
  custom_data: ~
  ros_distro: jazzy
"#;

    #[test]
    fn parses_a_jazzy_file_and_writes_it_back_identically() {
        let meta = BagMetadata::from_yaml(JAZZY, Path::new("m.yaml")).expect("parses");
        assert_eq!(meta.message_count, 51);
        assert_eq!(
            meta.topics_with_message_count[0]
                .topic_metadata
                .offered_qos_profiles,
            vec![QosProfile::default()]
        );
        assert_eq!(meta.files[0].duration_ns, 5_006_482_935);
        assert_eq!(meta.to_yaml(), JAZZY.trim_start());
    }

    #[test]
    fn old_versions_with_string_qos_parse() {
        let text = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  duration: {nanoseconds: 3}\n  starting_time: {nanoseconds_since_epoch: 9}\n  message_count: 2\n  topics_with_message_count:\n    - topic_metadata:\n        name: /a\n        type: std_msgs/msg/String\n        serialization_format: cdr\n        offered_qos_profiles: \"- history: 3\\n  depth: 0\\n  reliability: 1\\n  durability: 2\\n  deadline:\\n    sec: 2147483647\\n    nsec: 4294967295\\n  lifespan:\\n    sec: 2147483647\\n    nsec: 4294967295\\n  liveliness: 1\\n  liveliness_lease_duration:\\n    sec: 2147483647\\n    nsec: 4294967295\\n  avoid_ros_namespace_conventions: false\"\n      message_count: 2\n  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - a_0.db3\n";
        let meta = BagMetadata::from_yaml(text, Path::new("m.yaml")).expect("parses");
        assert_eq!(meta.version, 5);
        let q = &meta.topics_with_message_count[0]
            .topic_metadata
            .offered_qos_profiles[0];
        assert_eq!(q.reliability, crate::Reliability::Reliable);
        assert_eq!(meta.relative_file_paths, vec!["a_0.db3".to_owned()]);
    }

    #[test]
    fn garbage_is_a_clear_error() {
        let err = BagMetadata::from_yaml("hello: [1, 2", Path::new("x/metadata.yaml")).unwrap_err();
        assert!(matches!(err, Error::BadMetadata { .. }), "{err}");
        let err = BagMetadata::from_yaml("other: 1\n", Path::new("x/metadata.yaml")).unwrap_err();
        assert!(
            err.to_string().contains("rosbag2_bagfile_information"),
            "{err}"
        );
    }

    #[test]
    fn custom_data_round_trips() {
        let mut meta = BagMetadata::default();
        meta.custom_data
            .insert("controller".into(), "reference: 15 hops".into());
        meta.custom_data.insert("empty".into(), String::new());
        let back = BagMetadata::from_yaml(&meta.to_yaml(), Path::new("m")).expect("parses");
        assert_eq!(back, meta);
    }
}
