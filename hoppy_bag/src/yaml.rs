//! A small YAML tree for reading metadata, and the scalar quoting used when writing it the
//! way yaml-cpp (rosbag2's emitter) does.

use std::collections::BTreeMap;

/// A parsed YAML value with string-keyed mappings (what rosbag2 metadata uses).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Node {
    Null,
    Bool(bool),
    Number(serde_yaml::Number),
    String(String),
    Sequence(Vec<Node>),
    Mapping(BTreeMap<String, Node>),
}

impl From<serde_yaml::Value> for Node {
    fn from(value: serde_yaml::Value) -> Self {
        use serde_yaml::Value as V;
        match value {
            V::Null => Node::Null,
            V::Bool(b) => Node::Bool(b),
            V::Number(n) => Node::Number(n),
            V::String(s) => Node::String(s),
            V::Sequence(items) => Node::Sequence(items.into_iter().map(Node::from).collect()),
            V::Mapping(map) => Node::Mapping(
                map.into_iter()
                    .filter_map(|(k, v)| {
                        let key = match k {
                            V::String(s) => s,
                            V::Number(n) => n.to_string(),
                            V::Bool(b) => b.to_string(),
                            _ => return None,
                        };
                        Some((key, Node::from(v)))
                    })
                    .collect(),
            ),
            V::Tagged(tagged) => Node::from(tagged.value),
        }
    }
}

impl Node {
    pub(crate) fn as_mapping(&self) -> Option<&BTreeMap<String, Node>> {
        match self {
            Node::Mapping(m) => Some(m),
            _ => None,
        }
    }

    pub(crate) fn as_u64(&self) -> Option<u64> {
        match self {
            Node::Number(n) => n.as_u64(),
            Node::String(s) => s.trim().parse().ok(),
            _ => None,
        }
    }

    pub(crate) fn as_i64(&self) -> Option<i64> {
        match self {
            Node::Number(n) => n.as_i64(),
            Node::String(s) => s.trim().parse().ok(),
            _ => None,
        }
    }

    /// A scalar as text (numbers and booleans too); `None` for null and collections.
    pub(crate) fn as_text(&self) -> Option<String> {
        match self {
            Node::String(s) => Some(s.clone()),
            Node::Number(n) => Some(n.to_string()),
            Node::Bool(b) => Some(b.to_string()),
            _ => None,
        }
    }
}

/// A scalar string as yaml-cpp emits it: plain when that reads back as the same string,
/// otherwise double-quoted with escapes.
pub(crate) fn scalar(s: &str) -> String {
    if is_plain_safe(s) {
        return s.to_owned();
    }
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn is_plain_safe(s: &str) -> bool {
    let Some(first) = s.chars().next() else {
        return false;
    };
    let lower = s.to_ascii_lowercase();
    let keyword = matches!(
        lower.as_str(),
        "~" | "null" | "true" | "false" | "yes" | "no" | "on" | "off" | "y" | "n"
    );
    let number_like = first.is_ascii_digit() || first == '-' || first == '+' || first == '.';
    !keyword
        && !number_like
        && (first.is_ascii_alphabetic() || first == '_' || first == '/')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn plain_and_quoted() {
        assert_eq!(scalar("/joint_states"), "/joint_states");
        assert_eq!(
            scalar("sensor_msgs/msg/JointState"),
            "sensor_msgs/msg/JointState"
        );
        assert_eq!(scalar(""), "\"\"");
        assert_eq!(scalar("true"), "\"true\"");
        assert_eq!(scalar("12"), "\"12\"");
        assert_eq!(scalar("a: b"), "\"a: b\"");
    }

    proptest! {
        #[test]
        fn quoted_scalars_read_back(s in "\\PC*") {
            let doc = format!("key: {}\n", scalar(&s));
            let v: serde_yaml::Value = serde_yaml::from_str(&doc).expect("valid yaml");
            prop_assert_eq!(v["key"].as_str(), Some(s.as_str()));
        }
    }
}
