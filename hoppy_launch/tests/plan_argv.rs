//! Evaluating fixture launch files: the exact command lines `ros2 launch` (Jazzy,
//! launch_ros `Node`) would build, and the semantics of arguments, scopes and includes.

mod common;

use std::path::Path;

use common::*;
use hoppy_launch::{plan, LaunchError};

#[test]
fn node_command_line_is_what_launch_ros_builds() {
    let dir_guard = scratch("argv");
    let dir = dir_guard.path();
    let p = plan(
        Path::new("nodes.launch.xml"),
        &options(dir, &[("speed", "1.25")]),
    )
    .unwrap();
    assert_eq!(p.processes.len(), 2);
    let d = dir.display();
    let sim = &p.processes[0];
    assert_eq!(sim.label, "fake_node-1");
    assert_eq!(
        sim.argv,
        s(&[
            &fake_node(),
            "--verbose",
            "--ros-args",
            "--log-level",
            "debug",
            "--ros-args",
            "-r",
            "__node:=sim",
            "-r",
            "__ns:=/hoppy/sim_ns",
            "-p",
            "use_sim_time:=True",
            "--params-file",
            &format!("{d}/launch_params_1.yaml"),
            "--params-file",
            &format!("{d}/launch_params_2.yaml"),
            "--params-file",
            &format!("{d}/launch_params_3.yaml"),
            "--params-file",
            &data().join("params.yaml").display().to_string(),
            "-r",
            "/cmd:=/cmd_speed",
            "-r",
            "/joint_states:=/sim/joint_states",
        ])
    );
    // One parameter file per <param name>, keyed by the full node name.
    let files: Vec<&str> = p.files.iter().map(|f| f.contents.as_str()).collect();
    assert_eq!(
        files,
        [
            "/hoppy/sim_ns/sim:\n  ros__parameters:\n    speed: 1.25\n",
            "/hoppy/sim_ns/sim:\n  ros__parameters:\n    rate: 1000\n",
            "/hoppy/sim_ns/sim:\n  ros__parameters:\n    gains.kd: 5.0\n    gains.kp: 150\n",
            "/**:\n  ros__parameters:\n    mode: 'physical'\n",
        ]
    );
    assert_eq!(
        sim.env_changes.get("FAKE_MARK"),
        Some(&Some("x y".to_string()))
    );
    let node = sim.node.as_ref().unwrap();
    assert_eq!(node.namespace.as_deref(), Some("/hoppy/sim_ns"));
    assert_eq!(
        node.parameters,
        s(&["use_sim_time", "speed", "rate", "gains.kp", "gains.kd"])
    );

    // Outside the group: no namespace, no name, the wildcard key; global parameter and remap.
    let ctl = &p.processes[1];
    assert_eq!(ctl.label, "fake_node-2");
    assert_eq!(
        ctl.argv,
        s(&[
            &fake_node(),
            "--ros-args",
            "-p",
            "use_sim_time:=True",
            "--params-file",
            &format!("{d}/launch_params_4.yaml"),
            "-r",
            "/cmd:=/cmd_speed",
        ])
    );
}

#[test]
fn arguments_lets_groups_and_includes() {
    let dir_guard = scratch("args");
    let dir = dir_guard.path();
    let mut opts = options(dir, &[]);
    opts.env.insert("HOPPY_TEST_ENV".into(), "from-env".into());
    let p = plan(Path::new("args.launch.xml"), &opts).unwrap();
    let argv: Vec<Vec<String>> = p.processes.iter().map(|p| p.argv[1..].to_vec()).collect();
    assert_eq!(
        argv,
        [
            s(&[
                "included",
                "hi-reference",
                "from-env",
                &data().display().to_string()
            ]),
            // <let> in an include leaks (includes are not scoped), in a group it does not.
            s(&["hi-reference", "from-include", "not-leaked"]),
        ]
    );
    assert_eq!(
        p.processes[0].argv[0],
        fake_node(),
        "bare names are looked up on PATH"
    );
    assert_eq!(p.processes[1].label, "ref-2");
    assert_eq!(p.messages, s(&["[INFO] [launch.user]: mode is reference"]));
    let mode = p.arguments.iter().find(|a| a.name == "mode").unwrap();
    assert_eq!(mode.choices, s(&["reference", "physical"]));
    assert_eq!(mode.value.as_deref(), Some("reference"));

    // An override switches the conditional processes; env fallback applies.
    let p = plan(
        Path::new("args.launch.xml"),
        &options(dir, &[("mode", "physical")]),
    )
    .unwrap();
    let argv: Vec<Vec<String>> = p.processes.iter().map(|p| p.argv[1..].to_vec()).collect();
    assert_eq!(
        argv,
        [
            s(&[
                "included",
                "hi-physical",
                "fallback",
                &data().display().to_string()
            ]),
            s(&["physical"])
        ]
    );
}

