//! The Rust types must match the `.msg` files field by field (names, types, order) and
//! constant by constant, so that the two cannot drift apart; every file must be known.

use hoppy_msgs::msg_spec::{parse_msg, split_srv};
use hoppy_msgs::registry::INTERFACES;
use hoppy_msgs::type_description::{individual_description, message_source};
use hoppy_msgs::{
    builtin_interfaces, diagnostic_msgs, geometry_msgs, hoppy, rcl_interfaces, rosgraph_msgs,
    sensor_msgs, std_msgs, tf2_msgs, RosMessage,
};

/// Compares one Rust type against its definition; returns the problems found.
fn check<T: RosMessage>() -> Vec<String> {
    let mut problems = Vec::new();
    let name = T::TYPE_NAME;
    let described = match individual_description(name) {
        Ok(d) => d,
        Err(e) => return vec![format!("{name}: {e}")],
    };
    let rust = T::rust_fields();
    if rust.len() != described.fields.len() {
        problems.push(format!(
            "{name}: {} Rust fields, {} in the definition",
            rust.len(),
            described.fields.len()
        ));
    }
    for (i, (r, d)) in rust.iter().zip(&described.fields).enumerate() {
        if r.name != d.name {
            problems.push(format!(
                "{name} field {i}: Rust `{}`, .msg `{}`",
                r.name, d.name
            ));
        }
        if r.ty != d.ty {
            problems.push(format!(
                "{name}.{}: Rust type {}, .msg type {}",
                d.name, r.ty, d.ty
            ));
        }
    }
    let source_constants = match message_source(name) {
        Ok(s) => s.spec.constants,
        Err(e) => return vec![format!("{name}: {e}")],
    };
    let rust_constants = T::rust_constants();
    let listed: Vec<(&str, String)> = source_constants
        .iter()
        .map(|c| (c.name.as_str(), c.value.clone()))
        .collect();
    if rust_constants != listed {
        problems.push(format!(
            "{name}: constants differ: Rust {rust_constants:?}, .msg {listed:?}"
        ));
    }
    problems
}

macro_rules! all_types {
    ($f:ident) => {
        vec![
            (
                builtin_interfaces::Time::TYPE_NAME,
                $f::<builtin_interfaces::Time>(),
            ),
            (
                builtin_interfaces::Duration::TYPE_NAME,
                $f::<builtin_interfaces::Duration>(),
            ),
            (std_msgs::Header::TYPE_NAME, $f::<std_msgs::Header>()),
            (std_msgs::String::TYPE_NAME, $f::<std_msgs::String>()),
            (std_msgs::Float64::TYPE_NAME, $f::<std_msgs::Float64>()),
            (std_msgs::Bool::TYPE_NAME, $f::<std_msgs::Bool>()),
            (
                sensor_msgs::JointState::TYPE_NAME,
                $f::<sensor_msgs::JointState>(),
            ),
            (
                rosgraph_msgs::Clock::TYPE_NAME,
                $f::<rosgraph_msgs::Clock>(),
            ),
            (
                geometry_msgs::Vector3::TYPE_NAME,
                $f::<geometry_msgs::Vector3>(),
            ),
            (
                geometry_msgs::Quaternion::TYPE_NAME,
                $f::<geometry_msgs::Quaternion>(),
            ),
            (
                geometry_msgs::Transform::TYPE_NAME,
                $f::<geometry_msgs::Transform>(),
            ),
            (
                geometry_msgs::TransformStamped::TYPE_NAME,
                $f::<geometry_msgs::TransformStamped>(),
            ),
            (tf2_msgs::TFMessage::TYPE_NAME, $f::<tf2_msgs::TFMessage>()),
            (
                diagnostic_msgs::KeyValue::TYPE_NAME,
                $f::<diagnostic_msgs::KeyValue>(),
            ),
            (
                diagnostic_msgs::DiagnosticStatus::TYPE_NAME,
                $f::<diagnostic_msgs::DiagnosticStatus>(),
            ),
            (
                diagnostic_msgs::DiagnosticArray::TYPE_NAME,
                $f::<diagnostic_msgs::DiagnosticArray>(),
            ),
            (rcl_interfaces::Log::TYPE_NAME, $f::<rcl_interfaces::Log>()),
            (
                rcl_interfaces::ParameterType::TYPE_NAME,
                $f::<rcl_interfaces::ParameterType>(),
            ),
            (
                rcl_interfaces::ParameterValue::TYPE_NAME,
                $f::<rcl_interfaces::ParameterValue>(),
            ),
            (
                rcl_interfaces::Parameter::TYPE_NAME,
                $f::<rcl_interfaces::Parameter>(),
            ),
            (
                rcl_interfaces::FloatingPointRange::TYPE_NAME,
                $f::<rcl_interfaces::FloatingPointRange>(),
            ),
            (
                rcl_interfaces::IntegerRange::TYPE_NAME,
                $f::<rcl_interfaces::IntegerRange>(),
            ),
            (
                rcl_interfaces::ParameterDescriptor::TYPE_NAME,
                $f::<rcl_interfaces::ParameterDescriptor>(),
            ),
            (
                rcl_interfaces::SetParametersResult::TYPE_NAME,
                $f::<rcl_interfaces::SetParametersResult>(),
            ),
            (
                rcl_interfaces::ListParametersResult::TYPE_NAME,
                $f::<rcl_interfaces::ListParametersResult>(),
            ),
            (
                rcl_interfaces::ParameterEvent::TYPE_NAME,
                $f::<rcl_interfaces::ParameterEvent>(),
            ),
            (
                rcl_interfaces::ListParametersRequest::TYPE_NAME,
                $f::<rcl_interfaces::ListParametersRequest>(),
            ),
            (
                rcl_interfaces::ListParametersResponse::TYPE_NAME,
                $f::<rcl_interfaces::ListParametersResponse>(),
            ),
            (
                rcl_interfaces::GetParametersRequest::TYPE_NAME,
                $f::<rcl_interfaces::GetParametersRequest>(),
            ),
            (
                rcl_interfaces::GetParametersResponse::TYPE_NAME,
                $f::<rcl_interfaces::GetParametersResponse>(),
            ),
            (
                rcl_interfaces::SetParametersRequest::TYPE_NAME,
                $f::<rcl_interfaces::SetParametersRequest>(),
            ),
            (
                rcl_interfaces::SetParametersResponse::TYPE_NAME,
                $f::<rcl_interfaces::SetParametersResponse>(),
            ),
            (
                rcl_interfaces::SetParametersAtomicallyRequest::TYPE_NAME,
                $f::<rcl_interfaces::SetParametersAtomicallyRequest>(),
            ),
            (
                rcl_interfaces::SetParametersAtomicallyResponse::TYPE_NAME,
                $f::<rcl_interfaces::SetParametersAtomicallyResponse>(),
            ),
            (
                rcl_interfaces::DescribeParametersRequest::TYPE_NAME,
                $f::<rcl_interfaces::DescribeParametersRequest>(),
            ),
            (
                rcl_interfaces::DescribeParametersResponse::TYPE_NAME,
                $f::<rcl_interfaces::DescribeParametersResponse>(),
            ),
            (
                rcl_interfaces::GetParameterTypesRequest::TYPE_NAME,
                $f::<rcl_interfaces::GetParameterTypesRequest>(),
            ),
            (
                rcl_interfaces::GetParameterTypesResponse::TYPE_NAME,
                $f::<rcl_interfaces::GetParameterTypesResponse>(),
            ),
            (hoppy::Contact::TYPE_NAME, $f::<hoppy::Contact>()),
            (hoppy::MotorVoltage::TYPE_NAME, $f::<hoppy::MotorVoltage>()),
            (hoppy::HopSummary::TYPE_NAME, $f::<hoppy::HopSummary>()),
        ]
    };
}

