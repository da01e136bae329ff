//! ROS 2 parameter files (`--params-file`), as rcl_yaml_param_parser reads them.
//!
//! ```yaml
//! /**:                       # every node
//!   ros__parameters:
//!     use_sim_time: true
//! hoppy_controller_node:     # a node in the root namespace (same as /hoppy_controller_node)
//!   ros__parameters:
//!     stance:
//!       duration: 0.12       # nested keys join with dots: stance.duration
//! /robot/*:                  # `*` one namespace token or name, `**` any number
//!   ros__parameters:
//!     rate: 1000
//! robot:                     # nested namespaces
//!   sim:
//!     ros__parameters:
//!       seed: 7
//! ```
//!
//! ```
//! use hoppy_ros::params_file::ParamsFile;
//! use hoppy_ros::ParamValue;
//! let f = ParamsFile::parse("/**:\n  ros__parameters:\n    a: 1\nsim:\n  ros__parameters:\n    a: 2\n    g:\n      kp: 0.5\n")?;
//! assert_eq!(f.for_node("/sim"), [("a".to_string(), ParamValue::Integer(1)),
//!                                  ("a".to_string(), ParamValue::Integer(2)),
//!                                  ("g.kp".to_string(), ParamValue::Double(0.5))]);
//! assert_eq!(f.for_node("/other").len(), 1);
//! # Ok::<(), String>(())
//! ```

use std::path::Path;

use serde_yaml::Value;

use crate::param_value::ParamValue;
use crate::{Result, RosError};

const PARAMS_KEY: &str = "ros__parameters";

/// One `node: ros__parameters:` block.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParams {
    /// Node name pattern, absolute (`/**`, `/robot/sim`).
    pub pattern: String,
    /// Parameters in file order.
    pub params: Vec<(String, ParamValue)>,
}

/// A parsed parameters file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamsFile {
    /// Blocks in file order.
    pub blocks: Vec<NodeParams>,
}

fn key_str(k: &Value) -> std::result::Result<String, String> {
    match k {
        Value::String(s) => Ok(s.clone()),
        Value::Number(n) => Ok(n.to_string()),
        Value::Bool(b) => Ok(b.to_string()),
        other => Err(format!("unsupported key {other:?}")),
    }
}

fn collect_params(
    prefix: &str,
    value: &Value,
    out: &mut Vec<(String, ParamValue)>,
) -> std::result::Result<(), String> {
    let Value::Mapping(map) = value else {
        return Err(format!("`{PARAMS_KEY}` must be a mapping"));
    };
    for (k, v) in map {
        let k = key_str(k)?;
        let name = if prefix.is_empty() {
            k
        } else {
            format!("{prefix}.{k}")
        };
        if let Value::Mapping(_) = v {
            collect_params(&name, v, out)?;
        } else {
            let value = ParamValue::from_yaml(v).map_err(|e| format!("parameter {name}: {e}"))?;
            out.push((name, value));
        }
    }
    Ok(())
}

fn walk(path: &str, value: &Value, out: &mut ParamsFile) -> std::result::Result<(), String> {
    let Value::Mapping(map) = value else {
        return Err(format!("under `{path}`: expected a mapping of node names"));
    };
    for (k, v) in map {
        let k = key_str(k)?;
        if k == PARAMS_KEY {
            if path.is_empty() {
                return Err(format!("`{PARAMS_KEY}` needs a node name above it"));
            }
            let mut params = Vec::new();
            collect_params("", v, &mut params)?;
            out.blocks.push(NodeParams {
                pattern: format!("/{}", path.trim_start_matches('/')),
                params,
            });
        } else {
            let k = k.trim_matches('/');
            let sub = if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}/{k}")
            };
            walk(&sub, v, out)?;
        }
    }
    Ok(())
}

/// Whether node name pattern `pattern` (tokens, `*` one token, `**` any number) matches the
/// fully qualified node name `fqn`.
pub fn node_matches(pattern: &str, fqn: &str) -> bool {
    fn tokens(s: &str) -> Vec<&str> {
        s.split('/').filter(|t| !t.is_empty()).collect()
    }
    fn matches(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => matches(&p[1..], n) || (!n.is_empty() && matches(p, &n[1..])),
            (Some(&"*"), Some(_)) => matches(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => matches(&p[1..], &n[1..]),
            _ => false,
        }
    }
    matches(&tokens(pattern), &tokens(fqn))
}

impl ParamsFile {
    /// Parses file text; errors say what is wrong where.
    pub fn parse(text: &str) -> std::result::Result<ParamsFile, String> {
        let root: Value = serde_yaml::from_str(text).map_err(|e| e.to_string())?;
        let mut out = ParamsFile::default();
        if root.is_null() {
            return Ok(out);
        }
        walk("", &root, &mut out)?;
        Ok(out)
    }

    /// Reads and parses a file.
    pub fn load(path: &Path) -> Result<ParamsFile> {
        let text = std::fs::read_to_string(path).map_err(|e| RosError::ParamsFile {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::parse(&text).map_err(|reason| RosError::ParamsFile {
            path: path.to_path_buf(),
            reason,
        })
    }

    /// The parameters for node `fqn`, from every matching block, in file order (later ones
    /// override earlier ones when applied in order).
    pub fn for_node(&self, fqn: &str) -> Vec<(String, ParamValue)> {
        self.blocks
            .iter()
            .filter(|b| node_matches(&b.pattern, fqn))
            .flat_map(|b| b.params.iter().cloned())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(node_matches("/**", "/a/b/c"));
        assert!(node_matches("/**", "/c"));
        assert!(node_matches("/**/c", "/c"));
        assert!(node_matches("/**/c", "/a/b/c"));
        assert!(node_matches("/a/*", "/a/c"));
        assert!(!node_matches("/a/*", "/a/b/c"));
        assert!(!node_matches("/*", "/a/c"));
        assert!(node_matches("c", "/c"));
        assert!(!node_matches("/a/c", "/c"));
    }

    #[test]
    fn nested_namespaces_and_names() {
        let f = ParamsFile::parse(
            "robot:\n  sim:\n    ros__parameters:\n      seed: 7\n      arr: [1.5, 2.0]\n\
             /robot/ctl:\n  ros__parameters:\n    name: x\n",
        )
        .unwrap();
        assert_eq!(f.blocks[0].pattern, "/robot/sim");
        assert_eq!(
            f.for_node("/robot/sim"),
            [
                ("seed".to_string(), ParamValue::Integer(7)),
                ("arr".to_string(), ParamValue::DoubleArray(vec![1.5, 2.0]))
            ]
        );
        assert_eq!(f.for_node("/robot/ctl").len(), 1);
        assert!(f.for_node("/sim").is_empty());
    }

    #[test]
    fn malformed_files_are_errors() {
        for bad in [
            "ros__parameters:\n  a: 1\n",
            "n:\n  ros__parameters: 3\n",
            "n:\n  ros__parameters:\n    a: [1, x]\n",
            "n:\n  ros__parameters:\n    a: ~\n",
            "n: [1\n",
        ] {
            assert!(ParamsFile::parse(bad).is_err(), "{bad}");
        }
    }
}
