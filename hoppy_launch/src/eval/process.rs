//! `<node>` and `<executable>`: the command line, parameter files, environment, output mode
//! and stop timeouts of a process.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{
    absolute, make_absolute, prefix_namespace, valid_token, validate_namespace, Evaluator,
    GlobalParam,
};
use crate::ast::*;
use crate::cmdline::{self, Piece};
use crate::error::{LaunchError, Location, Result};
use crate::plan::*;
use crate::subst::{self, Show, Template};
use crate::value::{yaml_key, ParamType, ParamValue};

impl Evaluator<'_> {
    pub(super) fn value(&mut self, v: &ValueSpec, at: &Location) -> Result<ParamValue> {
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
    pub(super) fn args(&mut self, t: &Template, at: &Location) -> Result<Vec<String>> {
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
        // launch_ros flattens nested names (`gains: {kp: 1}` -> `gains.kp: 1`) and yaml.dump
        // sorts the keys.
        let mut flat = Vec::new();
        flatten(entries, "", &mut flat);
        flat.sort_by(|a, b| a.0.cmp(&b.0));
        let mut s = format!("{}:\n  ros__parameters:\n", yaml_key(key));
        for (k, v) in flat {
            s.push_str(&format!("    {}: {}\n", yaml_key(&k), v.to_yaml()));
        }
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

    pub(super) fn process(&mut self, p: &ProcessSpec, at: &Location) -> Result<()> {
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

    pub(super) fn node_cmd(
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
    pub(super) fn substituted_file(&mut self, path: &Path, at: &Location) -> Result<PathBuf> {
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

fn flatten(entries: &[(String, ParamTree)], prefix: &str, out: &mut Vec<(String, ParamValue)>) {
    for (k, v) in entries {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            ParamTree::Value(v) => out.push((name, v.clone())),
            ParamTree::Map(children) => flatten(children, &name, out),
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
