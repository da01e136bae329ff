//! The `--ros-args` command-line grammar of rcl.
//!
//! Everything between `--ros-args` and `--` (or the end) is a ROS argument; `--ros-args` may
//! appear more than once. The rest is returned to the caller (for clap).
//!
//! | flag | meaning |
//! |---|---|
//! | `-r`, `--remap [node:]from:=to` | remap a topic/service name, or `__node` / `__name` / `__ns` |
//! | `-p`, `--param [node:]name:=value` | set a parameter (value read as YAML) |
//! | `--params-file FILE` | ROS 2 parameter YAML (`node: ros__parameters: …`, `/**` wildcards) |
//! | `--log-level [logger:=]LEVEL` | `debug`, `info`, `warn`, `error`, `fatal` (any case) |
//! | `--enable-rosout-logs`, `--disable-rosout-logs` | log to `/rosout` or not |
//! | `--enable-stdout-logs`, `--disable-stdout-logs` | log to stdout or not |
//! | `--enable-external-lib-logs`, `--disable-external-lib-logs` | accepted, no effect |
//!
//! Rejected with an error naming the flag: `-e`/`--enclave` (no DDS security here),
//! `--log-config-file`, and anything else.
//!
//! ```
//! use hoppy_ros::args::RosArgs;
//! let args = ["node", "--verbose", "--ros-args", "-r", "__node:=sim", "-p", "rate:=500",
//!             "--log-level", "debug", "--", "--hops", "3"];
//! let parsed = RosArgs::parse(args)?;
//! assert_eq!(parsed.user_args, ["node", "--verbose", "--hops", "3"]);
//! assert_eq!(parsed.remaps[0].to, "sim");
//! assert_eq!(parsed.log_levels[0].level, hoppy_ros::args::LogLevel::Debug);
//! # Ok::<(), hoppy_ros::RosError>(())
//! ```

use std::path::PathBuf;

use crate::param_value::ParamValue;
use crate::{Result, RosError};

/// A remap rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node (base name), if given.
    pub node: Option<String>,
    /// What to match (`__node`, `__ns`, or a topic/service name).
    pub from: String,
    /// The replacement.
    pub to: String,
    /// Restriction from a `rostopic://` / `rosservice://` prefix.
    pub kind: RemapKind,
}

/// Which names a remap rule applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemapKind {
    /// Topics and services (no prefix).
    Any,
    /// `rostopic://`
    Topic,
    /// `rosservice://`
    Service,
}

/// A parameter assignment `[node:]name:=value` from `-p`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    /// Only for this node (base name), if given.
    pub node: Option<String>,
    /// Parameter name.
    pub name: String,
    /// Value.
    pub value: ParamValue,
}

/// Where parameters come from, in command-line order (later ones win).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p`
    Override(ParamOverride),
    /// `--params-file`
    File(PathBuf),
}

/// A log severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// debug
    Debug,
    /// info
    Info,
    /// warn
    Warn,
    /// error
    Error,
    /// fatal (shown as error by `tracing`)
    Fatal,
}

impl LogLevel {
    /// Parses `debug`, `info`, `warn`/`warning`, `error`, `fatal` (any case).
    pub fn parse(s: &str) -> Option<LogLevel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "debug" => Self::Debug,
            "info" => Self::Info,
            "warn" | "warning" => Self::Warn,
            "error" => Self::Error,
            "fatal" => Self::Fatal,
            _ => return None,
        })
    }

    /// The `tracing` level filter that shows this level and above.
    pub fn tracing_directive(self) -> &'static str {
        match self {
            Self::Debug => "debug",
            Self::Info => "info",
            Self::Warn => "warn",
            Self::Error | Self::Fatal => "error",
        }
    }

    /// The `rcl_interfaces/msg/Log` level constant.
    pub fn to_wire(self) -> u8 {
        use hoppy_msgs::rcl_interfaces::Log;
        match self {
            Self::Debug => Log::DEBUG,
            Self::Info => Log::INFO,
            Self::Warn => Log::WARN,
            Self::Error => Log::ERROR,
            Self::Fatal => Log::FATAL,
        }
    }
}

/// A `--log-level [logger:=]level` setting.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLevelSetting {
    /// The logger (node name or `tracing` target), or `None` for the default level.
    pub logger: Option<String>,
    /// The level.
    pub level: LogLevel,
}

/// Parsed command line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// Arguments outside `--ros-args … --` (program name included), for the caller.
    pub user_args: Vec<String>,
    /// Remap rules in order.
    pub remaps: Vec<Remap>,
    /// Parameter sources in order.
    pub params: Vec<ParamSource>,
    /// Log levels in order.
    pub log_levels: Vec<LogLevelSetting>,
    /// `--enable/--disable-rosout-logs` (default enabled).
    pub rosout_logs: Option<bool>,
    /// `--enable/--disable-stdout-logs` (default enabled).
    pub stdout_logs: Option<bool>,
}

