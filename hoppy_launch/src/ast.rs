//! A launch file as read from XML, before evaluation: actions with their unevaluated
//! substitution templates and the line each came from.

use crate::error::Location;
use crate::subst::Template;
use crate::value::{ParamType, ParamValue};

/// A parsed launch file.
#[derive(Debug, Clone)]
pub struct LaunchFile {
    /// Its top-level actions, in order.
    pub actions: Vec<Entity>,
}

/// One action with its condition and location.
#[derive(Debug, Clone)]
pub struct Entity {
    /// Where the element starts.
    pub at: Location,
    /// `if=` / `unless=`.
    pub condition: Option<Condition>,
    /// What it does.
    pub action: Action,
}

/// An `if` or `unless` attribute.
#[derive(Debug, Clone)]
pub enum Condition {
    /// Run when the expression is true.
    If(Template),
    /// Run when the expression is false.
    Unless(Template),
}

/// The actions of ROS 2 launch XML that this launcher implements.
#[derive(Debug, Clone)]
pub enum Action {
    /// `<arg name default description>` with `<choice value>` children.
    Arg(ArgDecl),
    /// `<let name value>`.
    Let {
        /// Configuration name.
        name: Template,
        /// Its value.
        value: Template,
    },
    /// `<include file>` with `<arg name value>` children.
    Include {
        /// The file to include.
        file: Template,
        /// Arguments set before including.
        args: Vec<(Template, Template)>,
    },
    /// `<group scoped forwarding>` with `<keep name value>` and actions.
    Group {
        /// Configurations, environment, namespace, global parameters and remaps are restored
        /// after the group (default true).
        scoped: bool,
        /// The group sees the configurations of the enclosing scope (default true).
        forwarding: bool,
        /// `<keep>` children: configurations set (and, without forwarding, the only ones kept).
        keep: Vec<(Template, Template)>,
        /// The group's actions.
        body: Vec<Entity>,
    },
    /// `<push-ros-namespace namespace>` (or `push_ros_namespace`).
    PushNamespace(Template),
    /// `<set_env name value>`.
    SetEnv {
        /// Variable.
        name: Template,
        /// Value.
        value: Template,
    },
    /// `<unset_env name>`.
    UnsetEnv(Template),
    /// `<set_parameter name value>`: a parameter for every later node in scope (`-p`).
    SetParameter {
        /// Parameter name.
        name: Template,
        /// Its value.
        value: ValueSpec,
    },
    /// `<set_parameters_from_file filename>`: a parameter file for every later node in scope.
    SetParametersFromFile(Template),
    /// `<set_remap from to>`: a remap for every later node in scope.
    SetRemap {
        /// Name to remap.
        from: Template,
        /// Replacement.
        to: Template,
    },
    /// `<log message>`.
    Log(Template),
    /// `<node>` or `<executable>`.
    Process(Box<ProcessSpec>),
}

/// `<arg>`.
#[derive(Debug, Clone)]
pub struct ArgDecl {
    /// Name (no substitutions).
    pub name: String,
    /// Default value.
    pub default: Option<Template>,
    /// Description (plain text).
    pub description: String,
    /// Allowed values (empty: any).
    pub choices: Vec<String>,
}

/// What `<node>` and `<executable>` share (the attributes of launch's `ExecuteProcess`).
#[derive(Debug, Clone)]
pub struct ProcessSpec {
    /// Node-specific parts (`None` for `<executable>`).
    pub node: Option<NodeSpec>,
    /// `<executable cmd>`.
    pub cmd: Option<Template>,
    /// The label's base (`<executable name>`, `<node exec_name>`); default: program basename.
    pub label: Option<Template>,
    /// `cwd`.
    pub cwd: Option<Template>,
    /// `launch-prefix` (e.g. `gdb -ex run --args`).
    pub launch_prefix: Option<Template>,
    /// `output`: `screen`, `log` or `both` (launch's default is `log`).
    pub output: Option<Template>,
    /// `on_exit="shutdown"`.
    pub on_exit_shutdown: bool,
    /// `respawn` (only `false` is supported).
    pub respawn: Option<Template>,
    /// `sigterm_timeout` (s).
    pub sigterm_timeout: Option<f64>,
    /// `sigkill_timeout` (s).
    pub sigkill_timeout: Option<f64>,
    /// `shell="true"`: run the joined command line through `/bin/sh -c`.
    pub shell: bool,
    /// `<env name value>` children.
    pub env: Vec<(Template, Template)>,
}

/// The node-specific parts of `<node>`.
#[derive(Debug, Clone)]
pub struct NodeSpec {
    /// `pkg`.
    pub package: Option<Template>,
    /// `exec`.
    pub executable: Template,
    /// `name` (passed as `-r __node:=`).
    pub name: Option<Template>,
    /// `namespace` (passed as `-r __ns:=`, prefixed by pushed namespaces if relative).
    pub namespace: Option<Template>,
    /// `args`: arguments before `--ros-args`.
    pub args: Option<Template>,
    /// `ros_args`: extra ROS arguments.
    pub ros_args: Option<Template>,
    /// `<param>` children in order.
    pub params: Vec<ParamSpec>,
    /// `<remap from to>` children in order.
    pub remaps: Vec<(Template, Template)>,
}

/// One `<param>` child of `<node>`.
#[derive(Debug, Clone)]
pub enum ParamSpec {
    /// `<param from="file.yaml" [allow_substs]>`.
    File {
        /// Where it is written.
        at: Location,
        /// The file.
        from: Template,
        /// Substitute `$(...)` inside the file first.
        allow_substs: Option<Template>,
    },
    /// `<param name value>` or `<param name>` with nested `<param>`s.
    Entry(ParamEntry),
}

/// A named parameter or a nested group of them.
#[derive(Debug, Clone)]
pub struct ParamEntry {
    /// Where it is written.
    pub at: Location,
    /// The name (nested names join with `.` in the node).
    pub name: Template,
    /// A value, or nested entries.
    pub kind: ParamEntryKind,
}

/// Value or nested parameters.
#[derive(Debug, Clone)]
pub enum ParamEntryKind {
    /// `value=`.
    Value(ValueSpec),
    /// Nested `<param>` children.
    Nested(Vec<ParamEntry>),
}

/// A parameter value as written.
#[derive(Debug, Clone)]
pub enum ValueSpec {
    /// Already typed at read time (no substitution in it).
    Literal(ParamValue),
    /// Contains substitutions: evaluated, then typed by `type` (YAML rules when `None`).
    Template(Template, Option<ParamType>),
    /// `value-sep`: items evaluated and typed one by one into a list.
    List(Vec<ValueSpec>, Option<ParamType>),
}
