//! Evaluating a launch file into a [`Plan`], with the semantics of ROS 2 Jazzy's `launch` and
//! `launch_ros`: launch configurations (arguments, `<let>`), scoping by `<group>` (an
//! `<include>` is not scoped), pushed namespaces, global parameters and remaps, and the
//! command line `launch_ros.actions.Node` builds:
//!
//! ```text
//! <exec> [args] [--ros-args <ros_args>] --ros-args [-r __node:=<name>] [-r __ns:=<ns>]
//!        [global -p name:=value | --params-file f]... [--params-file <param>]... [-r from:=to]...
//! ```
//!
//! where every `<param from>` is passed as is and every `<param name value>` is written to a
//! parameter file of its own (`<fqn or /**>: ros__parameters: {name: value}`), in order.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::ast::*;
use crate::error::{LaunchError, Location, Result};
use crate::packages::Resolver;
use crate::plan::*;
use crate::subst::{Part, Show, Template};
use crate::value::{ParamType, ParamValue};
use crate::xml;

mod process;
mod substitutions;

/// Inputs of [`plan`].
#[derive(Debug, Clone, Default)]
pub struct PlanOptions {
    /// `name:=value` arguments, in command-line order.
    pub arguments: Vec<(String, String)>,
    /// The launcher's environment (what `$(env)` reads and processes inherit).
    pub env: BTreeMap<String, String>,
    /// Variables set on top of `env` for the launch (shown as changes in dry runs).
    pub env_overrides: BTreeMap<String, String>,
    /// Where generated parameter files go.
    pub params_dir: PathBuf,
    /// The working directory relative paths resolve against (as `ros2 launch` does).
    pub cwd: PathBuf,
    /// Packages and executables.
    pub resolver: Resolver,
    /// False for dry runs: a missing program is reported, not an error.
    pub require_executables: bool,
    /// True to list arguments: a missing required argument is recorded, not an error.
    pub allow_missing_arguments: bool,
}

/// Parses `name:=value`.
pub fn parse_argument(s: &str) -> Option<(String, String)> {
    let (name, value) = s.split_once(":=")?;
    (!name.is_empty()).then(|| (name.to_string(), value.to_string()))
}

/// Evaluates the launch file at `file` into the processes to start.
pub fn plan(file: &Path, opts: &PlanOptions) -> Result<Plan> {
    let file = absolute(&opts.cwd, file);
    let file = std::fs::canonicalize(&file).unwrap_or(file);
    let parsed = xml::read_file(&file)?;
    let mut configs = BTreeMap::new();
    for (k, v) in &opts.arguments {
        configs.insert(k.clone(), v.clone());
    }
    let mut ev = Evaluator {
        opts,
        frames: vec![Frame {
            configs,
            ..Frame::default()
        }],
        envs: vec![launch_env(opts)],
        files: vec![file],
        plan: Plan {
            params_dir: opts.params_dir.clone(),
            ..Plan::default()
        },
        process_counter: 0,
        params_counter: 0,
        declared: BTreeSet::new(),
        anon: BTreeMap::new(),
    };
    ev.actions(&parsed.actions)?;
    for (name, _) in &opts.arguments {
        if !ev.declared.contains(name) && !is_builtin_configuration(name) {
            ev.plan.messages.push(format!(
                "warning: argument `{name}` is not declared by the launch file or its includes"
            ));
        }
    }
    Ok(ev.plan)
}

fn launch_env(opts: &PlanOptions) -> BTreeMap<String, String> {
    let mut env = opts.env.clone();
    env.extend(opts.env_overrides.clone());
    env
}

/// Launch configurations that `launch` itself reads.
fn is_builtin_configuration(name: &str) -> bool {
    matches!(
        name,
        "sigterm_timeout" | "sigkill_timeout" | "launch-prefix"
    )
}

fn absolute(cwd: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        cwd.join(p)
    }
}

/// A parameter for every node in scope (`<set_parameter>`, `<set_parameters_from_file>`).
#[derive(Debug, Clone)]
enum GlobalParam {
    Value(String, ParamValue),
    File(PathBuf),
}