fn malformed(flag: &str, value: &str, reason: impl Into<String>) -> RosError {
    RosError::MalformedArgument {
        flag: flag.to_string(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// Splits `[node:]lhs:=rhs` into (node, lhs, rhs).
fn split_rule<'a>(flag: &str, rule: &'a str) -> Result<(Option<&'a str>, &'a str, &'a str)> {
    let (lhs, rhs) = rule
        .split_once(":=")
        .ok_or_else(|| malformed(flag, rule, "expected `from:=to`"))?;
    // A node prefix is `name:` before the left side; `rostopic://x` has `:` too.
    let (node, lhs) = match lhs.split_once(':') {
        Some((node, rest)) if !rest.starts_with("//") => (Some(node), rest),
        _ => (None, lhs),
    };
    if lhs.is_empty() {
        return Err(malformed(flag, rule, "empty left-hand side"));
    }
    if let Some(n) = node {
        if !crate::names::is_valid_base_name(n) {
            return Err(malformed(flag, rule, format!("bad node name `{n}`")));
        }
    }
    Ok((node, lhs, rhs))
}

impl RosArgs {
    /// Parses a full command line (program name first, as `std::env::args()` gives it).
    pub fn parse<I, S>(args: I) -> Result<RosArgs>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut iter = args.into_iter().map(Into::into);
        while let Some(arg) = iter.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.user_args.push(arg);
                continue;
            }
            if arg == "--" {
                in_ros = false;
                continue;
            }
            let mut value = |flag: &str| {
                iter.next()
                    .ok_or_else(|| malformed(flag, "", "missing value"))
            };
            match arg.as_str() {
                "-r" | "--remap" => {
                    let rule = value(&arg)?;
                    out.remaps.push(Self::parse_remap(&arg, &rule)?);
                }
                "-p" | "--param" => {
                    let rule = value(&arg)?;
                    let (node, name, raw) = split_rule(&arg, &rule)?;
                    if !crate::names::is_valid_param_name(name) {
                        return Err(malformed(
                            &arg,
                            &rule,
                            format!("bad parameter name `{name}`"),
                        ));
                    }
                    let value = ParamValue::from_yaml_str(raw)
                        .map_err(|reason| malformed(&arg, &rule, reason))?;
                    out.params.push(ParamSource::Override(ParamOverride {
                        node: node.map(str::to_string),
                        name: name.to_string(),
                        value,
                    }));
                }
                "--params-file" => {
                    let file = value(&arg)?;
                    out.params.push(ParamSource::File(PathBuf::from(file)));
                }
                "--log-level" => {
                    let setting = value(&arg)?;
                    let (logger, level) = match setting.split_once(":=") {
                        Some((logger, level)) => (Some(logger.to_string()), level),
                        None => (None, setting.as_str()),
                    };
                    let level = LogLevel::parse(level).ok_or_else(|| {
                        malformed(&arg, &setting, "levels are debug, info, warn, error, fatal")
                    })?;
                    if logger.as_deref() == Some("") {
                        return Err(malformed(&arg, &setting, "empty logger name"));
                    }
                    out.log_levels.push(LogLevelSetting { logger, level });
                }
                "--enable-rosout-logs" => out.rosout_logs = Some(true),
                "--disable-rosout-logs" => out.rosout_logs = Some(false),
                "--enable-stdout-logs" => out.stdout_logs = Some(true),
                "--disable-stdout-logs" => out.stdout_logs = Some(false),
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "-e" | "--enclave" => {
                    return Err(RosError::UnsupportedArgument {
                        flag: arg,
                        reason: "DDS security enclaves are not supported by hoppy nodes".into(),
                    })
                }
                "--log-config-file" => {
                    return Err(RosError::UnsupportedArgument {
                        flag: arg,
                        reason: "use --log-level; log configuration files are not supported".into(),
                    })
                }
                _ => {
                    return Err(RosError::UnsupportedArgument {
                        flag: arg,
                        reason: "supported: -r/--remap, -p/--param, --params-file, \
                                 --log-level, --enable/--disable-rosout-logs, \
                                 --enable/--disable-stdout-logs, --"
                            .into(),
                    })
                }
            }
        }
        Ok(out)
    }

    fn parse_remap(flag: &str, rule: &str) -> Result<Remap> {
        let (node, from, to) = split_rule(flag, rule)?;
        let (kind, from) = if let Some(rest) = from.strip_prefix("rostopic://") {
            (RemapKind::Topic, rest)
        } else if let Some(rest) = from.strip_prefix("rosservice://") {
            (RemapKind::Service, rest)
        } else {
            (RemapKind::Any, from)
        };
        if to.is_empty() {
            return Err(malformed(flag, rule, "empty replacement"));
        }
        match from {
            "__node" | "__name" => {
                if !crate::names::is_valid_base_name(to) {
                    return Err(malformed(flag, rule, format!("bad node name `{to}`")));
                }
            }
            "__ns" => {
                crate::names::validate_namespace(&crate::names::absolute_namespace(to))
                    .map_err(|e| malformed(flag, rule, e.to_string()))?;
            }
            name => {
                crate::names::validate_topic_pattern(name)
                    .and_then(|()| crate::names::validate_topic_pattern(to))
                    .map_err(|e| malformed(flag, rule, e.to_string()))?;
            }
        }
        Ok(Remap {
            node: node.map(str::to_string),
            from: if from == "__name" { "__node" } else { from }.to_string(),
            to: to.to_string(),
            kind,
        })
    }

    /// The `-p` overrides for a node (base name `node`), in order.
    pub fn overrides_for<'a>(&'a self, node: &'a str) -> impl Iterator<Item = &'a ParamOverride> {
        self.params.iter().filter_map(move |p| match p {
            ParamSource::Override(o) if o.node.as_deref().is_none_or(|n| n == node) => Some(o),
            _ => None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RosArgs> {
        RosArgs::parse(args.iter().copied())
    }

    #[test]
    fn splits_user_and_ros_args_across_several_blocks() {
        let a = parse(&[
            "prog",
            "a",
            "--ros-args",
            "-p",
            "x:=1",
            "--",
            "b",
            "--ros-args",
            "--remap",
            "chatter:=talk",
        ])
        .unwrap();
        assert_eq!(a.user_args, ["prog", "a", "b"]);
        assert_eq!(a.params.len(), 1);
        assert_eq!(a.remaps[0].from, "chatter");
    }

    #[test]
    fn node_prefixed_rules() {
        let a = parse(&[
            "p",
            "--ros-args",
            "-r",
            "sim:joint_states:=js",
            "-p",
            "ctl:kp:=2.0",
            "-r",
            "rostopic://foo:=bar",
            "-r",
            "__name:=n2",
        ])
        .unwrap();
        assert_eq!(a.remaps[0].node.as_deref(), Some("sim"));
        assert_eq!(a.remaps[1].kind, RemapKind::Topic);
        assert_eq!(a.remaps[1].from, "foo");
        assert_eq!(a.remaps[2].from, "__node");
        assert_eq!(a.overrides_for("ctl").count(), 1);
        assert_eq!(a.overrides_for("sim").count(), 0);
    }

    #[test]
    fn errors_name_the_flag() {
        for (args, flag) in [
            (&["p", "--ros-args", "--enclave", "/x"][..], "--enclave"),
            (&["p", "--ros-args", "-e", "/x"][..], "-e"),
            (&["p", "--ros-args", "--bogus"][..], "--bogus"),
            (&["p", "--ros-args", "-r", "noseparator"][..], "-r"),
            (&["p", "--ros-args", "-p"][..], "-p"),
            (
                &["p", "--ros-args", "--log-level", "loud"][..],
                "--log-level",
            ),
            (&["p", "--ros-args", "-r", "__node:=bad name"][..], "-r"),
            (&["p", "--ros-args", "-p", "9x:=1"][..], "-p"),
            (&["p", "--ros-args", "stray"][..], "stray"),
        ] {
            let err = parse(args).unwrap_err();
            let text = err.to_string();
            assert!(text.contains(flag), "{args:?}: {text}");
        }
    }

    #[test]
    fn log_levels_with_and_without_logger() {
        let a = parse(&[
            "p",
            "--ros-args",
            "--log-level",
            "WARN",
            "--log-level",
            "sim:=debug",
        ])
        .unwrap();
        assert_eq!(
            a.log_levels[0],
            LogLevelSetting {
                logger: None,
                level: LogLevel::Warn
            }
        );
        assert_eq!(a.log_levels[1].logger.as_deref(), Some("sim"));
    }

    #[test]
    fn param_values_are_yaml_typed() {
        let a = parse(&[
            "p",
            "--ros-args",
            "-p",
            "a:=[1, 2]",
            "-p",
            "b:=text:with:colons",
        ])
        .unwrap();
        let values: Vec<_> = a.overrides_for("any").map(|o| o.value.clone()).collect();
        assert_eq!(values[0], ParamValue::IntegerArray(vec![1, 2]));
        assert_eq!(values[1], ParamValue::String("text:with:colons".into()));
    }
}
