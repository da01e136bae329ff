//! A parser for ROS 2 `.msg` and `.srv` interface files.
//!
//! Covers the grammar of `rosidl_adapter` that the interface files we ship use: primitive and
//! nested field types, fixed (`[N]`), bounded (`[<=N]`) and unbounded (`[]`) arrays, bounded
//! strings (`string<=N`), default values and constants (`TYPE NAME=value`), comments (`#`).
//!
//! ```
//! use hoppy_msgs::msg_spec::{parse_msg, Primitive, BaseType, Arity};
//! let spec = parse_msg("sensor_msgs", "std_msgs/Header header\nfloat64[] position # rad\n")?;
//! assert_eq!(spec.fields[0].name, "header");
//! assert_eq!(spec.fields[0].ty.base, BaseType::Nested("std_msgs/msg/Header".into()));
//! assert_eq!(spec.fields[1].ty.base, BaseType::Primitive(Primitive::Float64));
//! assert_eq!(spec.fields[1].ty.arity, Arity::Unbounded);
//! # Ok::<(), hoppy_msgs::MsgError>(())
//! ```

use std::fmt;

use crate::MsgError;

/// A primitive (built-in) field type of the ROS 2 interface language.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// `bool`
    Bool,
    /// `byte` (IDL `octet`)
    Byte,
    /// `char` (IDL `uint8`)
    Char,
    /// `float32`
    Float32,
    /// `float64`
    Float64,
    /// `int8`
    Int8,
    /// `uint8`
    UInt8,
    /// `int16`
    Int16,
    /// `uint16`
    UInt16,
    /// `int32`
    Int32,
    /// `uint32`
    UInt32,
    /// `int64`
    Int64,
    /// `uint64`
    UInt64,
    /// `string`
    String,
    /// `wstring`
    WString,
}

impl Primitive {
    /// Parses a primitive type keyword (`"float64"`), `None` for anything else.
    pub fn from_keyword(word: &str) -> Option<Self> {
        Some(match word {
            "bool" => Self::Bool,
            "byte" => Self::Byte,
            "char" => Self::Char,
            "float32" => Self::Float32,
            "float64" => Self::Float64,
            "int8" => Self::Int8,
            "uint8" => Self::UInt8,
            "int16" => Self::Int16,
            "uint16" => Self::UInt16,
            "int32" => Self::Int32,
            "uint32" => Self::UInt32,
            "int64" => Self::Int64,
            "uint64" => Self::UInt64,
            "string" => Self::String,
            "wstring" => Self::WString,
            _ => return None,
        })
    }

    /// The keyword as written in a `.msg` file.
    pub fn keyword(self) -> &'static str {
        match self {
            Self::Bool => "bool",
            Self::Byte => "byte",
            Self::Char => "char",
            Self::Float32 => "float32",
            Self::Float64 => "float64",
            Self::Int8 => "int8",
            Self::UInt8 => "uint8",
            Self::Int16 => "int16",
            Self::UInt16 => "uint16",
            Self::Int32 => "int32",
            Self::UInt32 => "uint32",
            Self::Int64 => "int64",
            Self::UInt64 => "uint64",
            Self::String => "string",
            Self::WString => "wstring",
        }
    }

    /// Whether two primitives have the same CDR encoding (`byte`, `char` and `uint8` are all
    /// one octet).
    pub fn same_wire_type(self, other: Self) -> bool {
        let octet = |p| matches!(p, Self::Byte | Self::Char | Self::UInt8);
        self == other || (octet(self) && octet(other))
    }
}

/// The element type of a field.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum BaseType {
    /// A built-in type.
    Primitive(Primitive),
    /// Another message, by its full ROS type name (`"std_msgs/msg/Header"`).
    Nested(String),
}

/// Whether a field is a single value or an array, and which kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Arity {
    /// One value.
    Single,
    /// `T[N]`: exactly N values (CDR: no length prefix).
    Fixed(u64),
    /// `T[<=N]`: up to N values.
    Bounded(u64),
    /// `T[]`: any number of values.
    Unbounded,
}

/// The full type of a field.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FieldType {
    /// Element type.
    pub base: BaseType,
    /// Array kind.
    pub arity: Arity,
    /// `N` of `string<=N` (0 when unbounded or not a string).
    pub string_bound: u64,
}

impl FieldType {
    /// A single primitive value.
    pub const fn primitive(p: Primitive) -> Self {
        Self {
            base: BaseType::Primitive(p),
            arity: Arity::Single,
            string_bound: 0,
        }
    }

    /// A single nested message.
    pub fn nested(type_name: &str) -> Self {
        Self {
            base: BaseType::Nested(type_name.to_string()),
            arity: Arity::Single,
            string_bound: 0,
        }
    }