/// What a scoped `<group>` saves and restores (all launch configurations in `launch`).
#[derive(Debug, Clone, Default)]
struct Frame {
    configs: BTreeMap<String, String>,
    ros_namespace: Option<String>,
    global_params: Vec<GlobalParam>,
    global_remaps: Vec<(String, String)>,
}

struct Evaluator<'o> {
    opts: &'o PlanOptions,
    frames: Vec<Frame>,
    envs: Vec<BTreeMap<String, String>>,
    files: Vec<PathBuf>,
    plan: Plan,
    process_counter: usize,
    params_counter: usize,
    declared: BTreeSet<String>,
    anon: BTreeMap<String, String>,
}

/// `prefix_namespace` of launch_ros.
fn prefix_namespace(base: Option<&str>, ns: Option<&str>) -> Option<String> {
    let combined = match (base, ns) {
        (None, None) => return None,
        (b, None) => b?.to_string(),
        (None, Some(n)) => n.to_string(),
        (Some(b), Some(n)) if b.is_empty() || n.starts_with('/') => n.to_string(),
        (Some(b), Some(n)) => {
            let b = if b == "/" { "" } else { b };
            format!("{b}/{n}")
        }
    };
    if combined == "/" {
        Some(combined)
    } else {
        Some(combined.trim_end_matches('/').to_string())
    }
}

fn make_absolute(ns: Option<String>) -> Option<String> {
    ns.map(|n| {
        if n.starts_with('/') {
            n
        } else {
            format!("/{n}")
        }
    })
}

