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
use crate::cmdline::{self, Piece};
use crate::error::{LaunchError, Location, Result};
use crate::packages::Resolver;
use crate::plan::*;
use crate::subst::{self, Part, Show, Substitution, Template};
use crate::value::{yaml_key, ParamType, ParamValue};
use crate::xml;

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

    fn substitution(&mut self, s: &Substitution, at: &Location) -> Result<String> {
        let n = s.args.len();
        let arity = |ok: bool, expect: &str| -> Result<()> {
            if ok {
                Ok(())
            } else {
                Err(LaunchError::Invalid {
                    at: at.clone(),
                    what: format!("substitution `$({} ...)`", s.name),
                    reason: format!("expects {expect}, got {n}"),
                })
            }
        };
        let bool_str = |b: bool| if b { "true" } else { "false" }.to_string();
        match s.name.as_str() {
            "var" => {
                arity((1..=2).contains(&n), "1 or 2 arguments")?;
                let name = self.eval(&s.args[0], at)?;
                if let Some(v) = self.frame().configs.get(&name) {
                    return Ok(v.clone());
                }
                match s.args.get(1) {
                    Some(d) => self.eval(d, at),
                    None => Err(Self::sub_err(
                        at,
                        format!(
                            "launch configuration `{name}` does not exist (declare it with \
                             <arg name=\"{name}\"> or pass {name}:=VALUE)"
                        ),
                    )),
                }
            }
            "env" => {
                arity((1..=2).contains(&n), "1 or 2 arguments")?;
                let name = self.eval(&s.args[0], at)?;
                if let Some(v) = self.env().get(&name) {
                    return Ok(v.clone());
                }
                match s.args.get(1) {
                    Some(d) => self.eval(d, at),
                    None => Err(Self::sub_err(
                        at,
                        format!("environment variable `{name}` does not exist"),
                    )),
                }
            }
            "find-pkg-share" => {
                arity(n == 1, "1 argument")?;
                let pkg = self.eval(&s.args[0], at)?;
                Ok(self
                    .opts
                    .resolver
                    .package_share(&pkg, at)?
                    .display()
                    .to_string())
            }
            "find-pkg-prefix" => {
                arity(n == 1, "1 argument")?;
                let pkg = self.eval(&s.args[0], at)?;
                Ok(self
                    .opts
                    .resolver
                    .package_prefix(&pkg, at)?
                    .display()
                    .to_string())
            }
            "exec-in-pkg" => {
                arity(n == 2, "2 arguments (executable, package)")?;
                let exec = self.eval(&s.args[0], at)?;
                let pkg = self.eval(&s.args[1], at)?;
                let (path, _) = self.opts.resolver.executable(
                    Some(&pkg),
                    &exec,
                    None,
                    at,
                    self.opts.require_executables,
                )?;
                Ok(path.display().to_string())
            }
            "find-exec" => {
                arity(n == 1, "1 argument")?;
                let exec = self.eval(&s.args[0], at)?;
                let path_env = self.env().get("PATH").cloned();
                let (path, found) = self.opts.resolver.executable(
                    None,
                    &exec,
                    path_env.as_deref(),
                    at,
                    self.opts.require_executables,
                )?;
                Ok(if found {
                    path.display().to_string()
                } else {
                    exec
                })
            }
            "dirname" => {
                arity(n == 0, "no argument")?;
                Ok(self
                    .current_file()
                    .parent()
                    .unwrap_or(Path::new(""))
                    .display()
                    .to_string())
            }
            "filename" => {
                arity(n == 0, "no argument")?;
                Ok(self.current_file().display().to_string())
            }
            "not" => {
                arity(n == 1, "1 argument")?;
                let v = self.eval_bool(&s.args[0], at)?;
                Ok(bool_str(!v))
            }
            "and" | "or" => {
                arity(n == 2, "2 arguments")?;
                let a = self.eval_bool(&s.args[0], at)?;
                let b = self.eval_bool(&s.args[1], at)?;
                Ok(bool_str(if s.name == "and" { a && b } else { a || b }))
            }
            "any" | "all" => {
                let mut vals = Vec::new();
                for a in &s.args {
                    vals.push(self.eval_bool(a, at)?);
                }
                Ok(bool_str(if s.name == "any" {
                    vals.iter().any(|&v| v)
                } else {
                    vals.iter().all(|&v| v)
                }))
            }
            "equals" | "not-equals" => {
                arity(n == 2, "2 arguments")?;
                let a = self.eval(&s.args[0], at)?;
                let b = self.eval(&s.args[1], at)?;
                let eq = equals(&a, &b);
                Ok(bool_str(if s.name == "equals" { eq } else { !eq }))
            }
            "if" => {
                arity((2..=3).contains(&n), "2 or 3 arguments")?;
                if self.eval_bool(&s.args[0], at)? {
                    self.eval(&s.args[1], at)
                } else {
                    match s.args.get(2) {
                        Some(e) => self.eval(e, at),
                        None => Ok(String::new()),
                    }
                }
            }
            "anon" => {
                arity(n == 1, "1 argument")?;
                let name = self.eval(&s.args[0], at)?;
                let k = self.anon.len();
                let pid = std::process::id();
                Ok(self
                    .anon
                    .entry(name.clone())
                    .or_insert_with(|| format!("{name}_{pid}_{k}"))
                    .clone())
            }
            "eval" | "command" | "file-content" | "param" | "launch_log_dir" | "log_dir" => {
                Err(LaunchError::Unsupported {
                    at: at.clone(),
                    what: format!("$({})", s.name),
                    reason: match s.name.as_str() {
                        "eval" => "it evaluates Python; use $(equals), $(and), $(if) ...".into(),
                        "command" => "it runs a shell command at launch time".into(),
                        _ => "use a launch argument instead".into(),
                    },
                })
            }
            other => Err(LaunchError::Invalid {
                at: at.clone(),
                what: format!("substitution `$({other})`"),
                reason: "unknown substitution".into(),
            }),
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

    fn value(&mut self, v: &ValueSpec, at: &Location) -> Result<ParamValue> {
        let invalid = |reason: String| LaunchError::Invalid {
            at: at.clone(),
            what: "parameter value".into(),
            reason,
        };
        match v {
            ValueSpec::Literal(p) => Ok(p.clone()),
            ValueSpec::Template(t, ty) => {
                let text = self.eval(t, at)?;
                ParamValue::coerce(&text, *ty).map_err(invalid)
            }
            ValueSpec::List(items, ty) => {
                let mut vals = Vec::new();
                for it in items {
                    vals.push(self.value(it, at)?);
                }
                list_of(vals, *ty).map_err(invalid)
            }
        }
    }

    /// Evaluates an argument list attribute into strings.
    fn args(&mut self, t: &Template, at: &Location) -> Result<Vec<String>> {
        let split = cmdline::split(t).map_err(|reason| LaunchError::Invalid {
            at: at.clone(),
            what: format!("command line `{}`", Show(t)),
            reason,
        })?;
        let mut out = Vec::new();
        for pieces in split {
            let mut s = String::new();
            for p in pieces {
                match p {
                    Piece::Text(x) => s.push_str(&x),
                    Piece::Sub(sub) => s.push_str(&self.substitution(&sub, at)?),
                }
            }
            out.push(s);
        }
        Ok(out)
    }

    fn write_params(&mut self, key: &str, entries: &[(String, ParamTree)]) -> PathBuf {
        self.params_counter += 1;
        let path = self
            .opts
            .params_dir
            .join(format!("launch_params_{}.yaml", self.params_counter));
        let mut s = format!("{}:\n  ros__parameters:\n", yaml_key(key));
        write_tree(&mut s, entries, 4);
        self.plan.files.push(GeneratedFile {
            path: path.clone(),
            contents: s,
        });
        path
    }

    fn entries(
        &mut self,
        list: &[ParamEntry],
        prefix: &str,
        names: &mut Vec<String>,
    ) -> Result<Vec<(String, ParamTree)>> {
        let mut out: Vec<(String, ParamTree)> = Vec::new();
        for e in list {
            let name = self.eval(&e.name, &e.at)?;
            let full = if prefix.is_empty() {
                name.clone()
            } else {
                format!("{prefix}.{name}")
            };
            let tree = match &e.kind {
                ParamEntryKind::Value(v) => {
                    names.push(full);
                    ParamTree::Value(self.value(v, &e.at)?)
                }
                ParamEntryKind::Nested(children) => {
                    ParamTree::Map(self.entries(children, &full, names)?)
                }
            };
            match out.iter_mut().find(|(k, _)| *k == name) {
                Some(slot) => slot.1 = tree,
                None => out.push((name, tree)),
            }
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(out)
    }

    fn process(&mut self, p: &ProcessSpec, at: &Location) -> Result<()> {
        if let Some(r) = &p.respawn {
            if self.eval_bool(r, at)? {
                return Err(LaunchError::Unsupported {
                    at: at.clone(),
                    what: "respawn=\"true\"".into(),
                    reason: "a process that exits stops the launch".into(),
                });
            }
        }
        let mut env = self.env().clone();
        for (k, v) in &p.env {
            let k = self.eval(k, at)?;
            let v = self.eval(v, at)?;
            env.insert(k, v);
        }
        let (mut cmd, node, program_exists) = match &p.node {
            Some(n) => {
                let (cmd, info, exists) = self.node_cmd(n, &env, at)?;
                (cmd, Some(info), exists)
            }
            None => {
                let t = p
                    .cmd
                    .as_ref()
                    .ok_or_else(|| LaunchError::MissingAttribute {
                        at: at.clone(),
                        element: "executable".into(),
                        attribute: "cmd".into(),
                    })?;
                let mut cmd = self.args(t, at)?;
                if cmd.is_empty() {
                    return Err(LaunchError::Invalid {
                        at: at.clone(),
                        what: "`cmd`".into(),
                        reason: "the command is empty".into(),
                    });
                }
                let mut exists = true;
                if !p.shell {
                    let (prog, found) = self.opts.resolver.executable(
                        None,
                        &cmd[0],
                        env.get("PATH").map(String::as_str),
                        at,
                        self.opts.require_executables,
                    )?;
                    if found {
                        cmd[0] = prog.display().to_string();
                    }
                    exists = found;
                }
                (cmd, None, exists)
            }
        };
        let prefix = match &p.launch_prefix {
            Some(t) => Some(self.eval(t, at)?),
            None => self.frame().configs.get("launch-prefix").cloned(),
        };
        if let Some(prefix) = prefix.filter(|s| !s.trim().is_empty()) {
            let mut words =
                cmdline::shlex_split(&prefix).map_err(|reason| LaunchError::Invalid {
                    at: at.clone(),
                    what: "launch-prefix".into(),
                    reason,
                })?;
            words.append(&mut cmd);
            cmd = words;
        }
        let label_base = match &p.label {
            Some(t) => self.eval(t, at)?,
            None => Path::new(&cmd[0])
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_else(|| cmd[0].clone()),
        };
        if p.shell {
            cmd = vec!["/bin/sh".into(), "-c".into(), cmd.join(" ")];
        }
        let output = match &p.output {
            Some(t) => match self.eval(t, at)?.as_str() {
                "screen" => OutputMode::Screen,
                "log" => OutputMode::Log,
                "both" => OutputMode::Both,
                other => {
                    return Err(LaunchError::Invalid {
                        at: at.clone(),
                        what: "value of `output`".into(),
                        reason: format!("`{other}` (expected screen, log or both)"),
                    })
                }
            },
            None => OutputMode::Log,
        };
        let cwd = match &p.cwd {
            Some(t) => Some(absolute(&self.opts.cwd, Path::new(&self.eval(t, at)?))),
            None => None,
        };
        let timeout = |this: &Self, attr: Option<f64>, config: &str| -> Result<f64> {
            if let Some(v) = attr {
                return Ok(v);
            }
            match this.frame().configs.get(config) {
                None => Ok(5.0),
                Some(v) => match ParamValue::coerce(v, Some(ParamType::Float)) {
                    Ok(ParamValue::Float(f)) if f >= 0.0 => Ok(f),
                    _ => Err(LaunchError::Invalid {
                        at: at.clone(),
                        what: format!("launch configuration `{config}`"),
                        reason: format!("`{v}` is not a non-negative number of seconds"),
                    }),
                },
            }
        };
        let sigterm_timeout = timeout(self, p.sigterm_timeout, "sigterm_timeout")?;
        let sigkill_timeout = timeout(self, p.sigkill_timeout, "sigkill_timeout")?;
        self.process_counter += 1;
        let env_changes = diff_env(&self.opts.env, &env);
        self.plan.processes.push(ProcessPlan {
            label: format!("{label_base}-{}", self.process_counter),
            argv: cmd,
            env,
            env_changes,
            cwd,
            output,
            on_exit_shutdown: p.on_exit_shutdown,
            sigterm_timeout,
            sigkill_timeout,
            node,
            program_exists,
            source: at.to_string(),
        });
        Ok(())
    }

    fn node_cmd(
        &mut self,
        n: &NodeSpec,
        env: &BTreeMap<String, String>,
        at: &Location,
    ) -> Result<(Vec<String>, NodeInfo, bool)> {
        let exec = self.eval(&n.executable, at)?;
        let package = match &n.package {
            Some(t) => Some(self.eval(t, at)?),
            None => None,
        };
        let (program, exists) = self.opts.resolver.executable(
            package.as_deref(),
            &exec,
            env.get("PATH").map(String::as_str),
            at,
            self.opts.require_executables,
        )?;
        let mut cmd = vec![program.display().to_string()];
        if let Some(t) = &n.args {
            cmd.extend(self.args(t, at)?);
        }
        if let Some(t) = &n.ros_args {
            cmd.push("--ros-args".into());
            cmd.extend(self.args(t, at)?);
        }
        cmd.push("--ros-args".into());
        let name = match &n.name {
            Some(t) => {
                let name = self.eval(t, at)?;
                if !valid_token(&name) {
                    return Err(LaunchError::Invalid {
                        at: at.clone(),
                        what: "node name".into(),
                        reason: format!(
                            "`{name}`: letters, digits and `_`, not starting with a digit"
                        ),
                    });
                }
                cmd.push("-r".into());
                cmd.push(format!("__node:={name}"));
                Some(name)
            }
            None => None,
        };
        let own_ns = match &n.namespace {
            Some(t) => Some(self.eval(t, at)?),
            None => None,
        };
        let base = self.frame().ros_namespace.clone();
        let namespace = make_absolute(prefix_namespace(base.as_deref(), own_ns.as_deref()));
        if let Some(ns) = &namespace {
            validate_namespace(ns).map_err(|reason| LaunchError::Invalid {
                at: at.clone(),
                what: "node namespace".into(),
                reason,
            })?;
            cmd.push("-r".into());
            cmd.push(format!("__ns:={ns}"));
        }
        // The key of generated parameter files: the node's full name when both name and
        // namespace are known, else the wildcard.
        let key = match (&name, &namespace) {
            (Some(name), Some(ns)) => {
                prefix_namespace(Some(ns), Some(name)).unwrap_or_else(|| format!("/{name}"))
            }
            _ => "/**".to_string(),
        };
        let mut parameters = Vec::new();
        for g in self.frame().global_params.clone() {
            match g {
                GlobalParam::Value(k, v) => {
                    parameters.push(k.clone());
                    cmd.push("-p".into());
                    cmd.push(format!("{k}:={}", v.to_python()));
                }
                GlobalParam::File(f) => {
                    cmd.push("--params-file".into());
                    cmd.push(f.display().to_string());
                }
            }
        }
        for p in &n.params {
            match p {
                ParamSpec::File {
                    at,
                    from,
                    allow_substs,
                } => {
                    let f = PathBuf::from(self.eval(from, at)?);
                    let abs = absolute(&self.opts.cwd, &f);
                    if !abs.is_file() {
                        return Err(Self::sub_err(
                            at,
                            format!("parameter file {} does not exist", abs.display()),
                        ));
                    }
                    let substs = match allow_substs {
                        Some(t) => self.eval_bool(t, at)?,
                        None => false,
                    };
                    let path = if substs {
                        self.substituted_file(&abs, at)?
                    } else {
                        f
                    };
                    cmd.push("--params-file".into());
                    cmd.push(path.display().to_string());
                }
                ParamSpec::Entry(e) => {
                    let tree = self.entries(std::slice::from_ref(e), "", &mut parameters)?;
                    let path = self.write_params(&key, &tree);
                    cmd.push("--params-file".into());
                    cmd.push(path.display().to_string());
                }
            }
        }
        let mut remaps = self.frame().global_remaps.clone();
        for (f, t) in &n.remaps {
            let f = self.eval(f, at)?;
            let t = self.eval(t, at)?;
            remaps.push((f, t));
        }
        for (f, t) in remaps {
            cmd.push("-r".into());
            cmd.push(format!("{f}:={t}"));
        }
        let info = NodeInfo {
            package,
            executable: exec,
            name,
            namespace,
            parameters,
        };
        Ok((cmd, info, exists))
    }

    /// `<param from allow_substs="true">`: the file with its substitutions performed.
    fn substituted_file(&mut self, path: &Path, at: &Location) -> Result<PathBuf> {
        let text = std::fs::read_to_string(path).map_err(|source| LaunchError::Io {
            action: "read parameter file",
            path: path.to_path_buf(),
            source,
        })?;
        let t = subst::parse(&text).map_err(|reason| LaunchError::Invalid {
            at: at.clone(),
            what: format!("substitution in {}", path.display()),
            reason,
        })?;
        let contents = self.eval(&t, at)?;
        self.params_counter += 1;
        let out = self
            .opts
            .params_dir
            .join(format!("launch_params_{}.yaml", self.params_counter));
        self.plan.files.push(GeneratedFile {
            path: out.clone(),
            contents,
        });
        Ok(out)
    }
}

/// `EqualsSubstitution`: booleans and numbers compare by value.
fn equals(a: &str, b: &str) -> bool {
    let as_bool = |s: &str| match s.to_ascii_lowercase().as_str() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    };
    if let (Some(x), Some(y)) = (as_bool(a), as_bool(b)) {
        return x == y;
    }
    if let (Ok(ParamValue::Float(x)), Ok(ParamValue::Float(y))) = (
        ParamValue::coerce(a, Some(ParamType::Float)),
        ParamValue::coerce(b, Some(ParamType::Float)),
    ) {
        return x == y || (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    }
    a == b
}

fn list_of(
    vals: Vec<ParamValue>,
    ty: Option<ParamType>,
) -> std::result::Result<ParamValue, String> {
    let _ = ty;
    macro_rules! collect {
        ($variant:ident, $out:ident) => {{
            let mut v = Vec::new();
            for x in &vals {
                match x {
                    ParamValue::$variant(y) => v.push(y.clone()),
                    _ => return Err("the list items are not all of one type".into()),
                }
            }
            Ok(ParamValue::$out(v))
        }};
    }
    match vals.first() {
        None => Err("empty list".into()),
        Some(ParamValue::Bool(_)) => collect!(Bool, BoolList),
        Some(ParamValue::Int(_)) => collect!(Int, IntList),
        Some(ParamValue::Float(_)) => collect!(Float, FloatList),
        Some(ParamValue::Str(_)) => collect!(Str, StrList),
        Some(_) => Err("nested lists are not parameter values".into()),
    }
}

/// A parameter value or a nested group, for writing parameter files.
#[derive(Debug, Clone)]
enum ParamTree {
    Value(ParamValue),
    Map(Vec<(String, ParamTree)>),
}

fn write_tree(s: &mut String, entries: &[(String, ParamTree)], indent: usize) {
    for (k, v) in entries {
        let pad = " ".repeat(indent);
        match v {
            ParamTree::Value(v) => s.push_str(&format!("{pad}{}: {}\n", yaml_key(k), v.to_yaml())),
            ParamTree::Map(children) => {
                s.push_str(&format!("{pad}{}:\n", yaml_key(k)));
                write_tree(s, children, indent + 2);
            }
        }
    }
}

fn diff_env(
    base: &BTreeMap<String, String>,
    env: &BTreeMap<String, String>,
) -> BTreeMap<String, Option<String>> {
    let mut out = BTreeMap::new();
    for (k, v) in env {
        if base.get(k) != Some(v) {
            out.insert(k.clone(), Some(v.clone()));
        }
    }
    for k in base.keys() {
        if !env.contains_key(k) {
            out.insert(k.clone(), None);
        }
    }
    out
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
    fn equals_compares_booleans_and_numbers_by_value() {
        assert!(equals("True", "1"));
        assert!(equals("1.0", "1"));
        assert!(!equals("sim", "hardware"));
        assert!(equals("", ""));
        assert!(!equals("a", ""));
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