    /// Whether two field types have the same CDR layout (see [`Primitive::same_wire_type`]).
    pub fn same_wire_type(&self, other: &Self) -> bool {
        let base = match (&self.base, &other.base) {
            (BaseType::Primitive(a), BaseType::Primitive(b)) => a.same_wire_type(*b),
            (a, b) => a == b,
        };
        base && self.arity == other.arity && self.string_bound == other.string_bound
    }
}

impl fmt::Display for FieldType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.base {
            BaseType::Primitive(p) => f.write_str(p.keyword())?,
            BaseType::Nested(n) => f.write_str(n)?,
        }
        if self.string_bound > 0 {
            write!(f, "<={}", self.string_bound)?;
        }
        match self.arity {
            Arity::Single => Ok(()),
            Arity::Fixed(n) => write!(f, "[{n}]"),
            Arity::Bounded(n) => write!(f, "[<={n}]"),
            Arity::Unbounded => f.write_str("[]"),
        }
    }
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSpec {
    /// Field name.
    pub name: String,
    /// Field type, nested names resolved to `pkg/msg/Type`.
    pub ty: FieldType,
    /// The nested type name exactly as written in the file (`"builtin_interfaces/Time"`),
    /// `None` for primitives. rosbag2 uses this spelling in its `MSG:` lines.
    pub nested_as_written: Option<String>,
    /// Default value text, if any.
    pub default: Option<String>,
}

/// One constant of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantSpec {
    /// Constant name.
    pub name: String,
    /// Constant type (always a primitive).
    pub ty: Primitive,
    /// Value text as written.
    pub value: String,
}

/// A parsed message.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MsgSpec {
    /// Fields in file (= CDR) order.
    pub fields: Vec<FieldSpec>,
    /// Constants in file order.
    pub constants: Vec<ConstantSpec>,
}

impl MsgSpec {
    /// Nested type names this message uses, as rosbag2 writes them in `MSG:` lines: as
    /// written, prefixed with the package for unqualified names, sorted and deduplicated.
    pub fn dependencies_as_written(&self, package: &str) -> Vec<String> {
        let mut deps: Vec<String> = self
            .fields
            .iter()
            .filter_map(|f| f.nested_as_written.as_ref())
            .map(|n| {
                if n.contains('/') {
                    n.clone()
                } else {
                    format!("{package}/{n}")
                }
            })
            .collect();
        deps.sort();
        deps.dedup();
        deps
    }
}

/// Resolves a nested type name as written to the full `pkg/msg/Type` form.
pub fn resolve_type_name(package: &str, written: &str) -> Result<String, MsgError> {
    let parts: Vec<&str> = written.split('/').collect();
    // rosidl: packages are `[a-z][a-z0-9_]*`, types are `[A-Z][A-Za-z0-9_]*`.
    let pkg = |s: &str| {
        s.starts_with(|c: char| c.is_ascii_lowercase())
            && s.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    };
    let ty = |s: &str| {
        s.starts_with(|c: char| c.is_ascii_uppercase())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    match parts.as_slice() {
        [t] if ty(t) => Ok(format!("{package}/msg/{t}")),
        [p, t] if pkg(p) && ty(t) => Ok(format!("{p}/msg/{t}")),
        [p, k, t] if pkg(p) && ty(t) && matches!(*k, "msg" | "srv") => Ok(format!("{p}/{k}/{t}")),
        _ => Err(MsgError::BadTypeName {
            name: written.to_string(),
        }),
    }
}

fn parse_err(line: usize, text: &str, reason: impl Into<String>) -> MsgError {
    MsgError::Parse {
        line,
        text: text.to_string(),
        reason: reason.into(),
    }
}

fn parse_u64(s: &str, line: usize, text: &str) -> Result<u64, MsgError> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| parse_err(line, text, format!("bad size `{s}`")))
}