fn valid_token(t: &str) -> bool {
    let mut c = t.chars();
    matches!(c.next(), Some(f) if f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

fn validate_namespace(ns: &str) -> std::result::Result<(), String> {
    if ns == "/" {
        return Ok(());
    }
    if !ns.starts_with('/') || ns.ends_with('/') {
        return Err(format!(
            "namespace `{ns}` must start with `/` and not end with one"
        ));
    }
    if ns[1..].split('/').all(valid_token) {
        Ok(())
    } else {
        Err(format!("namespace `{ns}` has an invalid token (letters, digits, `_`; not starting with a digit)"))
    }
}

fn condition_value(text: &str) -> Option<bool> {
    match text.trim().to_ascii_lowercase().as_str() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

impl Evaluator<'_> {
    fn frame(&self) -> &Frame {
        self.frames
            .last()
            .expect("the evaluator always has a frame")
    }

    fn frame_mut(&mut self) -> &mut Frame {
        self.frames
            .last_mut()
            .expect("the evaluator always has a frame")
    }

    fn env(&self) -> &BTreeMap<String, String> {
        self.envs
            .last()
            .expect("the evaluator always has an environment")
    }

    fn env_mut(&mut self) -> &mut BTreeMap<String, String> {
        self.envs
            .last_mut()
            .expect("the evaluator always has an environment")
    }

    fn current_file(&self) -> &Path {
        self.files
            .last()
            .map(PathBuf::as_path)
            .unwrap_or(Path::new(""))
    }

    fn sub_err(at: &Location, message: String) -> LaunchError {
        LaunchError::Substitution {
            at: at.clone(),
            message,
        }
    }

    /// Evaluates a template to a string.
    fn eval(&mut self, t: &[Part], at: &Location) -> Result<String> {
        let mut out = String::new();
        for p in t {
            match p {
                Part::Text(s) => out.push_str(s),
                Part::Sub(s) => {
                    let v = self.substitution(s, at)?;
                    out.push_str(&v);
                }
            }
        }
        Ok(out)
    }

    fn eval_bool(&mut self, t: &[Part], at: &Location) -> Result<bool> {
        let v = self.eval(t, at)?;
        match ParamValue::coerce(&v, Some(ParamType::Bool)) {
            Ok(ParamValue::Bool(b)) => Ok(b),
            _ => Err(Self::sub_err(
                at,
                format!("`{}` evaluated to `{v}`, which is not a boolean", Show(t)),
            )),
        }
    }

    fn actions(&mut self, list: &[Entity]) -> Result<()> {
        for e in list {
            if !self.condition_holds(e)? {
                continue;
            }
            self.action(e)?;
        }
        Ok(())
    }

    fn condition_holds(&mut self, e: &Entity) -> Result<bool> {
        let (t, want) = match &e.condition {
            None => return Ok(true),
            Some(Condition::If(t)) => (t, true),
            Some(Condition::Unless(t)) => (t, false),
        };
        let v = self.eval(t, &e.at)?;
        match condition_value(&v) {
            Some(b) => Ok(b == want),
            None => Err(LaunchError::Condition {
                at: e.at.clone(),
                expression: Show(t).to_string(),
                value: v,
            }),
        }
    }

    fn action(&mut self, e: &Entity) -> Result<()> {
        let at = &e.at;
        match &e.action {
            Action::Arg(a) => self.arg(a, at),
            Action::Let { name, value } => {
                let n = self.eval(name, at)?;
                let v = self.eval(value, at)?;
                self.frame_mut().configs.insert(n, v);
                Ok(())
            }
            Action::Include { file, args } => self.include(file, args, at),
            Action::Group {
                scoped,
                forwarding,
                keep,
                body,
            } => {
                let mut kept = Vec::new();
                for (k, v) in keep {
                    kept.push((self.eval(k, at)?, self.eval(v, at)?));
                }
                if !scoped {
                    for (k, v) in kept {
                        self.frame_mut().configs.insert(k, v);
                    }
                    return self.actions(body);
                }
                let mut frame = if *forwarding {
                    self.frame().clone()
                } else {
                    Frame::default()
                };
                frame.configs.extend(kept);
                let env = if *forwarding {
                    self.env().clone()
                } else {
                    launch_env(self.opts)
                };
                self.frames.push(frame);
                self.envs.push(env);
                let r = self.actions(body);
                self.frames.pop();
                self.envs.pop();
                r
            }
            Action::PushNamespace(t) => {
                let pushed = self.eval(t, at)?;
                let prev = self.frame().ros_namespace.clone();
                let ns = make_absolute(prefix_namespace(prev.as_deref(), Some(&pushed)))
                    .unwrap_or_else(|| "/".into());
                validate_namespace(&ns).map_err(|reason| LaunchError::Invalid {
                    at: at.clone(),
                    what: "pushed namespace".into(),
                    reason,
                })?;
                self.frame_mut().ros_namespace = Some(ns);
                Ok(())
            }
            Action::SetEnv { name, value } => {
                let n = self.eval(name, at)?;
                let v = self.eval(value, at)?;
                self.env_mut().insert(n, v);
                Ok(())
            }
            Action::UnsetEnv(name) => {
                let n = self.eval(name, at)?;
                self.env_mut().remove(&n);
                Ok(())
            }
            Action::SetParameter { name, value } => {
                let n = self.eval(name, at)?;
                let v = self.value(value, at)?;
                self.frame_mut()
                    .global_params
                    .push(GlobalParam::Value(n, v));
                Ok(())
            }
            Action::SetParametersFromFile(t) => {
                let f = absolute(&self.opts.cwd, Path::new(&self.eval(t, at)?));
                if !f.is_file() {
                    return Err(Self::sub_err(
                        at,
                        format!("parameter file {} does not exist", f.display()),
                    ));
                }
                self.frame_mut().global_params.push(GlobalParam::File(f));
                Ok(())
            }
            Action::SetRemap { from, to } => {
                let f = self.eval(from, at)?;
                let t = self.eval(to, at)?;
                self.frame_mut().global_remaps.push((f, t));
                Ok(())
            }
            Action::Log(t) => {
                let m = self.eval(t, at)?;
                self.plan
                    .messages
                    .push(format!("[INFO] [launch.user]: {m}"));
                Ok(())
            }
            Action::Process(p) => self.process(p, at),
        }
    }

    fn arg(&mut self, a: &ArgDecl, at: &Location) -> Result<()> {
        self.declared.insert(a.name.clone());
        let value = match self.frame().configs.get(&a.name) {
            Some(v) => Some(v.clone()),
            None => match &a.default {
                Some(d) => {
                    let v = self.eval(d, at)?;
                    self.frame_mut().configs.insert(a.name.clone(), v.clone());
                    Some(v)
                }
                None if self.opts.allow_missing_arguments => None,
                None => {
                    return Err(LaunchError::MissingArgument {
                        at: at.clone(),
                        name: a.name.clone(),
                        description: a.description.clone(),
                    })
                }
            },
        };
        if let Some(v) = &value {
            if !a.choices.is_empty() && !a.choices.contains(v) {
                return Err(LaunchError::InvalidChoice {
                    at: at.clone(),
                    name: a.name.clone(),
                    value: v.clone(),
                    choices: a.choices.join(", "),
                });
            }
        }
        if !self.plan.arguments.iter().any(|x| x.name == a.name) {
            self.plan.arguments.push(ArgumentInfo {
                name: a.name.clone(),
                default: a.default.as_ref().map(|d| Show(d).to_string()),
                description: a.description.clone(),
                choices: a.choices.clone(),
                value,
                source: at.to_string(),
            });
        }
        Ok(())
    }

    fn include(
        &mut self,
        file: &Template,
        args: &[(Template, Template)],
        at: &Location,
    ) -> Result<()> {
        let path = absolute(&self.opts.cwd, Path::new(&self.eval(file, at)?));
        // Through share views and symlinks to the file itself: locations and `$(dirname)`
        // then name the real file, and cycles are found whatever the path.
        let path = std::fs::canonicalize(&path).unwrap_or(path);
        let name = path.to_string_lossy();
        if name.ends_with(".py") || name.ends_with(".yaml") || name.ends_with(".yml") {
            return Err(LaunchError::Unsupported {
                at: at.clone(),
                what: format!("including {}", path.display()),
                reason: "only XML launch files can be run without ROS".into(),
            });
        }
        if self.files.contains(&path) {
            return Err(LaunchError::IncludeCycle {
                at: at.clone(),
                file: path,
            });
        }
        let parsed = xml::read_file(&path)?;
        let mut given = Vec::new();
        for (k, v) in args {
            given.push((self.eval(k, at)?, self.eval(v, at)?));
        }
        // As launch does: unconditional arguments without a default must be passed explicitly.
        for e in &parsed.actions {
            if let (Action::Arg(a), None) = (&e.action, &e.condition) {
                if a.default.is_none()
                    && !given.iter().any(|(k, _)| *k == a.name)
                    && !self.opts.allow_missing_arguments
                {
                    return Err(LaunchError::MissingArgument {
                        at: at.clone(),
                        name: a.name.clone(),
                        description: format!(
                            "{}; required by {}, pass it with <arg name=\"{}\" value=\"...\"/> \
                             inside <include>",
                            a.description,
                            path.display(),
                            a.name
                        ),
                    });
                }
            }
        }
        for (k, v) in given {
            self.frame_mut().configs.insert(k, v);
        }
        self.files.push(path);
        let r = self.actions(&parsed.actions);
        self.files.pop();
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_as_launch_ros() {
        assert_eq!(
            prefix_namespace(Some("my_ns"), Some("original_ns")).as_deref(),
            Some("my_ns/original_ns")
        );
        assert_eq!(
            prefix_namespace(Some("/my_ns"), Some("original_ns")).as_deref(),
            Some("/my_ns/original_ns")
        );
        assert_eq!(
            prefix_namespace(Some("my_ns"), Some("/original_ns")).as_deref(),
            Some("/original_ns")
        );
        assert_eq!(
            prefix_namespace(None, Some("original_ns")).as_deref(),
            Some("original_ns")
        );
        assert_eq!(
            prefix_namespace(Some("my_ns"), None).as_deref(),
            Some("my_ns")
        );
        assert_eq!(
            prefix_namespace(Some("/"), Some("a/")).as_deref(),
            Some("/a")
        );
        assert_eq!(prefix_namespace(None, None), None);
        assert!(validate_namespace("/a/b_1").is_ok());
        assert!(validate_namespace("/a//b").is_err());
        assert!(validate_namespace("/1a").is_err());
    }

    #[test]
    fn arguments_parse() {
        assert_eq!(
            parse_argument("speed:=1.2"),
            Some(("speed".into(), "1.2".into()))
        );
        assert_eq!(parse_argument("bag:="), Some(("bag".into(), String::new())));
        assert_eq!(parse_argument("speed=1"), None);
        assert_eq!(parse_argument(":=1"), None);
    }
}
