//! Type descriptions, RIHS01 type hashes (REP-2011) and `ros2msg` full definitions.
//!
//! The hash is computed the way `rosidl_generator_type_description` does in Jazzy: the type's
//! `TypeDescription` (its fields plus every referenced type, sorted by name, default values
//! left out) is written as JSON with `", "` and `": "` separators and hashed with SHA-256.
//!
//! The full definition is what rosbag2 (`LocalMessageDefinitionSource`) stores as a `ros2msg`
//! schema: the type's `.msg` text, then for each dependency (depth first, each once, in sorted
//! order) a line of 80 `=`, a `MSG: pkg/Type` line and that type's text.
//!
//! ```
//! let hash = hoppy_msgs::type_description::type_hash("std_msgs/msg/String")?;
//! assert_eq!(hash, "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18");
//! # Ok::<(), hoppy_msgs::MsgError>(())
//! ```

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::sync::{Mutex, OnceLock};

use sha2::{Digest, Sha256};

use crate::msg_spec::{parse_msg, split_srv, Arity, BaseType, FieldType, MsgSpec, Primitive};
use crate::registry::interface_file;
use crate::MsgError;

/// The line rosbag2 puts between definitions in a `ros2msg` schema (80 `=`).
pub const DEFINITION_SEPARATOR: &str =
    "================================================================================";

/// A message's definition text and its parsed form.
#[derive(Debug, Clone)]
pub struct MessageSource {
    /// Package the message belongs to (resolves unqualified nested names).
    pub package: String,
    /// Definition text (for a service request or response: its half of the `.srv`).
    pub text: String,
    /// Parsed fields and constants.
    pub spec: MsgSpec,
}

fn split_type_name(type_name: &str) -> Result<(&str, &str, &str), MsgError> {
    let mut parts = type_name.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(p), Some(k), Some(t), None) if !p.is_empty() && !t.is_empty() => Ok((p, k, t)),
        _ => Err(MsgError::BadTypeName {
            name: type_name.to_string(),
        }),
    }
}

/// Finds and parses the definition of a message type: `pkg/msg/Type`, or the request or
/// response half of a service, `pkg/srv/Type_Request` / `pkg/srv/Type_Response`.
pub fn message_source(type_name: &str) -> Result<MessageSource, MsgError> {
    let unknown = || MsgError::UnknownType {
        name: type_name.to_string(),
    };
    let (package, kind, name) = split_type_name(type_name)?;
    let text = match kind {
        "msg" => interface_file(type_name).ok_or_else(unknown)?.text,
        "srv" => {
            let (service, request) = if let Some(s) = name.strip_suffix("_Request") {
                (s, true)
            } else if let Some(s) = name.strip_suffix("_Response") {
                (s, false)
            } else {
                return Err(unknown());
            };
            let file = interface_file(&format!("{package}/srv/{service}")).ok_or_else(unknown)?;
            let (rq, rs) = split_srv(file.text)?;
            if request {
                rq
            } else {
                rs
            }
        }
        _ => return Err(unknown()),
    };
    let spec = parse_msg(package, text).map_err(|e| MsgError::InFile {
        name: type_name.to_string(),
        source: Box::new(e),
    })?;
    Ok(MessageSource {
        package: package.to_string(),
        text: text.to_string(),
        spec,
    })
}

/// One field of a type description.
#[derive(Debug, Clone, PartialEq)]
pub struct DescribedField {
    /// Field name.
    pub name: String,
    /// Field type.
    pub ty: FieldType,
}

/// `type_description_interfaces/msg/IndividualTypeDescription`, default values left out.
#[derive(Debug, Clone, PartialEq)]
pub struct IndividualTypeDescription {
    /// Full type name, `pkg/msg/Type`.
    pub type_name: String,
    /// Fields in order.
    pub fields: Vec<DescribedField>,
}

/// `type_description_interfaces/msg/TypeDescription`: a type and all types it references.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeDescription {
    /// The described type.
    pub type_description: IndividualTypeDescription,
    /// Every type it references (transitively), sorted by name.
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}

/// The `FieldType.type_id` that rosidl assigns to a field type.
pub fn field_type_id(ty: &FieldType) -> u8 {
    let base = match &ty.base {
        BaseType::Nested(_) => 1,
        BaseType::Primitive(p) => match p {
            Primitive::Int8 => 2,
            Primitive::UInt8 | Primitive::Char => 3,
            Primitive::Int16 => 4,
            Primitive::UInt16 => 5,
            Primitive::Int32 => 6,
            Primitive::UInt32 => 7,
            Primitive::Int64 => 8,
            Primitive::UInt64 => 9,
            Primitive::Float32 => 10,
            Primitive::Float64 => 11,
            Primitive::Bool => 15,
            Primitive::Byte => 16,
            Primitive::String if ty.string_bound > 0 => 21,
            Primitive::String => 17,
            Primitive::WString if ty.string_bound > 0 => 22,
            Primitive::WString => 18,
        },
    };
    base + match ty.arity {
        Arity::Single => 0,
        Arity::Fixed(_) => 48,
        Arity::Bounded(_) => 96,
        Arity::Unbounded => 144,
    }
}