/// Parses a type token such as `string<=8[<=3]` or `builtin_interfaces/Time`.
fn parse_type(
    package: &str,
    token: &str,
    line: usize,
    text: &str,
) -> Result<(FieldType, Option<String>), MsgError> {
    let (elem, arity) = match token.find('[') {
        Some(open) => {
            let inner = token[open..]
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .ok_or_else(|| parse_err(line, text, "unterminated array bracket"))?;
            let arity = if inner.is_empty() {
                Arity::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                Arity::Bounded(parse_u64(n, line, text)?)
            } else {
                Arity::Fixed(parse_u64(inner, line, text)?)
            };
            (&token[..open], arity)
        }
        None => (token, Arity::Single),
    };
    let (elem, string_bound) = match elem.split_once("<=") {
        Some((base, bound)) => (base, parse_u64(bound, line, text)?),
        None => (elem, 0),
    };
    if let Some(p) = Primitive::from_keyword(elem) {
        if string_bound > 0 && !matches!(p, Primitive::String | Primitive::WString) {
            return Err(parse_err(line, text, "only strings take a `<=N` bound"));
        }
        let ty = FieldType {
            base: BaseType::Primitive(p),
            arity,
            string_bound,
        };
        return Ok((ty, None));
    }
    if string_bound > 0 {
        return Err(parse_err(line, text, "only strings take a `<=N` bound"));
    }
    // Legacy ROS 1 names that rosidl still maps.
    let written = match elem {
        "time" => "builtin_interfaces/Time",
        "duration" => "builtin_interfaces/Duration",
        "Header" if package != "std_msgs" => "std_msgs/Header",
        other => other,
    };
    let full = resolve_type_name(package, written)
        .map_err(|_| parse_err(line, text, format!("unknown type `{elem}`")))?;
    let ty = FieldType {
        base: BaseType::Nested(full),
        arity,
        string_bound,
    };
    Ok((ty, Some(written.to_string())))
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Parses the text of a `.msg` file of package `package`.
pub fn parse_msg(package: &str, text: &str) -> Result<MsgSpec, MsgError> {
    let mut spec = MsgSpec::default();
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let split_at = line
            .find(char::is_whitespace)
            .ok_or_else(|| parse_err(line_no, raw, "expected `TYPE NAME`"))?;
        let (type_token, rest) = line.split_at(split_at);
        let rest = rest.trim_start();
        let (ty, written) = parse_type(package, type_token, line_no, raw)?;
        let name_end = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_end);
        if !is_identifier(name) {
            return Err(parse_err(line_no, raw, format!("bad name `{name}`")));
        }
        let after = after.trim_start();
        if let Some(value) = after.strip_prefix('=') {
            let BaseType::Primitive(p) = ty.base else {
                return Err(parse_err(line_no, raw, "constants must be primitive"));
            };
            if ty.arity != Arity::Single {
                return Err(parse_err(line_no, raw, "constants cannot be arrays"));
            }
            // String constants keep `#` (rosidl reads the rest of the line).
            let value = if matches!(p, Primitive::String | Primitive::WString) {
                value.trim()
            } else {
                strip_comment(value).trim()
            };
            spec.constants.push(ConstantSpec {
                name: name.to_string(),
                ty: p,
                value: value.to_string(),
            });
            continue;
        }
        let default = strip_comment(after).trim();
        spec.fields.push(FieldSpec {
            name: name.to_string(),
            ty,
            nested_as_written: written,
            default: (!default.is_empty()).then(|| default.to_string()),
        });
    }
    Ok(spec)
}

fn strip_comment(s: &str) -> &str {
    s.split_once('#').map_or(s, |(before, _)| before)
}

/// Splits the text of a `.srv` file at its `---` line into (request, response) texts.
pub fn split_srv(text: &str) -> Result<(&str, &str), MsgError> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.trim() == "---" {
            return Ok((&text[..offset], &text[offset + line.len()..]));
        }
        offset += line.len();
    }
    Err(MsgError::Parse {
        line: text.lines().count(),
        text: String::new(),
        reason: "a .srv file needs a `---` separator line".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_arrays_bounds_defaults_and_constants() {
        let text =
            "# comment\nuint8 A=1 # one\nstring S=a#b\nstring<=8[<=3] names\nint32[4] q 1 # d\n\
                    Header h\nfloat64 x 0.5\n";
        let spec = parse_msg("pkg", text).unwrap();
        assert_eq!(spec.constants.len(), 2);
        assert_eq!(spec.constants[0].value, "1");
        assert_eq!(spec.constants[1].value, "a#b");
        let names = &spec.fields[0];
        assert_eq!(names.ty.arity, Arity::Bounded(3));
        assert_eq!(names.ty.string_bound, 8);
        assert_eq!(names.ty.to_string(), "string<=8[<=3]");
        assert_eq!(spec.fields[1].ty.arity, Arity::Fixed(4));
        assert_eq!(spec.fields[1].default.as_deref(), Some("1"));
        assert_eq!(
            spec.fields[2].ty.base,
            BaseType::Nested("std_msgs/msg/Header".into())
        );
        assert_eq!(spec.fields[3].default.as_deref(), Some("0.5"));
    }

    #[test]
    fn rejects_malformed_lines_with_line_numbers() {
        for bad in [
            "float64",
            "float65 x",
            "int32[x] y",
            "uint8<=3 z",
            "a/b/c/d t",
            "int32 9x",
        ] {
            match parse_msg("pkg", &format!("\n{bad}\n")) {
                Err(MsgError::Parse { line, .. }) => assert_eq!(line, 2, "{bad}"),
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn splits_services() {
        let (rq, rs) = split_srv("int64 a\n---\nint64 sum\n").unwrap();
        assert_eq!(rq, "int64 a\n");
        assert_eq!(rs, "int64 sum\n");
        assert!(split_srv("int64 a\n").is_err());
    }

    #[test]
    fn octet_types_share_a_wire_type() {
        assert!(Primitive::Byte.same_wire_type(Primitive::UInt8));
        assert!(!Primitive::Int8.same_wire_type(Primitive::UInt8));
    }
}
