//! Bad input: every kind of broken URDF or parameter file gets an error that names the element
//! and the problem. Each case starts from the packaged URDF and breaks one thing.

use hoppy_description::{Chain, DescriptionError, HoppyModel, HoppyParams, PACKAGED_URDF};

fn hoppy(urdf: &str) -> DescriptionError {
    HoppyModel::from_urdf_str(urdf, HoppyParams::packaged().unwrap()).unwrap_err()
}

/// Replaces exactly one occurrence (so each test breaks what it says it breaks).
fn replace_once(from: &str, to: &str) -> String {
    assert_eq!(
        PACKAGED_URDF.matches(from).count(),
        1,
        "`{from}` must occur once"
    );
    PACKAGED_URDF.replace(from, to)
}

fn assert_mentions(err: &DescriptionError, words: &[&str]) {
    let msg = err.to_string();
    for w in words {
        assert!(msg.contains(w), "message `{msg}` does not mention `{w}`");
    }
}

#[test]
fn packaged_urdf_is_accepted() {
    let model = HoppyModel::packaged().unwrap();
    let frames: Vec<&str> = model.chain().frame_names().collect();
    assert_eq!(
        frames,
        [
            "base_link",
            "post_link",
            "boom_link",
            "thigh_link",
            "shank_link",
            "toe_link"
        ]
    );
    assert!(Chain::<4>::from_urdf_str(PACKAGED_URDF).is_ok());
}

#[test]
fn unparsable_xml() {
    let truncated = &PACKAGED_URDF[..PACKAGED_URDF.len() / 2];
    let err = hoppy(truncated);
    assert!(matches!(err, DescriptionError::UrdfParse { .. }), "{err:?}");
    let err = Chain::<4>::from_urdf_str("<robot name='x'><link name='a'></robot>").unwrap_err();
    assert!(matches!(err, DescriptionError::UrdfParse { .. }), "{err:?}");
    assert_mentions(&err, &["URDF"]);
}

