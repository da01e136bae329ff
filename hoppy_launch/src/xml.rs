//! Reading ROS 2 launch XML (the `launch_xml` frontend of Jazzy) into [`crate::ast`].
//!
//! Strict: every element and attribute must be one that `ros2 launch` accepts at that place
//! (anything else is an error naming it and its line), and elements that ROS 2 launch has but
//! this launcher does not implement are rejected with the reason.

use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::ast::*;
use crate::error::{LaunchError, Location, Result};
use crate::subst::{self, Template};
use crate::value::{ParamType, ParamValue};

/// Reads and parses a launch file.
pub fn read_file(path: &Path) -> Result<LaunchFile> {
    let text = std::fs::read_to_string(path).map_err(|source| LaunchError::Io {
        action: "read launch file",
        path: path.to_path_buf(),
        source,
    })?;
    parse_str(&text, path)
}

/// Parses launch XML text; `path` is used for locations in errors and entities.
pub fn parse_str(text: &str, path: &Path) -> Result<LaunchFile> {
    let doc = Document::parse(text).map_err(|e| LaunchError::Xml {
        at: Location {
            file: path.to_path_buf(),
            line: e.pos().row,
        },
        message: e.to_string(),
    })?;
    let r = Reader {
        doc: &doc,
        file: path.to_path_buf(),
    };
    let root = doc.root_element();
    if root.tag_name().name() != "launch" {
        return Err(LaunchError::Invalid {
            at: r.at(root),
            what: "root element".into(),
            reason: format!("expected <launch>, found <{}>", root.tag_name().name()),
        });
    }
    r.attrs(root, &["version"])?;
    Ok(LaunchFile {
        actions: r.actions(root, &[])?,
    })
}

/// Elements of ROS 2 launch XML that this launcher deliberately does not implement.
const UNSUPPORTED: &[(&str, &str)] = &[
    (
        "timer",
        "delayed actions need launch's event loop; start the process directly",
    ),
    (
        "ros_timer",
        "delayed actions need launch's event loop; start the process directly",
    ),
    (
        "shutdown",
        "every process already stops the launch when it exits",
    ),
    ("node_container", "composable nodes need rclcpp_components"),
    (
        "load_composable_node",
        "composable nodes need rclcpp_components",
    ),
    (
        "set_use_sim_time",
        "it needs a running rclpy node; use <set_parameter name=\"use_sim_time\">",
    ),
    ("set_ros_log_dir", "log directories follow ROS_LOG_DIR"),
    ("append_env", "use <set_env> with $(env NAME) in the value"),
    (
        "reset",
        "use <group scoped=\"true\" forwarding=\"false\"> with <keep>",
    ),
    ("reset_env", "use a scoped <group>"),
];

const ACTION_TAGS: &[&str] = &[
    "arg",
    "let",
    "include",
    "group",
    "push-ros-namespace",
    "push_ros_namespace",
    "set_env",
    "unset_env",
    "set_parameter",
    "set_parameters_from_file",
    "set_remap",
    "log",
    "node",
    "executable",
];

const PROCESS_ATTRS: &[&str] = &[
    "cwd",
    "on_exit",
    "launch-prefix",
    "output",
    "respawn",
    "respawn_delay",
    "respawn_max_retries",
    "sigterm_timeout",
    "sigkill_timeout",
    "shell",
    "emulate_tty",
    "if",
    "unless",
];

struct Reader<'a, 'i> {
    doc: &'a Document<'i>,
    file: PathBuf,
}

impl Reader<'_, '_> {
    fn at(&self, n: Node) -> Location {
        Location {
            file: self.file.clone(),
            line: self.doc.text_pos_at(n.range().start).row,
        }
    }

    /// Checks that `n` has only `allowed` attributes.
    fn attrs(&self, n: Node, allowed: &[&str]) -> Result<()> {
        for a in n.attributes() {
            if !allowed.contains(&a.name()) {
                return Err(LaunchError::UnknownAttribute {
                    at: self.at(n),
                    element: n.tag_name().name().to_string(),
                    attribute: a.name().to_string(),
                    allowed: allowed.join(", "),
                });
            }
        }
        Ok(())
    }