#[test]
fn argument_errors_name_the_argument() {
    let dir_guard = scratch("argerr");
    let dir = dir_guard.path();
    match plan(
        Path::new("args.launch.xml"),
        &options(dir, &[("mode", "fast")]),
    ) {
        Err(LaunchError::InvalidChoice {
            name,
            value,
            choices,
            at,
        }) => {
            assert_eq!((name.as_str(), value.as_str()), ("mode", "fast"));
            assert_eq!(choices, "reference, physical");
            assert_eq!(at.line, 4);
        }
        other => panic!("unexpected {other:?}"),
    }
    // The included file's required argument must be passed by the <include>.
    let f = dir.join("bad_include.launch.xml");
    std::fs::write(
        &f,
        format!(
            "<launch><include file=\"{}\"/></launch>",
            data().join("included.launch.xml").display()
        ),
    )
    .unwrap();
    match plan(&f, &options(dir, &[("who", "x")])) {
        Err(LaunchError::MissingArgument { name, .. }) => assert_eq!(name, "who"),
        other => panic!("unexpected {other:?}"),
    }
    // A top-level required argument comes from the command line.
    let f = dir.join("required.launch.xml");
    std::fs::write(
        &f,
        "<launch>\n<arg name=\"port\" description=\"serial port\"/>\n</launch>",
    )
    .unwrap();
    let err = plan(&f, &options(dir, &[])).unwrap_err();
    assert!(err.to_string().contains("port:=VALUE"), "{err}");
    assert!(plan(&f, &options(dir, &[("port", "/dev/x")])).is_ok());
    // Undeclared command-line arguments are warned about.
    let p = plan(&f, &options(dir, &[("port", "/dev/x"), ("prot", "1")])).unwrap();
    assert!(
        p.messages.iter().any(|m| m.contains("`prot`")),
        "{:?}",
        p.messages
    );
}

#[test]
fn conditions_and_substitution_errors() {
    let dir_guard = scratch("cond");
    let dir = dir_guard.path();
    let f = dir.join("c.launch.xml");
    std::fs::write(
        &f,
        "<launch>\n  <arg name=\"on\" default=\"true\"/>\n  \
         <executable cmd=\"fake_node a\" if=\"$(var on)\"/>\n  \
         <executable cmd=\"fake_node b\" unless=\"$(not $(var on))\"/>\n  \
         <executable cmd=\"fake_node c\" if=\"$(and $(var on) $(equals $(var on) 1))\"/>\n\
         </launch>",
    )
    .unwrap();
    assert_eq!(plan(&f, &options(dir, &[])).unwrap().processes.len(), 3);
    // As in ROS 2 launch (Jazzy): an empty quoted argument of $(equals) is the text "[]".
    let q = dir.join("quirk.launch.xml");
    std::fs::write(
        &q,
        "<launch><arg name=\"e\" default=\"\"/>\
         <executable cmd=\"fake_node a\" if=\"$(equals '' '')\"/>\
         <executable cmd=\"fake_node b\" if=\"$(equals $(var e) '')\"/>\
         <executable cmd=\"fake_node c\" if=\"$(equals x$(var e) x)\"/>\
         <executable cmd=\"fake_node d\" if=\"$(equals $(var e) '[]')\"/></launch>",
    )
    .unwrap();
    let names: Vec<String> = plan(&q, &options(dir, &[]))
        .unwrap()
        .processes
        .iter()
        .map(|p| p.argv[1].clone())
        .collect();
    assert_eq!(names, s(&["a", "c"]));
    assert_eq!(
        plan(&f, &options(dir, &[("on", "0")]))
            .unwrap()
            .processes
            .len(),
        0
    );
    match plan(&f, &options(dir, &[("on", "maybe")])) {
        Err(LaunchError::Condition { at, value, .. }) => {
            assert_eq!(value, "maybe");
            assert_eq!(at.line, 3);
        }
        other => panic!("unexpected {other:?}"),
    }
    std::fs::write(
        &f,
        "<launch>\n\n<executable cmd=\"fake_node $(var nope)\"/></launch>",
    )
    .unwrap();
    let err = plan(&f, &options(dir, &[])).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(":3") && msg.contains("`nope`"), "{msg}");
    std::fs::write(&f, "<launch><executable cmd=\"$(eval 1+1)\"/></launch>").unwrap();
    assert!(matches!(
        plan(&f, &options(dir, &[])),
        Err(LaunchError::Unsupported { .. })
    ));
}

