#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
mod metadata;
mod qos;
mod reader;
mod sink;
mod writer;
mod yaml;

pub use error::{Error, Result};
pub use metadata::{
    BagMetadata, FileInformation, TopicMetadata, TopicWithCount, METADATA_FILE, METADATA_VERSION,
};
pub use qos::{
    qos_profiles_from_yaml, qos_profiles_to_yaml, Durability, History, Liveliness, QosDuration,
    QosProfile, Reliability,
};
pub use reader::{BagMessage, BagReader, ReadWarning};
pub use writer::{BagWriter, Compression, TopicInfo, WriterOptions};
