//! Performing substitutions (`$(var)`, `$(env)`, `$(find-pkg-share)`, `$(equals)`, ...).

use std::path::Path;

use super::Evaluator;
use crate::error::{LaunchError, Location, Result};
use crate::subst::{Substitution, Template};
use crate::value::{ParamType, ParamValue};

impl Evaluator<'_> {
    pub(super) fn substitution(&mut self, s: &Substitution, at: &Location) -> Result<String> {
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
                // ROS 2 launch (Jazzy) quirk, kept for identical results: an empty quoted
                // argument ('') reaches EqualsSubstitution as an empty list, which it turns
                // into the text "[]".
                let mut side = |t: &Template| -> Result<String> {
                    if t.is_empty() {
                        Ok("[]".to_string())
                    } else {
                        self.eval(t, at)
                    }
                };
                let a = side(&s.args[0])?;
                let b = side(&s.args[1])?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_compares_booleans_and_numbers_by_value() {
        assert!(equals("True", "1"));
        assert!(equals("1.0", "1"));
        assert!(!equals("sim", "hardware"));
        assert!(equals("", ""));
        assert!(!equals("a", ""));
    }
}