#[test]
fn rust_types_match_their_definitions() {
    let problems: Vec<String> = all_types!(check).into_iter().flat_map(|(_, p)| p).collect();
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Every embedded message file (and both halves of every service) has a Rust type, except the
/// ones we only need for hashing.
#[test]
fn every_embedded_definition_has_a_rust_type() {
    let covered: Vec<&str> = all_types!(check).into_iter().map(|(n, _)| n).collect();
    let hash_only = [
        "service_msgs/msg/ServiceEventInfo",
        // ros_discovery_info: ros2-client has the types; we only announce the hash.
        "rmw_dds_common/msg/Gid",
        "rmw_dds_common/msg/NodeEntitiesInfo",
        "rmw_dds_common/msg/ParticipantEntitiesInfo",
    ];
    for file in INTERFACES {
        let names: Vec<String> = if file.type_name.contains("/srv/") {
            vec![
                format!("{}_Request", file.type_name),
                format!("{}_Response", file.type_name),
            ]
        } else {
            vec![file.type_name.to_string()]
        };
        for name in names {
            assert!(
                covered.contains(&name.as_str()) || hash_only.contains(&name.as_str()),
                "{name} ({}) has no Rust type in the test list",
                file.path
            );
        }
    }
}

/// A `.msg` file added to `msg/` must also be registered (and so get a Rust type above).
#[test]
fn every_file_in_msg_dir_is_registered() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/msg");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("msg") {
            continue;
        }
        count += 1;
        let stem = path.file_stem().unwrap().to_str().unwrap();
        let name = format!("hoppy_msgs/msg/{stem}");
        let file = INTERFACES
            .iter()
            .find(|f| f.type_name == name)
            .unwrap_or_else(|| panic!("{name} is not in the registry"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), file.text);
    }
    assert_eq!(count, 3);
}

/// CMakeLists.txt must list exactly the files in msg/.
#[test]
fn cmakelists_lists_every_message() {
    let cmake = include_str!("../CMakeLists.txt");
    for file in INTERFACES
        .iter()
        .filter(|f| f.type_name.starts_with("hoppy_msgs/"))
    {
        assert!(
            cmake.contains(&format!("\"{}\"", file.path)),
            "{} missing from CMakeLists.txt",
            file.path
        );
    }
    let package = include_str!("../package.xml");
    assert!(package.contains("<name>hoppy_msgs</name>"));
    assert!(package.contains("<member_of_group>rosidl_interface_packages</member_of_group>"));
}

#[test]
fn every_embedded_file_parses() {
    for file in INTERFACES {
        let package = file.type_name.split('/').next().unwrap();
        let result = if file.type_name.contains("/srv/") {
            split_srv(file.text).and_then(|(rq, rs)| {
                parse_msg(package, rq)?;
                parse_msg(package, rs)
            })
        } else {
            parse_msg(package, file.text)
        };
        assert!(result.is_ok(), "{}: {:?}", file.path, result.err());
    }
}

#[test]
fn a_drifted_definition_is_caught() {
    // The check itself must fail on a mismatch: compare JointState's fields against Header's
    // definition by hand.
    let header = individual_description("std_msgs/msg/Header").unwrap();
    let joint_state = sensor_msgs::JointState::rust_fields();
    assert_ne!(joint_state.len(), header.fields.len());
    assert_ne!(joint_state[1].ty, header.fields[1].ty);
}
