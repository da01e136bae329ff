//! The result of evaluating a launch file: the processes to start, exactly as they will be
//! started, and the parameter files to write first.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;

/// Where a process's output goes (launch's `output` attribute).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputMode {
    /// stdout and stderr to the terminal, each line prefixed with `[label]`.
    Screen,
    /// stdout and stderr to `<log dir>/<label>.log`; stderr also to the terminal (launch's
    /// default).
    Log,
    /// Both.
    Both,
}

/// What a `<node>` was, for reports and checks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeInfo {
    /// `pkg`.
    pub package: Option<String>,
    /// `exec`.
    pub executable: String,
    /// The node name passed with `-r __node:=` (if any).
    pub name: Option<String>,
    /// The namespace passed with `-r __ns:=` (if any).
    pub namespace: Option<String>,
    /// Parameter names set by the launch file (`<param name>` and `<set_parameter>`,
    /// nested names joined with `.`), in order.
    pub parameters: Vec<String>,
}

/// One process to start.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessPlan {
    /// `name-N` as `ros2 launch` labels it (N counts processes from 1).
    pub label: String,
    /// The program and its arguments.
    pub argv: Vec<String>,
    /// The complete environment of the process.
    #[serde(skip)]
    pub env: BTreeMap<String, String>,
    /// Variables that differ from the launcher's environment (`None`: removed).
    pub env_changes: BTreeMap<String, Option<String>>,
    /// Working directory (`None`: the launcher's).
    pub cwd: Option<PathBuf>,
    /// Where its output goes.
    pub output: OutputMode,
    /// `on_exit="shutdown"` was given.
    pub on_exit_shutdown: bool,
    /// Seconds from SIGINT to SIGTERM during shutdown.
    pub sigterm_timeout: f64,
    /// Seconds from SIGTERM to SIGKILL during shutdown.
    pub sigkill_timeout: f64,
    /// Set for `<node>`.
    pub node: Option<NodeInfo>,
    /// False in a dry run when the program was not found (the path shown is a guess).
    pub program_exists: bool,
    /// `file:line` of the element.
    pub source: String,
}

/// A file the launcher writes before starting the processes (parameter files).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GeneratedFile {
    /// Where.
    pub path: PathBuf,
    /// What.
    pub contents: String,
}

/// A declared launch argument and the value it got.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ArgumentInfo {
    /// Name.
    pub name: String,
    /// The default as written (`None`: required).
    pub default: Option<String>,
    /// Description.
    pub description: String,
    /// Allowed values (empty: any).
    pub choices: Vec<String>,
    /// The value used (`None` if required and not given, only when listing arguments).
    pub value: Option<String>,
    /// `file:line`.
    pub source: String,
}

/// Everything a launch file evaluates to.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Plan {
    /// The processes in start order.
    pub processes: Vec<ProcessPlan>,
    /// Files to write before starting them.
    pub files: Vec<GeneratedFile>,
    /// Declared arguments in declaration order.
    pub arguments: Vec<ArgumentInfo>,
    /// `<log>` messages and warnings, in order.
    pub messages: Vec<String>,
    /// The directory of the generated files.
    pub params_dir: PathBuf,
}

/// Quotes `s` for a POSIX shell when needed.
pub fn shell_quote(s: &str) -> String {
    let safe = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./:=@%+,^".contains(c));
    if safe {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// A command line for a shell.
pub fn shell_join(argv: &[String]) -> String {
    argv.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}

impl Plan {
    /// Human-readable dry-run output: each process's command line (copy-pasteable into a
    /// shell), its environment changes, and the parameter files it reads.
    pub fn render_text(&self) -> String {
        let mut s = String::new();
        for m in &self.messages {
            let _ = writeln!(s, "# {m}");
        }
        for p in &self.processes {
            let what = match &p.node {
                Some(n) => format!(
                    "node {}/{}",
                    n.package.as_deref().unwrap_or("-"),
                    n.executable
                ),
                None => "executable".to_string(),
            };
            let _ = writeln!(s, "# [{}] {what}, from {}", p.label, p.source);
            if !p.program_exists {
                let _ = writeln!(s, "#   warning: {} does not exist (not built?)", p.argv[0]);
            }
            for (k, v) in &p.env_changes {
                match v {
                    Some(v) => {
                        let _ = writeln!(s, "#   env {k}={}", shell_quote(v));
                    }
                    None => {
                        let _ = writeln!(s, "#   env -u {k}");
                    }
                }
            }
            if let Some(cwd) = &p.cwd {
                let _ = writeln!(s, "#   cwd {}", cwd.display());
            }
            for f in &self.files {
                let path = f.path.to_string_lossy();
                if p.argv.iter().any(|a| *a == path) {
                    let _ = writeln!(s, "#   {path}:");
                    for line in f.contents.lines() {
                        let _ = writeln!(s, "#     {line}");
                    }
                }
            }
            let _ = writeln!(s, "{}", shell_join(&p.argv));
        }
        s
    }

    /// The plan as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting() {
        assert_eq!(shell_quote("abc/d-e_f.g:=1"), "abc/d-e_f.g:=1");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_join(&["a".into(), "$x".into()]), "a '$x'");
    }
}