fn individual_for_message(type_name: &str) -> Result<IndividualTypeDescription, MsgError> {
    let source = message_source(type_name)?;
    let mut fields: Vec<DescribedField> = source
        .spec
        .fields
        .into_iter()
        .map(|f| DescribedField {
            name: f.name,
            ty: f.ty,
        })
        .collect();
    if fields.is_empty() {
        // rosidl gives empty structures one placeholder member.
        fields.push(DescribedField {
            name: "structure_needs_at_least_one_member".into(),
            ty: FieldType::primitive(Primitive::UInt8),
        });
    }
    Ok(IndividualTypeDescription {
        type_name: type_name.to_string(),
        fields,
    })
}

fn nested_field(name: &str, type_name: &str, arity: Arity) -> DescribedField {
    DescribedField {
        name: name.into(),
        ty: FieldType {
            base: BaseType::Nested(type_name.to_string()),
            arity,
            string_bound: 0,
        },
    }
}

/// The individual description of any type we know: messages, service request/response/event
/// messages, and services themselves (`pkg/srv/Type`).
pub fn individual_description(type_name: &str) -> Result<IndividualTypeDescription, MsgError> {
    let (package, kind, name) = split_type_name(type_name)?;
    if kind == "srv" {
        let service = |s: &str| format!("{package}/srv/{s}");
        if let Some(base) = name.strip_suffix("_Event") {
            return Ok(IndividualTypeDescription {
                type_name: type_name.to_string(),
                fields: vec![
                    nested_field("info", "service_msgs/msg/ServiceEventInfo", Arity::Single),
                    nested_field(
                        "request",
                        &service(&format!("{base}_Request")),
                        Arity::Bounded(1),
                    ),
                    nested_field(
                        "response",
                        &service(&format!("{base}_Response")),
                        Arity::Bounded(1),
                    ),
                ],
            });
        }
        if !name.ends_with("_Request") && !name.ends_with("_Response") {
            if interface_file(type_name).is_none() {
                return Err(MsgError::UnknownType {
                    name: type_name.to_string(),
                });
            }
            return Ok(IndividualTypeDescription {
                type_name: type_name.to_string(),
                fields: vec![
                    nested_field(
                        "request_message",
                        &service(&format!("{name}_Request")),
                        Arity::Single,
                    ),
                    nested_field(
                        "response_message",
                        &service(&format!("{name}_Response")),
                        Arity::Single,
                    ),
                    nested_field(
                        "event_message",
                        &service(&format!("{name}_Event")),
                        Arity::Single,
                    ),
                ],
            });
        }
    }
    individual_for_message(type_name)
}

/// The full type description of `type_name`, with all referenced types.
pub fn type_description(type_name: &str) -> Result<TypeDescription, MsgError> {
    let top = individual_description(type_name)?;
    let mut referenced: BTreeMap<String, IndividualTypeDescription> = BTreeMap::new();
    let mut queue: Vec<String> = nested_names(&top).collect();
    while let Some(name) = queue.pop() {
        if referenced.contains_key(&name) {
            continue;
        }
        let description = individual_description(&name)?;
        queue.extend(nested_names(&description));
        referenced.insert(name, description);
    }
    Ok(TypeDescription {
        type_description: top,
        referenced_type_descriptions: referenced.into_values().collect(),
    })
}

fn nested_names(d: &IndividualTypeDescription) -> impl Iterator<Item = String> + '_ {
    d.fields.iter().filter_map(|f| match &f.ty.base {
        BaseType::Nested(n) => Some(n.clone()),
        BaseType::Primitive(_) => None,
    })
}

fn json_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for unit in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{unit:04x}");
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn json_individual(out: &mut String, d: &IndividualTypeDescription) {
    out.push_str("{\"type_name\": ");
    json_string(out, &d.type_name);
    out.push_str(", \"fields\": [");
    for (i, f) in d.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let capacity = match f.ty.arity {
            Arity::Fixed(n) | Arity::Bounded(n) => n,
            Arity::Single | Arity::Unbounded => 0,
        };
        let nested = match &f.ty.base {
            BaseType::Nested(n) => n.as_str(),
            BaseType::Primitive(_) => "",
        };
        out.push_str("{\"name\": ");
        json_string(out, &f.name);
        let _ = write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \
             \"nested_type_name\": ",
            field_type_id(&f.ty),
            capacity,
            f.ty.string_bound
        );
        json_string(out, nested);
        out.push_str("}}");
    }
    out.push_str("]}");
}