#[test]
fn packages_and_executables_must_exist() {
    let dir_guard = scratch("pkgs");
    let dir = dir_guard.path();
    let f = dir.join("p.launch.xml");
    std::fs::write(
        &f,
        "<launch><node pkg=\"pkg_c\" exec=\"fake_node\"/></launch>",
    )
    .unwrap();
    assert!(matches!(
        plan(&f, &options(dir, &[])),
        Err(LaunchError::PackageNotFound { .. })
    ));
    std::fs::write(
        &f,
        "<launch><node pkg=\"pkg_a\" exec=\"not_built\"/></launch>",
    )
    .unwrap();
    assert!(matches!(
        plan(&f, &options(dir, &[])),
        Err(LaunchError::ExecutableNotFound { .. })
    ));
    // A dry run shows where it would be and says it does not exist.
    let mut opts = options(dir, &[]);
    opts.require_executables = false;
    let p = plan(&f, &opts).unwrap();
    assert!(!p.processes[0].program_exists);
    assert_eq!(
        p.processes[0].argv[0],
        bin().join("not_built").display().to_string()
    );
    assert!(p.render_text().contains("does not exist"));
}

#[test]
fn include_cycles_are_detected() {
    let dir_guard = scratch("cycle");
    let dir = dir_guard.path();
    let f = dir.join("self.launch.xml");
    std::fs::write(&f, "<launch><include file=\"$(filename)\"/></launch>").unwrap();
    assert!(matches!(
        plan(&f, &options(dir, &[])),
        Err(LaunchError::IncludeCycle { .. })
    ));
}

#[test]
fn launch_prefix_shell_and_timeouts() {
    let dir_guard = scratch("prefix");
    let dir = dir_guard.path();
    let f = dir.join("x.launch.xml");
    std::fs::write(
        &f,
        "<launch>\
           <executable cmd=\"fake_node a\" launch-prefix=\"env FOO=1\" sigterm_timeout=\"0.5\"/>\
           <executable cmd=\"echo hi &amp;&amp; echo there\" shell=\"true\"/>\
         </launch>",
    )
    .unwrap();
    let p = plan(&f, &options(dir, &[("sigkill_timeout", "2")])).unwrap();
    let env_path = p.processes[0].argv[0].clone();
    assert_eq!(p.processes[0].argv, s(&["env", "FOO=1", &fake_node(), "a"]));
    assert_eq!(env_path, "env");
    assert_eq!(
        p.processes[0].label, "env-1",
        "ros2 launch labels by the prefixed program"
    );
    assert_eq!(
        (
            p.processes[0].sigterm_timeout,
            p.processes[0].sigkill_timeout
        ),
        (0.5, 2.0)
    );
    assert_eq!(
        p.processes[1].argv,
        s(&["/bin/sh", "-c", "echo hi && echo there"])
    );
}