#[test]
fn missing_required_joint() {
    let urdf = replace_once(r#"<joint name="hip_joint""#, r#"<joint name="hip""#);
    let err = hoppy(&urdf);
    assert_eq!(
        err,
        DescriptionError::MissingJoint {
            joint: "hip_joint".into(),
            required_by: "the HOPPY model".into()
        }
    );
    assert_mentions(&err, &["hip_joint"]);
}

#[test]
fn missing_toe_link() {
    let start = PACKAGED_URDF.find(r#"<joint name="toe_joint""#).unwrap();
    let end = PACKAGED_URDF.rfind("</robot>").unwrap();
    let urdf = format!("{}{}", &PACKAGED_URDF[..start], &PACKAGED_URDF[end..]);
    let err = hoppy(&urdf);
    assert!(
        matches!(&err, DescriptionError::MissingLink { link, .. } if link == "toe_link"),
        "{err:?}"
    );
    assert_mentions(&err, &["toe_link"]);
}

#[test]
fn joint_referring_to_a_missing_link() {
    let urdf = replace_once(r#"<child link="thigh_link"/>"#, r#"<child link="thigh"/>"#);
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    assert_eq!(
        err,
        DescriptionError::MissingLink {
            link: "thigh".into(),
            required_by: "joint hip_joint (child)".into()
        }
    );
}

#[test]
fn prismatic_actuated_joint() {
    let urdf = replace_once(
        r#"<joint name="knee_joint" type="revolute">"#,
        r#"<joint name="knee_joint" type="prismatic">"#,
    );
    for err in [hoppy(&urdf), Chain::<4>::from_urdf_str(&urdf).unwrap_err()] {
        assert!(
            matches!(&err, DescriptionError::UnsupportedJointType { joint, joint_type, .. }
                if joint == "knee_joint" && joint_type == "prismatic"),
            "{err:?}"
        );
        assert_mentions(&err, &["knee_joint", "prismatic"]);
    }
}

#[test]
fn continuous_or_fixed_hoppy_joint_is_not_revolute() {
    for ty in ["continuous", "fixed"] {
        let urdf = replace_once(
            r#"<joint name="hip_joint" type="revolute">"#,
            &format!(r#"<joint name="hip_joint" type="{ty}">"#),
        );
        let err = hoppy(&urdf);
        assert!(
            matches!(&err, DescriptionError::UnsupportedJointType { joint, joint_type, .. }
                if joint == "hip_joint" && joint_type == ty),
            "{err:?}"
        );
    }
    // The generic chain accepts a continuous joint.
    let urdf = replace_once(
        r#"<joint name="hip_joint" type="revolute">"#,
        r#"<joint name="hip_joint" type="continuous">"#,
    );
    assert!(Chain::<4>::from_urdf_str(&urdf).is_ok());
}

#[test]
fn negative_and_zero_mass() {
    let urdf = replace_once(r#"<mass value="0.656"/>"#, r#"<mass value="-0.656"/>"#);
    let err = hoppy(&urdf);
    assert_eq!(
        err,
        DescriptionError::NonPositiveMass {
            link: "thigh_link".into(),
            mass: -0.656
        }
    );
    assert_mentions(&err, &["thigh_link", "-0.656"]);
    // Zero mass with an inertia is also rejected (zero mass and zero inertia = massless frame).
    let urdf = replace_once(r#"<mass value="0.149"/>"#, r#"<mass value="0"/>"#);
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    assert_eq!(
        err,
        DescriptionError::NonPositiveMass {
            link: "shank_link".into(),
            mass: 0.0
        }
    );
}

#[test]
fn non_positive_definite_inertia() {
    // A product of inertia larger than the principal moments: indefinite.
    let urdf = replace_once(r#"ixy="0.01161483""#, r#"ixy="0.1""#);
    let err = hoppy(&urdf);
    match &err {
        DescriptionError::InertiaNotPositiveDefinite {
            link,
            min_eigenvalue,
        } => {
            assert_eq!(link, "boom_link");
            assert!(*min_eigenvalue < 0.0);
        }
        other => panic!("{other:?}"),
    }
    assert_mentions(&err, &["boom_link", "positive definite"]);
    // A zero principal moment is only semi-definite: rejected too.
    let urdf = replace_once(r#"izz="0.00010442""#, r#"izz="0""#);
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    assert!(
        matches!(&err, DescriptionError::InertiaNotPositiveDefinite { link, .. } if link == "shank_link"),
        "{err:?}"
    );
}

#[test]
fn non_finite_numbers() {
    let urdf = replace_once(r#"<mass value="0.268"/>"#, r#"<mass value="NaN"/>"#);
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    assert!(
        matches!(&err, DescriptionError::NonFinite { element, what: "mass", .. } if element == "link post_link"),
        "{err:?}"
    );
}

#[test]
fn branching_chain() {
    let extra = r#"<joint name="camera_joint" type="fixed">
        <parent link="boom_link"/><child link="camera_link"/></joint>
      <link name="camera_link"/></robot>"#;
    let urdf = PACKAGED_URDF.replace("</robot>", extra);
    for err in [hoppy(&urdf), Chain::<4>::from_urdf_str(&urdf).unwrap_err()] {
        match &err {
            DescriptionError::BranchingChain { link, children } => {
                assert_eq!(link, "boom_link");
                assert!(children.contains(&"hip_joint".to_owned()));
                assert!(children.contains(&"camera_joint".to_owned()));
            }
            other => panic!("{other:?}"),
        }
        assert_mentions(&err, &["boom_link", "camera_joint", "serial"]);
    }
}

#[test]
fn several_roots_or_a_cycle() {
    let urdf = PACKAGED_URDF.replace("</robot>", r#"<link name="stray_link"/></robot>"#);
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    match &err {
        DescriptionError::BadRoot { roots, .. } => {
            assert_eq!(roots, &["base_link".to_owned(), "stray_link".to_owned()])
        }
        other => panic!("{other:?}"),
    }
    // A detached two-link cycle: one root, two unreachable links.
    let cycle = r#"<link name="a"/><link name="b"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    let err = Chain::<4>::from_urdf_str(&PACKAGED_URDF.replace("</robot>", cycle)).unwrap_err();
    match &err {
        DescriptionError::BadRoot { roots, unreachable } => {
            assert_eq!(roots, &["base_link".to_owned()]);
            assert_eq!(unreachable, &["a".to_owned(), "b".to_owned()]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_link_with_two_parents() {
    let extra = r#"<joint name="second_parent" type="fixed">
        <parent link="base_link"/><child link="toe_link"/></joint></robot>"#;
    let err = Chain::<4>::from_urdf_str(&PACKAGED_URDF.replace("</robot>", extra)).unwrap_err();
    assert!(
        matches!(&err, DescriptionError::MultipleParents { link, parents }
            if link == "toe_link" && parents.len() == 2),
        "{err:?}"
    );
}

#[test]
fn duplicate_names() {
    let urdf = PACKAGED_URDF.replace("</robot>", r#"<link name="thigh_link"/></robot>"#);
    assert_eq!(
        Chain::<4>::from_urdf_str(&urdf).unwrap_err(),
        DescriptionError::DuplicateName {
            kind: "link",
            name: "thigh_link".into()
        }
    );
}

#[test]
fn zero_axis() {
    let start = PACKAGED_URDF.find(r#"<joint name="knee_joint""#).unwrap();
    let axis_at = start
        + PACKAGED_URDF[start..]
            .find(r#"<axis xyz="1 0 0"/>"#)
            .unwrap();
    let urdf = format!(
        "{}<axis xyz=\"0 0 0\"/>{}",
        &PACKAGED_URDF[..axis_at],
        &PACKAGED_URDF[axis_at + r#"<axis xyz="1 0 0"/>"#.len()..]
    );
    let err = Chain::<4>::from_urdf_str(&urdf).unwrap_err();
    assert_eq!(
        err,
        DescriptionError::BadAxis {
            joint: "knee_joint".into(),
            norm: 0.0
        }
    );
}

#[test]
fn wrong_number_of_joints_and_wrong_order() {
    assert_eq!(
        Chain::<3>::from_urdf_str(PACKAGED_URDF).unwrap_err(),
        DescriptionError::DofMismatch {
            expected: 3,
            found: 4
        }
    );
    // Swap the names of the first two joints: both exist, in the wrong order.
    let urdf = PACKAGED_URDF
        .replace(r#"name="boom_yaw_joint""#, r#"name="TMP""#)
        .replace(r#"name="boom_pitch_joint""#, r#"name="boom_yaw_joint""#)
        .replace(r#"name="TMP""#, r#"name="boom_pitch_joint""#);
    assert_eq!(
        hoppy(&urdf),
        DescriptionError::JointOrder {
            index: 0,
            expected: "boom_yaw_joint".into(),
            found: "boom_pitch_joint".into()
        }
    );
}

#[test]
fn parameters_naming_an_unknown_joint_or_out_of_range() {
    let mut params = HoppyParams::packaged().unwrap();
    params.spring.joint = "ankle_joint".into();
    assert_eq!(
        HoppyModel::from_urdf_str(PACKAGED_URDF, params).unwrap_err(),
        DescriptionError::UnknownJointParam {
            field: "spring.joint".into(),
            joint: "ankle_joint".into()
        }
    );
    let yaml =
        hoppy_description::PACKAGED_PARAMS.replace("gearbox_ratio: 19.2", "gearbox_ratio: 0");
    let err = HoppyParams::from_yaml_str(&yaml).unwrap_err();
    assert!(
        matches!(&err, DescriptionError::InvalidParam { field, value, .. }
            if field == "actuators.knee.gearbox_ratio" && *value == 0.0),
        "{err:?}"
    );
    let yaml = hoppy_description::PACKAGED_PARAMS.replace("direction: 1 ", "direction: 2 ");
    assert!(HoppyParams::from_yaml_str(&yaml).is_err());
    let yaml = hoppy_description::PACKAGED_PARAMS.replace("liftoff_force", "lift_off_force");
    let err = HoppyParams::from_yaml_str(&yaml).unwrap_err();
    assert!(
        matches!(&err, DescriptionError::ParamsParse { message } if message.contains("lift_off_force")),
        "{err:?}"
    );
}
