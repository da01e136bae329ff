//! ROS 2 names: validation, expansion (`~`, relative names) and remapping, following
//! <https://design.ros2.org/articles/topic_and_service_names.html> and rcl's remap rules.
//!
//! ```
//! use hoppy_ros::names::NodeNames;
//! use hoppy_ros::args::RosArgs;
//! let args = RosArgs::parse(["p", "--ros-args", "-r", "__ns:=/robot", "-r", "js:=/joint_states"])?;
//! let names = NodeNames::new("sim", "/", &args.remaps)?;
//! assert_eq!(names.fully_qualified(), "/robot/sim");
//! assert_eq!(names.resolve_topic("js")?, "/joint_states");
//! assert_eq!(names.resolve_topic("contact")?, "/robot/contact");
//! assert_eq!(names.resolve_topic("~/status")?, "/robot/sim/status");
//! # Ok::<(), hoppy_ros::RosError>(())
//! ```

use crate::args::{Remap, RemapKind};
use crate::{Result, RosError};

fn invalid(name: &str, reason: impl Into<String>) -> RosError {
    RosError::InvalidName {
        name: name.to_string(),
        reason: reason.into(),
    }
}

fn is_token(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.contains("__")
}

/// A node base name: `[A-Za-z_][A-Za-z0-9_]*`, no `__`.
pub fn is_valid_base_name(s: &str) -> bool {
    is_token(s)
}

/// A parameter name: dot- or slash-separated tokens.
pub fn is_valid_param_name(s: &str) -> bool {
    !s.is_empty()
        && s.split(['.', '/'])
            .all(|t| !t.is_empty() && !t.starts_with(|c: char| c.is_ascii_digit()))
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '/')
}

/// Makes a namespace absolute (`robot` becomes `/robot`), as rcl does for `__ns`.
pub fn absolute_namespace(ns: &str) -> String {
    if ns.starts_with('/') {
        ns.to_string()
    } else {
        format!("/{ns}")
    }
}

/// Validates an absolute namespace (`/` or `/a/b`).
pub fn validate_namespace(ns: &str) -> Result<()> {
    if ns == "/" {
        return Ok(());
    }
    let rest = ns
        .strip_prefix('/')
        .ok_or_else(|| invalid(ns, "a namespace must be absolute"))?;
    if rest.ends_with('/') {
        return Err(invalid(ns, "a namespace must not end with `/`"));
    }
    match rest.split('/').find(|t| !is_token(t)) {
        Some(bad) => Err(invalid(ns, format!("bad token `{bad}`"))),
        None => Ok(()),
    }
}

/// Validates a topic name as written (absolute, relative or `~`-prefixed).
pub fn validate_topic_pattern(name: &str) -> Result<()> {
    if name.is_empty() {
        return Err(invalid(name, "empty"));
    }
    let rest = name
        .strip_prefix("~/")
        .or_else(|| name.strip_prefix('/'))
        .unwrap_or(if name == "~" { "" } else { name });
    if rest.is_empty() {
        return if name == "~" {
            Ok(())
        } else {
            Err(invalid(name, "no name after the prefix"))
        };
    }
    if rest.ends_with('/') {
        return Err(invalid(name, "must not end with `/`"));
    }
    match rest
        .split('/')
        .find(|t| !(is_token(t) || (t.starts_with('{') && t.ends_with('}'))))
    {
        Some(bad) => Err(invalid(name, format!("bad token `{bad}`"))),
        None => Ok(()),
    }
}

/// A node's final name and namespace (after `__node` / `__ns` remaps) and its topic remaps.
#[derive(Debug, Clone)]
pub struct NodeNames {
    base: String,
    namespace: String,
    rules: Vec<Remap>,
}

impl NodeNames {
    /// Applies `__node` and `__ns` rules (the first matching rule wins, node-prefixed rules
    /// only for this node's given base name) and keeps the topic rules for later.
    pub fn new(base: &str, namespace: &str, remaps: &[Remap]) -> Result<NodeNames> {
        if !is_valid_base_name(base) {
            return Err(invalid(base, "not a valid node name"));
        }
        let applies = |r: &&Remap| r.node.as_deref().is_none_or(|n| n == base);
        let final_base = remaps
            .iter()
            .filter(applies)
            .find(|r| r.from == "__node")
            .map_or(base.to_string(), |r| r.to.clone());
        let ns = remaps
            .iter()
            .filter(applies)
            .find(|r| r.from == "__ns")
            .map_or(absolute_namespace(namespace), |r| absolute_namespace(&r.to));
        validate_namespace(&ns)?;
        let rules: Vec<Remap> = remaps
            .iter()
            .filter(|r| r.from != "__node" && r.from != "__ns")
            .cloned()
            .collect();
        Ok(NodeNames {
            base: final_base,
            namespace: ns,
            rules,
        })
    }