impl TypeDescription {
    /// The canonical JSON that REP-2011 hashes (Python `json.dumps` with `", "`/`": "`).
    pub fn hashable_json(&self) -> String {
        let mut out = String::from("{\"type_description\": ");
        json_individual(&mut out, &self.type_description);
        out.push_str(", \"referenced_type_descriptions\": [");
        for (i, d) in self.referenced_type_descriptions.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            json_individual(&mut out, d);
        }
        out.push_str("]}");
        out
    }

    /// The `RIHS01_<64 hex>` hash of this description.
    pub fn rihs01(&self) -> String {
        let digest = Sha256::digest(self.hashable_json().as_bytes());
        let mut out = String::with_capacity(71);
        out.push_str("RIHS01_");
        for byte in digest {
            let _ = write!(out, "{byte:02x}");
        }
        out
    }
}

/// The RIHS01 type hash of a message or service type, cached after the first call.
pub fn type_hash(type_name: &str) -> Result<String, MsgError> {
    static CACHE: OnceLock<Mutex<HashMap<String, String>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(hash) = cache.lock().ok().and_then(|c| c.get(type_name).cloned()) {
        return Ok(hash);
    }
    let hash = type_description(type_name)?.rihs01();
    if let Ok(mut c) = cache.lock() {
        c.insert(type_name.to_string(), hash.clone());
    }
    Ok(hash)
}

/// The `ros2msg` full definition of a message type, as rosbag2 stores it in a bag's schema.
pub fn full_definition(type_name: &str) -> Result<String, MsgError> {
    let root = message_source(type_name)?;
    let mut seen = BTreeSet::new();
    append_definition(&root, &mut seen, 0)
}

fn append_definition(
    source: &MessageSource,
    seen: &mut BTreeSet<String>,
    depth: usize,
) -> Result<String, MsgError> {
    const MAX_DEPTH: usize = 50;
    if depth > MAX_DEPTH {
        return Err(MsgError::TooDeep { depth });
    }
    let mut result = source.text.clone();
    for dep in source.spec.dependencies_as_written(&source.package) {
        if !seen.insert(dep.clone()) {
            continue;
        }
        let full = crate::msg_spec::resolve_type_name(&source.package, &dep)?;
        let dep_source = message_source(&full)?;
        result.push('\n');
        result.push_str(DEFINITION_SEPARATOR);
        result.push_str("\nMSG: ");
        result.push_str(&dep);
        result.push('\n');
        result.push_str(&append_definition(&dep_source, seen, depth + 1)?);
    }
    Ok(result)
}

/// The DDS type name of a ROS type: `sensor_msgs/msg/JointState` becomes
/// `sensor_msgs::msg::dds_::JointState_`.
pub fn dds_type_name(type_name: &str) -> Result<String, MsgError> {
    let (package, kind, name) = split_type_name(type_name)?;
    Ok(format!("{package}::{kind}::dds_::{name}_"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_json_matches_the_rosidl_form() {
        let d = type_description("std_msgs/msg/String").unwrap();
        assert_eq!(
            d.hashable_json(),
            "{\"type_description\": {\"type_name\": \"std_msgs/msg/String\", \"fields\": \
             [{\"name\": \"data\", \"type\": {\"type_id\": 17, \"capacity\": 0, \
             \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \
             \"referenced_type_descriptions\": []}"
        );
    }

    #[test]
    fn references_are_transitive_and_sorted() {
        let d = type_description("tf2_msgs/msg/TFMessage").unwrap();
        let names: Vec<_> = d
            .referenced_type_descriptions
            .iter()
            .map(|r| r.type_name.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "builtin_interfaces/msg/Time",
                "geometry_msgs/msg/Quaternion",
                "geometry_msgs/msg/Transform",
                "geometry_msgs/msg/TransformStamped",
                "geometry_msgs/msg/Vector3",
                "std_msgs/msg/Header",
            ]
        );
    }

    #[test]
    fn type_ids_follow_field_type_msg() {
        let d = type_description("rcl_interfaces/msg/ParameterValue").unwrap();
        let ids: Vec<u8> = d
            .type_description
            .fields
            .iter()
            .map(|f| field_type_id(&f.ty))
            .collect();
        // uint8 bool int64 float64 string byte[] bool[] int64[] float64[] string[]
        assert_eq!(ids, [3, 15, 8, 11, 17, 160, 159, 152, 155, 161]);
    }

    #[test]
    fn full_definition_lists_each_dependency_once() {
        let text = full_definition("sensor_msgs/msg/JointState").unwrap();
        assert_eq!(text.matches("MSG: std_msgs/Header\n").count(), 1);
        assert_eq!(text.matches("MSG: builtin_interfaces/Time\n").count(), 1);
        let header_at = text.find("MSG: std_msgs/Header").unwrap();
        let time_at = text.find("MSG: builtin_interfaces/Time").unwrap();
        assert!(header_at < time_at, "depth first: Time comes via Header");
        assert!(text.contains(&format!("\n{DEFINITION_SEPARATOR}\nMSG: std_msgs/Header\n")));
    }

    #[test]
    fn unknown_and_malformed_names_are_errors() {
        assert!(matches!(
            type_hash("nope_msgs/msg/Nope"),
            Err(MsgError::UnknownType { .. })
        ));
        assert!(matches!(
            dds_type_name("JointState"),
            Err(MsgError::BadTypeName { .. })
        ));
    }
}
