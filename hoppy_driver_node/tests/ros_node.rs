//! `hoppy_driver_node` as a process, over ROS 2 (RustDDS, loopback only, in a private network
//! namespace) against the fake microcontroller on a pty: joint states, contact and
//! diagnostics come out, `/motor_voltage` reaches the motors, `~/command estop` zeroes them,
//! SIGTERM stops the node cleanly.

use hoppy_driver_node::fake_mcu::FakeMcu;
use hoppy_ros::env::RosEnv;
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{self, Header};
use hoppy_ros::msgs::{Contact, MotorVoltage};
use hoppy_ros::{qos, NodeBuilder};
use hoppy_test_support::{in_netns, KillOnDrop, TempDir};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn node_over_ros_with_the_fake_mcu() {
    if !in_netns("node_over_ros_with_the_fake_mcu") {
        return;
    }
    let domain = (100 + std::process::id() % 100).to_string();
    let dir = TempDir::new("driver_ros");
    let link = dir.path().join("mcu");
    let mcu = FakeMcu::open(Some(&link)).unwrap();

    let driver = Command::new(env!("CARGO_BIN_EXE_hoppy_driver_node"))
        .args(["--ros-args", "-p"])
        .arg(format!("port:={}", link.display()))
        .args([
            "-p",
            "calibration:=at_startup",
            "-p",
            "auto_enable:=true",
            "-p",
            "diagnostics_period_s:=0.2",
        ])
        .env("ROS_DOMAIN_ID", &domain)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut driver = KillOnDrop(driver);

    let env = RosEnv::from_lookup(|k| match k {
        "ROS_DOMAIN_ID" => Some(domain.clone()),
        "ROS_AUTOMATIC_DISCOVERY_RANGE" => Some("LOCALHOST".into()),
        _ => None,
    })
    .unwrap();
    let mut node = NodeBuilder::new("driver_test")
        .env(env)
        .logging(false)
        .handle_signals(false)
        .build()
        .unwrap();
    let js = node
        .subscription::<JointState>("/joint_states", qos::SENSOR_DATA)
        .unwrap();
    let contact = node
        .subscription::<Contact>("/contact", qos::SENSOR_DATA)
        .unwrap();
    let diag = node
        .subscription::<DiagnosticArray>("/diagnostics", qos::DEFAULT)
        .unwrap();
    let volts = node
        .publisher::<MotorVoltage>("/motor_voltage", qos::SENSOR_STREAM)
        .unwrap();
    let cmd = node
        .publisher::<std_msgs::String>("/hoppy_driver/command", qos::DEFAULT)
        .unwrap();

    let mut joint_msgs = 0u64;
    let mut touchdowns = 0u64;
    let mut last_js = None;
    let mut peak_velocity = [0.0f64, 0.0f64];
    let mut streaming_enabled = false;
    let mut take_all =
        |joint_msgs: &mut u64, touchdowns: &mut u64, streaming_enabled: &mut bool| {
            while let Ok(Some(m)) = js.take() {
                *joint_msgs += 1;
                if let [vh, vk] = m.velocity[..] {
                    peak_velocity = [peak_velocity[0].max(vh), peak_velocity[1].min(vk)];
                }
                last_js = Some(m);
            }
            while let Ok(Some(c)) = contact.take() {
                if c.event == Contact::EVENT_TOUCHDOWN {
                    *touchdowns += 1;
                }
            }
            while let Ok(Some(d)) = diag.take() {
                let v = &d.status[0].values;
                let get = |k: &str| v.iter().find(|kv| kv.key == k).map(|kv| kv.value.clone());
                if get("link").as_deref() == Some("Streaming")
                    && get("enabled").as_deref() == Some("true")
                {
                    *streaming_enabled = true;
                }
            }
        };

    // Drive 3 V / -3 V at 500 Hz for up to 10 s, until the motors have it.
    let start = Instant::now();
    let mut outputs_ok_at = None;
    while start.elapsed() < Duration::from_secs(15) {
        let _ = volts.publish(MotorVoltage {
            header: Header::default(),
            name: vec!["hip_joint".into(), "knee_joint".into()],
            volts: vec![3.0, -3.0],
        });
        take_all(&mut joint_msgs, &mut touchdowns, &mut streaming_enabled);
        if outputs_ok_at.is_none() && mcu.stats().outputs == [3.0, -3.0] {
            outputs_ok_at = Some(Instant::now());
        }
        if outputs_ok_at.is_some_and(|t| t.elapsed() > Duration::from_millis(1500)) {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        outputs_ok_at.is_some(),
        "volts never reached the motors: {:?}",
        mcu.stats()
    );
    assert!(joint_msgs > 500, "{joint_msgs} joint states");
    let m = last_js.clone().unwrap();
    assert_eq!(m.name, ["hip_joint", "knee_joint"]);
    assert_eq!(
        (m.position.len(), m.velocity.len(), m.effort.len()),
        (2, 2, 2)
    );
    // +3 V drove the hip up, -3 V the knee down...
    assert!(
        peak_velocity[0] > 0.5 && peak_velocity[1] < -0.5,
        "{peak_velocity:?}"
    );
    // ...until the soft limits (hip 2.4, knee -2.6 rad) stopped them.
    assert!(m.position[0] < 2.45 && m.position[1] > -2.65, "{m:?}");
    assert!(
        touchdowns >= 1,
        "no touchdown in 1.5 s of a 0.6 s contact cycle"
    );
    assert!(
        streaming_enabled,
        "diagnostics never said Streaming + enabled"
    );

    // E-stop over the command topic: the motors go to zero and stay there.
    let _ = cmd.publish(std_msgs::String {
        data: "estop".into(),
    });
    // The outputs can read zero a moment before the firmware has counted the e-stop frame:
    // wait for both.
    let t = Instant::now();
    let (mut zero, mut estopped) = (false, false);
    while t.elapsed() < Duration::from_secs(3) {
        let _ = volts.publish(MotorVoltage {
            header: Header::default(),
            name: vec![],
            volts: vec![3.0, -3.0],
        });
        let stats = mcu.stats();
        zero = stats.outputs == [0.0, 0.0];
        estopped = stats.firmware.estops >= 1;
        if zero && estopped {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(zero, "e-stop did not zero the motors: {:?}", mcu.stats());
    assert!(estopped, "the firmware saw no e-stop: {:?}", mcu.stats());

    // SIGTERM: clean exit.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(driver.0.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let t = Instant::now();
    let status = loop {
        if let Some(s) = driver.0.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(10) {
            let _ = driver.0.kill();
            panic!("driver did not stop on SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
}