    /// Final base name.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// Final namespace (absolute).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `/ns/name`.
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.base)
        } else {
            format!("{}/{}", self.namespace, self.base)
        }
    }

    /// Expands `~`, `{node}`, `{ns}` and relative names to an absolute name (no remapping).
    pub fn expand(&self, name: &str) -> Result<String> {
        validate_topic_pattern(name)?;
        let fq = self.fully_qualified();
        let ns = self.namespace.trim_end_matches('/');
        let expanded = if name == "~" {
            fq
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{fq}/{rest}")
        } else if name.starts_with('/') {
            name.to_string()
        } else {
            format!("{ns}/{name}")
        };
        let expanded = expanded
            .replace("{node}", &self.base)
            .replace("{ns}", ns.trim_start_matches('/'))
            .replace("//", "/");
        validate_topic_pattern(&expanded)?;
        if expanded.contains('{') {
            return Err(invalid(name, "unknown substitution"));
        }
        Ok(expanded)
    }

    fn resolve(&self, name: &str, kind: RemapKind) -> Result<String> {
        let expanded = self.expand(name)?;
        for rule in &self.rules {
            if rule.node.as_deref().is_some_and(|n| n != self.base) {
                continue;
            }
            if rule.kind != RemapKind::Any && rule.kind != kind {
                continue;
            }
            if self.expand(&rule.from)? == expanded {
                return self.expand(&rule.to);
            }
        }
        Ok(expanded)
    }

    /// The absolute, remapped name of a topic.
    pub fn resolve_topic(&self, name: &str) -> Result<String> {
        self.resolve(name, RemapKind::Topic)
    }

    /// The absolute, remapped name of a service.
    pub fn resolve_service(&self, name: &str) -> Result<String> {
        self.resolve(name, RemapKind::Service)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::args::RosArgs;

    fn names(args: &[&str], base: &str) -> NodeNames {
        let mut all = vec!["p", "--ros-args"];
        all.extend_from_slice(args);
        let a = RosArgs::parse(all).unwrap();
        NodeNames::new(base, "/", &a.remaps).unwrap()
    }

    #[test]
    fn node_and_namespace_remaps() {
        let n = names(
            &[
                "-r",
                "__node:=renamed",
                "-r",
                "other:__ns:=/x",
                "-r",
                "__ns:=ns",
            ],
            "sim",
        );
        assert_eq!(n.fully_qualified(), "/ns/renamed");
    }

    #[test]
    fn first_matching_rule_wins_and_prefix_restricts() {
        let n = names(
            &[
                "-r",
                "ctl:a:=/wrong",
                "-r",
                "a:=/b",
                "-r",
                "a:=/c",
                "-r",
                "rosservice://srv:=/s2",
            ],
            "sim",
        );
        assert_eq!(n.resolve_topic("a").unwrap(), "/b");
        assert_eq!(n.resolve_topic("/a").unwrap(), "/b");
        assert_eq!(n.resolve_topic("srv").unwrap(), "/srv");
        assert_eq!(n.resolve_service("srv").unwrap(), "/s2");
    }

    #[test]
    fn node_prefix_matches_the_final_name() {
        let n = names(&["-r", "__node:=s2", "-r", "s2:a:=/b"], "sim");
        assert_eq!(n.resolve_topic("a").unwrap(), "/b");
    }

    #[test]
    fn substitutions_and_private_names() {
        let n = names(&["-r", "__ns:=/r"], "sim");
        assert_eq!(n.resolve_topic("~").unwrap(), "/r/sim");
        assert_eq!(n.resolve_topic("{node}/x").unwrap(), "/r/sim/x");
        assert!(n.resolve_topic("{bogus}/x").is_err());
    }

    #[test]
    fn invalid_names_are_rejected() {
        for bad in ["", "a//b", "a/", "9a", "a b", "a__b", "/"] {
            assert!(validate_topic_pattern(bad).is_err(), "{bad:?}");
        }
        for bad in ["a", "/a/", "/9"] {
            assert!(validate_namespace(bad).is_err(), "{bad:?}");
        }
        assert!(NodeNames::new("bad-name", "/", &[]).is_err());
    }
}