    /// Child elements, rejecting non-blank text and elements outside `allowed`.
    fn children<'n>(&self, n: Node<'n, 'n>, allowed: &[&str]) -> Result<Vec<Node<'n, 'n>>> {
        let mut out = Vec::new();
        for c in n.children() {
            if c.is_text() {
                if c.text().is_some_and(|t| !t.trim().is_empty()) {
                    return Err(LaunchError::Invalid {
                        at: self.at(c),
                        what: format!("content of <{}>", n.tag_name().name()),
                        reason: "text is not allowed here".into(),
                    });
                }
                continue;
            }
            if !c.is_element() {
                continue;
            }
            let tag = c.tag_name().name();
            if !allowed.contains(&tag) {
                return Err(self.unknown_element(c, n));
            }
            out.push(c);
        }
        Ok(out)
    }

    fn unknown_element(&self, c: Node, parent: Node) -> LaunchError {
        let tag = c.tag_name().name();
        if let Some((_, reason)) = UNSUPPORTED.iter().find(|(t, _)| *t == tag) {
            return LaunchError::Unsupported {
                at: self.at(c),
                what: format!("<{tag}>"),
                reason: (*reason).to_string(),
            };
        }
        LaunchError::UnknownElement {
            at: self.at(c),
            element: tag.to_string(),
            parent: parent.tag_name().name().to_string(),
        }
    }

    fn required<'n>(&self, n: Node<'n, 'n>, attr: &str) -> Result<&'n str> {
        n.attribute(attr)
            .ok_or_else(|| LaunchError::MissingAttribute {
                at: self.at(n),
                element: n.tag_name().name().to_string(),
                attribute: attr.to_string(),
            })
    }

    fn template(&self, n: Node, attr: &str, text: &str) -> Result<Template> {
        subst::parse(text).map_err(|reason| LaunchError::Invalid {
            at: self.at(n),
            what: format!("substitution in `{attr}=\"{text}\"`"),
            reason,
        })
    }

    fn req_template(&self, n: Node, attr: &str) -> Result<Template> {
        let v = self.required(n, attr)?;
        self.template(n, attr, v)
    }

    fn opt_template(&self, n: Node, attr: &str) -> Result<Option<Template>> {
        n.attribute(attr)
            .map(|v| self.template(n, attr, v))
            .transpose()
    }

    fn opt_bool(&self, n: Node, attr: &str) -> Result<Option<bool>> {
        let Some(v) = n.attribute(attr) else {
            return Ok(None);
        };
        match ParamValue::coerce(v, Some(ParamType::Bool)) {
            Ok(ParamValue::Bool(b)) => Ok(Some(b)),
            _ => Err(LaunchError::Invalid {
                at: self.at(n),
                what: format!("value of `{attr}`"),
                reason: format!("`{v}` is not true, false, 1 or 0"),
            }),
        }
    }

    fn opt_seconds(&self, n: Node, attr: &str) -> Result<Option<f64>> {
        let Some(v) = n.attribute(attr) else {
            return Ok(None);
        };
        match ParamValue::coerce(v, Some(ParamType::Float)) {
            Ok(ParamValue::Float(s)) if s >= 0.0 => Ok(Some(s)),
            _ => Err(LaunchError::Invalid {
                at: self.at(n),
                what: format!("value of `{attr}`"),
                reason: format!("`{v}` is not a non-negative number of seconds"),
            }),
        }
    }

    fn condition(&self, n: Node) -> Result<Option<Condition>> {
        match (n.attribute("if"), n.attribute("unless")) {
            (Some(_), Some(_)) => Err(LaunchError::Invalid {
                at: self.at(n),
                what: "condition".into(),
                reason: "`if` and `unless` cannot be used together".into(),
            }),
            (Some(c), None) => Ok(Some(Condition::If(self.template(n, "if", c)?))),
            (None, Some(c)) => Ok(Some(Condition::Unless(self.template(n, "unless", c)?))),
            (None, None) => Ok(None),
        }
    }

    /// The action children of `n` (plus `extra` tags, which the caller handles and skips).
    fn actions(&self, n: Node, extra: &[&str]) -> Result<Vec<Entity>> {
        let allowed: Vec<&str> = ACTION_TAGS.iter().chain(extra).copied().collect();
        let mut out = Vec::new();
        for c in self.children(n, &allowed)? {
            if extra.contains(&c.tag_name().name()) {
                continue;
            }
            out.push(self.action(c)?);
        }
        Ok(out)
    }

    fn action(&self, n: Node) -> Result<Entity> {
        let tag = n.tag_name().name();
        let action = match tag {
            "arg" => {
                self.attrs(n, &["name", "default", "description", "if", "unless"])?;
                let mut choices = Vec::new();
                for c in self.children(n, &["choice"])? {
                    self.attrs(c, &["value"])?;
                    self.children(c, &[])?;
                    choices.push(self.required(c, "value")?.to_string());
                }
                Action::Arg(ArgDecl {
                    name: self.required(n, "name")?.to_string(),
                    default: self.opt_template(n, "default")?,
                    description: n
                        .attribute("description")
                        .unwrap_or("no description given")
                        .to_string(),
                    choices,
                })
            }
            "let" => {
                self.attrs(n, &["name", "value", "if", "unless"])?;
                self.children(n, &[])?;
                Action::Let {
                    name: self.req_template(n, "name")?,
                    value: self.req_template(n, "value")?,
                }
            }
            "include" => {
                self.attrs(n, &["file", "if", "unless"])?;
                let mut args = Vec::new();
                for c in self.children(n, &["arg"])? {
                    self.attrs(c, &["name", "value"])?;
                    self.children(c, &[])?;
                    args.push((
                        self.req_template(c, "name")?,
                        self.req_template(c, "value")?,
                    ));
                }
                Action::Include {
                    file: self.req_template(n, "file")?,
                    args,
                }
            }
            "group" => {
                self.attrs(n, &["scoped", "forwarding", "if", "unless"])?;
                let mut keep = Vec::new();
                for c in self.children(n, &[ACTION_TAGS, &["keep"]].concat())? {
                    if c.tag_name().name() == "keep" {
                        self.attrs(c, &["name", "value"])?;
                        self.children(c, &[])?;
                        keep.push((
                            self.req_template(c, "name")?,
                            self.req_template(c, "value")?,
                        ));
                    }
                }
                Action::Group {
                    scoped: self.opt_bool(n, "scoped")?.unwrap_or(true),
                    forwarding: self.opt_bool(n, "forwarding")?.unwrap_or(true),
                    keep,
                    body: self.actions(n, &["keep"])?,
                }
            }
            "push-ros-namespace" | "push_ros_namespace" => {
                self.attrs(n, &["namespace", "if", "unless"])?;
                self.children(n, &[])?;
                Action::PushNamespace(self.req_template(n, "namespace")?)
            }
            "set_env" => {
                self.attrs(n, &["name", "value", "if", "unless"])?;
                self.children(n, &[])?;
                Action::SetEnv {
                    name: self.req_template(n, "name")?,
                    value: self.req_template(n, "value")?,
                }
            }
            "unset_env" => {
                self.attrs(n, &["name", "if", "unless"])?;
                self.children(n, &[])?;
                Action::UnsetEnv(self.req_template(n, "name")?)
            }
            "set_parameter" => {
                self.attrs(n, &["name", "value", "if", "unless"])?;
                self.children(n, &[])?;
                let raw = self.required(n, "value")?;
                Action::SetParameter {
                    name: self.req_template(n, "name")?,
                    value: self.value_spec(n, raw, None)?,
                }
            }
            "set_parameters_from_file" => {
                self.attrs(n, &["filename", "if", "unless"])?;
                self.children(n, &[])?;
                Action::SetParametersFromFile(self.req_template(n, "filename")?)
            }
            "set_remap" => {
                self.attrs(n, &["from", "to", "if", "unless"])?;
                self.children(n, &[])?;
                Action::SetRemap {
                    from: self.req_template(n, "from")?,
                    to: self.req_template(n, "to")?,
                }
            }
            "log" => {
                self.attrs(n, &["message", "if", "unless"])?;
                self.children(n, &[])?;
                Action::Log(self.req_template(n, "message")?)
            }
            "executable" => {
                self.attrs(n, &[PROCESS_ATTRS, &["cmd", "name"]].concat())?;
                let mut p = self.process(n, &["env"])?;
                p.cmd = Some(self.req_template(n, "cmd")?);
                p.label = self.opt_template(n, "name")?;
                Action::Process(Box::new(p))
            }
            "node" => {
                let node_attrs = [
                    "pkg",
                    "exec",
                    "name",
                    "namespace",
                    "exec_name",
                    "args",
                    "ros_args",
                ];
                self.attrs(n, &[PROCESS_ATTRS, &node_attrs].concat())?;
                let mut p = self.process(n, &["env", "param", "remap"])?;
                p.label = self.opt_template(n, "exec_name")?;
                let mut node = NodeSpec {
                    package: self.opt_template(n, "pkg")?,
                    executable: self.req_template(n, "exec")?,
                    name: self.opt_template(n, "name")?,
                    namespace: self.opt_template(n, "namespace")?,
                    args: self.opt_template(n, "args")?,
                    ros_args: self.opt_template(n, "ros_args")?,
                    params: Vec::new(),
                    remaps: Vec::new(),
                };
                for c in self.children(n, &["env", "param", "remap"])? {
                    match c.tag_name().name() {
                        "param" => node.params.push(self.param(c)?),
                        "remap" => {
                            self.attrs(c, &["from", "to"])?;
                            self.children(c, &[])?;
                            node.remaps
                                .push((self.req_template(c, "from")?, self.req_template(c, "to")?));
                        }
                        _ => {}
                    }
                }
                p.node = Some(node);
                Action::Process(Box::new(p))
            }
            _ => return Err(self.unknown_element(n, n.parent_element().unwrap_or(n))),
        };
        Ok(Entity {
            at: self.at(n),
            condition: self.condition(n)?,
            action,
        })
    }

    /// The `ExecuteProcess` attributes and `<env>` children (others in `children` are left
    /// to the caller).
    fn process(&self, n: Node, children: &[&str]) -> Result<ProcessSpec> {
        let on_exit_shutdown = match n.attribute("on_exit") {
            None => false,
            Some("shutdown") => true,
            Some(other) => {
                return Err(LaunchError::Invalid {
                    at: self.at(n),
                    what: "value of `on_exit`".into(),
                    reason: format!("`{other}`: only `shutdown` is supported (as in ROS 2 launch)"),
                })
            }
        };
        let mut env = Vec::new();
        for c in self.children(n, children)? {
            if c.tag_name().name() == "env" {
                self.attrs(c, &["name", "value"])?;
                self.children(c, &[])?;
                env.push((
                    self.req_template(c, "name")?,
                    self.req_template(c, "value")?,
                ));
            }
        }
        // Accepted for compatibility; pipes are used either way.
        let _ = self.opt_bool(n, "emulate_tty")?;
        Ok(ProcessSpec {
            node: None,
            cmd: None,
            label: None,
            cwd: self.opt_template(n, "cwd")?,
            launch_prefix: self.opt_template(n, "launch-prefix")?,
            output: self.opt_template(n, "output")?,
            on_exit_shutdown,
            respawn: self.opt_template(n, "respawn")?,
            sigterm_timeout: self.opt_seconds(n, "sigterm_timeout")?,
            sigkill_timeout: self.opt_seconds(n, "sigkill_timeout")?,
            shell: self.opt_bool(n, "shell")?.unwrap_or(false),
            env,
        })
    }

    /// A `value=` as launch reads it: typed first (YAML rules, or `type=`), substitutions
    /// parsed only in what is still a string.
    fn value_spec(&self, n: Node, raw: &str, ty: Option<ParamType>) -> Result<ValueSpec> {
        let invalid = |reason: String| LaunchError::Invalid {
            at: self.at(n),
            what: format!("parameter value `{raw}`"),
            reason,
        };
        let text = match ty {
            None if raw.is_empty() => {
                return Ok(ValueSpec::Literal(ParamValue::Str(String::new())))
            }
            None => match ParamValue::from_yaml(raw).map_err(invalid)? {
                ParamValue::Str(s) => s,
                v @ ParamValue::StrList(_) => {
                    if raw.contains("$(") {
                        return Err(invalid(
                            "substitutions inside a list are not supported; use value-sep".into(),
                        ));
                    }
                    return Ok(ValueSpec::Literal(v));
                }
                v => return Ok(ValueSpec::Literal(v)),
            },
            Some(_) => raw.to_string(),
        };
        let t = self.template(n, "value", &text)?;
        match subst::literal_text(&t) {
            Some(lit) if ty.is_some() => ParamValue::coerce(&lit, ty)
                .map(ValueSpec::Literal)
                .map_err(invalid),
            Some(lit) => Ok(ValueSpec::Literal(ParamValue::Str(lit))),
            None => Ok(ValueSpec::Template(t, ty)),
        }
    }

    fn param(&self, n: Node) -> Result<ParamSpec> {
        self.attrs(
            n,
            &["name", "value", "type", "value-sep", "from", "allow_substs"],
        )?;
        let at = self.at(n);
        match (n.attribute("from"), n.attribute("name")) {
            (Some(_), Some(_)) => Err(LaunchError::Invalid {
                at,
                what: "<param>".into(),
                reason: "`name` and `from` are mutually exclusive".into(),
            }),
            (Some(_), None) => {
                for a in ["value", "type", "value-sep"] {
                    if n.attribute(a).is_some() {
                        return Err(LaunchError::Invalid {
                            at,
                            what: "<param from>".into(),
                            reason: format!("`{a}` cannot be used with `from`"),
                        });
                    }
                }
                self.children(n, &[])?;
                Ok(ParamSpec::File {
                    at,
                    from: self.req_template(n, "from")?,
                    allow_substs: self.opt_template(n, "allow_substs")?,
                })
            }
            (None, Some(_)) => {
                if n.attribute("allow_substs").is_some() {
                    return Err(LaunchError::Invalid {
                        at,
                        what: "<param>".into(),
                        reason: "`allow_substs` can only be used with `from`".into(),
                    });
                }
                Ok(ParamSpec::Entry(self.entry(n)?))
            }
            (None, None) => Err(LaunchError::MissingAttribute {
                at,
                element: "param".into(),
                attribute: "name (or from)".into(),
            }),
        }
    }

    fn entry(&self, n: Node) -> Result<ParamEntry> {
        self.attrs(n, &["name", "value", "type", "value-sep"])?;
        let at = self.at(n);
        let name = self.req_template(n, "name")?;
        let ty = match n.attribute("type") {
            Some(t) => ParamType::parse(t).map_err(|reason| LaunchError::Invalid {
                at: at.clone(),
                what: "parameter type".into(),
                reason,
            })?,
            None => None,
        };
        let nested = self.children(n, &["param"])?;
        let kind = match n.attribute("value") {
            Some(_) if !nested.is_empty() => {
                return Err(LaunchError::Invalid {
                    at,
                    what: "<param>".into(),
                    reason: "a value and nested parameters are mutually exclusive".into(),
                })
            }
            Some(raw) => match n.attribute("value-sep") {
                Some(sep) if !sep.is_empty() => {
                    let scalar_ty = ty.map(|t| match t {
                        ParamType::ListOfStr => ParamType::Str,
                        ParamType::ListOfInt => ParamType::Int,
                        ParamType::ListOfFloat => ParamType::Float,
                        ParamType::ListOfBool => ParamType::Bool,
                        other => other,
                    });
                    let items = raw
                        .split(sep)
                        .map(|item| self.value_spec(n, item, scalar_ty))
                        .collect::<Result<Vec<_>>>()?;
                    ParamEntryKind::Value(ValueSpec::List(items, ty))
                }
                _ => ParamEntryKind::Value(self.value_spec(n, raw, ty)?),
            },
            None if !nested.is_empty() => {
                if ty.is_some() {
                    return Err(LaunchError::Invalid {
                        at,
                        what: "<param>".into(),
                        reason: "`type` cannot be used with nested parameters".into(),
                    });
                }
                ParamEntryKind::Nested(
                    nested
                        .into_iter()
                        .map(|c| self.entry(c))
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            None => {
                return Err(LaunchError::MissingAttribute {
                    at,
                    element: "param".into(),
                    attribute: "value (or nested <param>s)".into(),
                })
            }
        };
        Ok(ParamEntry { at, name, kind })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(xml: &str) -> Result<LaunchFile> {
        parse_str(xml, Path::new("t.launch.xml"))
    }

    #[test]
    fn unknown_element_names_it_and_its_line() {
        let err = parse("<launch>\n  <arg name=\"a\"/>\n  <nod pkg=\"x\" exec=\"y\"/>\n</launch>")
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("t.launch.xml:3"), "{msg}");
        assert!(msg.contains("<nod>"), "{msg}");
    }

    #[test]
    fn unknown_attribute_names_it_and_its_line() {
        let err =
            parse("<launch>\n\n<node pkg=\"p\" exec=\"e\" nmae=\"x\"/></launch>").unwrap_err();
        match err {
            LaunchError::UnknownAttribute {
                at,
                attribute,
                element,
                ..
            } => {
                assert_eq!(at.line, 3);
                assert_eq!(attribute, "nmae");
                assert_eq!(element, "node");
            }
            other => panic!("unexpected {other}"),
        }
        // `if` on a <param> is not accepted by ROS 2 launch either.
        let err = parse(
            "<launch><node exec=\"e\"><param name=\"a\" value=\"1\" if=\"true\"/></node></launch>",
        )
        .unwrap_err();
        assert!(
            matches!(err, LaunchError::UnknownAttribute { ref attribute, .. } if attribute == "if")
        );
    }

    #[test]
    fn unsupported_elements_say_why() {
        let err = parse("<launch><timer period=\"1\"/></launch>").unwrap_err();
        assert!(
            matches!(err, LaunchError::Unsupported { ref what, .. } if what == "<timer>"),
            "{err}"
        );
    }

    #[test]
    fn missing_attributes_and_bad_values() {
        assert!(matches!(
            parse("<launch><node pkg=\"p\"/></launch>"),
            Err(LaunchError::MissingAttribute { ref attribute, .. }) if attribute == "exec"
        ));
        assert!(matches!(
            parse("<launch><group scoped=\"maybe\"/></launch>"),
            Err(LaunchError::Invalid { .. })
        ));
        assert!(matches!(
            parse("<launch><node exec=\"e\" on_exit=\"restart\"/></launch>"),
            Err(LaunchError::Invalid { .. })
        ));
        assert!(matches!(
            parse("<launch><let name=\"a\" value=\"$(var b\"/></launch>"),
            Err(LaunchError::Invalid { .. })
        ));
        assert!(matches!(
            parse("<robot/>"),
            Err(LaunchError::Invalid { .. })
        ));
        assert!(matches!(
            parse("<launch><arg"),
            Err(LaunchError::Xml { .. })
        ));
        assert!(matches!(
            parse("<launch>text</launch>"),
            Err(LaunchError::Invalid { .. })
        ));
    }

    #[test]
    fn param_values_are_typed_as_launch_does() {
        let f = parse(
            "<launch><node exec=\"e\">\
               <param name=\"rate\" value=\"1000\"/>\
               <param name=\"speed\" value=\"1\" type=\"float\"/>\
               <param name=\"port\" value=\"'1'\"/>\
               <param name=\"s\" value=\"$(var speed)\"/>\
               <param name=\"g\"><param name=\"kp\" value=\"0.5\"/></param>\
               <param from=\"f.yaml\"/>\
             </node></launch>",
        )
        .unwrap();
        let Action::Process(p) = &f.actions[0].action else {
            panic!()
        };
        let params = &p.node.as_ref().unwrap().params;
        let value = |i: usize| match &params[i] {
            ParamSpec::Entry(ParamEntry {
                kind: ParamEntryKind::Value(v),
                ..
            }) => v.clone(),
            _ => panic!(),
        };
        assert!(matches!(
            value(0),
            ValueSpec::Literal(ParamValue::Int(1000))
        ));
        assert!(matches!(value(1), ValueSpec::Literal(ParamValue::Float(f)) if f == 1.0));
        assert!(matches!(value(2), ValueSpec::Literal(ParamValue::Str(ref s)) if s == "1"));
        assert!(matches!(value(3), ValueSpec::Template(_, None)));
        assert!(
            matches!(&params[4], ParamSpec::Entry(ParamEntry { kind: ParamEntryKind::Nested(n), .. }) if n.len() == 1)
        );
        assert!(matches!(&params[5], ParamSpec::File { .. }));
    }
}
