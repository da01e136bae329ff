"""Our nodes against an independent DDS implementation (Python cyclonedds 11), over real DDS.

Runs inside the project's private network namespace (`scripts/netns`); the Cyclone side uses
the loopback unicast configuration of `ros_peers` (set before any participant exists).
"""

import math
import random
import signal
import time

import pytest

import ros_peers as rp
from hoppy_bins import binary

RELIABLE = rp.qos(reliable=True, depth=10)


@pytest.fixture(scope="module")
def talker_bin():
    return binary("interop_talker")


@pytest.fixture(scope="module")
def listener_bin():
    return binary("interop_listener")


@pytest.fixture
def talker(talker_bin):
    node = rp.NodeProcess(talker_bin, ["--rate", "200"])
    node.wait_for("READY")
    yield node
    node.stop()


@pytest.fixture(scope="module")
def dp():
    return rp.participant(0)


def test_cyclone_subscriber_receives_joint_state_and_contact(talker, dp):
    js_reader = rp.reader(dp, "rt/joint_states", rp.JointState, rp.SENSOR_DATA)
    contact_reader = rp.reader(dp, "rt/contact", rp.Contact, rp.SENSOR_DATA)
    states = rp.collect(js_reader, 20, 15)
    contacts = rp.collect(contact_reader, 20, 15)
    assert len(states) >= 20 and len(contacts) >= 20
    assert all(
        s.name == ["boom_yaw_joint", "boom_pitch_joint", "hip_joint", "knee_joint"] for s in states
    )
    seqs = [s.position[0] for s in states]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), "in order, no duplicates"
    assert all(s.position[1:] == [0.1, 0.2, 0.3] for s in states)
    assert all(abs(time.time() - s.header.stamp.sec) < 60 for s in states), "wall-clock stamps"
    for c in contacts:
        assert c.source == 1
        if c.in_contact:
            assert c.normal_force == 10.0 and c.hop_index % 2 == 0
        else:
            assert math.isnan(c.normal_force), "NaN survives the wire"


def test_reliable_cyclone_subscriber_also_matches(talker, dp):
    r = rp.reader(dp, "rt/joint_states", rp.JointState, RELIABLE)
    assert len(rp.collect(r, 5, 15)) >= 5


def test_cyclone_publisher_motor_voltage_reaches_our_node(listener_bin, dp):
    node = rp.NodeProcess(listener_bin, ["--count", "5", "--timeout", "30"])
    node.wait_for("READY")
    w = rp.writer(dp, "rt/motor_voltage", rp.MotorVoltage, rp.qos(reliable=True, depth=5))
    deadline = time.monotonic() + 30
    k = 0
    while node.proc.poll() is None and time.monotonic() < deadline:
        k += 1
        if k % 4 == 0:  # bad ones: NaN, wrong joint, wrong count
            bad = [
                rp.MotorVoltage(name=["hip_joint", "knee_joint"], volts=[1.0, math.nan]),
                rp.MotorVoltage(name=["hip_joint", "ankle_joint"], volts=[1.0, 2.0]),
                rp.MotorVoltage(name=["hip_joint", "knee_joint"], volts=[1.0]),
            ][(k // 4) % 3]
            w.write(bad)
        else:
            w.write(
                rp.MotorVoltage(
                    header=rp.Header(stamp=rp.Time(sec=k, nanosec=7)),
                    name=["knee_joint", "hip_joint"],
                    volts=[-0.5 * k, 0.25 * k],
                )
            )
        time.sleep(0.02)
    assert node.stop() == 0
    counts = node.wait_for("COUNTS")
    assert counts.startswith("COUNTS accepted=5")
    accepted = [line for line in node.lines if line.startswith("MV ")]
    assert len(accepted) == 5
    for line in accepted:
        _, sec, nanosec, hip, knee = line.split()
        k = int(sec)
        assert nanosec == "7"
        assert hip.split("=")[0] == "hip_joint" and knee.split("=")[0] == "knee_joint"
        assert float(hip.split("=")[1]) == 0.25 * k, "reordered to the expected joint order"
        assert float(knee.split("=")[1]) == -0.5 * k
    rejected = [line for line in node.lines if line.startswith("REJECT ")]
    assert rejected, "bad commands are rejected with a reason"
    kinds = {line.split()[1] for line in rejected}
    assert kinds <= {"not_finite", "unexpected_joint", "length_mismatch"}


def test_late_transient_local_subscriber_gets_robot_description(talker, dp):
    time.sleep(2.0)  # the description was published once, at start-up
    r = rp.reader(dp, "rt/robot_description", rp.String, rp.qos(True, True, 1))
    got = rp.collect(r, 1, 15)
    assert got and got[0].data == '<robot name="hoppy"/>'


def test_volatile_subscriber_gets_no_old_description(talker, dp):
    time.sleep(1.0)
    r = rp.reader(dp, "rt/robot_description", rp.String, rp.qos(True, False, 1))
    assert rp.collect(r, 1, 3) == [], "a volatile reader must not get the latched sample"


def _value(v):
    return {1: v.bool_value, 2: v.integer_value, 3: v.double_value, 4: v.string_value}.get(
        v.type, list(v.double_array_value) if v.type == 8 else None
    )


def test_parameters_list_get_set_describe(talker, dp):
    events = rp.reader(dp, "rt/parameter_events", rp.ParameterEvent, rp.qos(True, False, 100))
    pc = rp.ParamClient(dp, "/interop_talker")
    assert pc.wait_matched(), "parameter services discovered"

    listed = pc.call("list_parameters", prefixes=[], depth=0).result
    every_node = {"use_sim_time", "cpu_affinity", "scheduling_policy", "nice"}
    assert set(listed.names) == {"count", "gain", "limits.hip", "mode", "rate"} | every_node
    assert listed.prefixes == ["limits"]
    assert pc.call("list_parameters", prefixes=["limits"], depth=1).result.names == ["limits.hip"]

    got = pc.call("get_parameters", names=["gain", "mode", "limits.hip", "nope"]).values
    assert [v.type for v in got] == [3, 4, 8, 0]
    assert [_value(v) for v in got[:3]] == [1.5, "sim", [-1.0, 1.0]]
    assert pc.call("get_parameter_types", names=["rate", "count", "nope"]).types == [3, 2, 0]
    # Node-wide: an integer array (ros2_control's cpu_affinity), a string and an integer,
    # start-up only.
    types = pc.call("get_parameter_types", names=["cpu_affinity", "scheduling_policy", "nice"]).types
    assert types == [7, 4, 2]
    got = pc.call("get_parameters", names=["scheduling_policy", "nice"]).values
    assert [_value(v) for v in got] == ["other", 0]

    def set_one(name, value):
        return pc.call("set_parameters", parameters=[rp.Parameter(name=name, value=value)]).results[0]

    ok = set_one("gain", rp.ParameterValue(type=3, double_value=2.5))
    assert ok.successful, ok.reason
    talker.wait_for("PARAM gain=2.5", timeout=5)
    assert _value(pc.call("get_parameters", names=["gain"]).values[0]) == 2.5

    rejected = {
        "validator": set_one("gain", rp.ParameterValue(type=3, double_value=7.0)),
        "range": set_one("gain", rp.ParameterValue(type=3, double_value=11.0)),
        "type": set_one("gain", rp.ParameterValue(type=4, string_value="x")),
        "read-only": set_one("mode", rp.ParameterValue(type=4, string_value="hw")),
        "unknown": set_one("nope", rp.ParameterValue(type=1, bool_value=True)),
        "step": set_one("count", rp.ParameterValue(type=2, integer_value=11)),
        "sim time": set_one("use_sim_time", rp.ParameterValue(type=1, bool_value=True)),
        "policy": set_one("scheduling_policy", rp.ParameterValue(type=4, string_value="batch")),
        "nice": set_one("nice", rp.ParameterValue(type=2, integer_value=-5)),
        "bad type code": set_one("gain", rp.ParameterValue(type=42, double_value=1.0)),
    }
    for what, r in rejected.items():
        assert not r.successful and r.reason, what
    assert "7 is not allowed" in rejected["validator"].reason
    assert "read-only" in rejected["read-only"].reason
    assert "read-only" in rejected["policy"].reason
    assert "read-only" in rejected["nice"].reason
    assert "not declared" in rejected["unknown"].reason
    assert "type code 42" in rejected["bad type code"].reason
    assert _value(pc.call("get_parameters", names=["gain"]).values[0]) == 2.5, "unchanged"

    atomic = pc.call(
        "set_parameters_atomically",
        parameters=[
            rp.Parameter(name="gain", value=rp.ParameterValue(type=3, double_value=3.0)),
            rp.Parameter(name="count", value=rp.ParameterValue(type=2, integer_value=99)),
        ],
    ).result
    assert not atomic.successful
    assert _value(pc.call("get_parameters", names=["gain"]).values[0]) == 2.5, "all or nothing"

    d = pc.call("describe_parameters", names=["rate", "count", "mode"]).descriptors
    assert d[0].type == 3 and d[0].floating_point_range[0].to_value == 10000.0
    assert d[0].description == "publish rate (Hz)"
    assert d[1].integer_range[0].step == 1
    assert d[2].read_only

    changes = []
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not changes:
        for ev in rp.take_valid(events):
            changes += [(p.name, p.value.double_value) for p in ev.changed_parameters]
            assert ev.node == "/interop_talker"
        time.sleep(0.02)
    assert ("gain", 2.5) in changes


def test_a_reply_waits_for_the_clients_reply_reader(talker):
    """A request can come before the node has discovered the client's reply reader (one
    endpoint's discovery lagging the other's), and a reply written then is lost to that
    volatile reader. The node waits for the reader (up to 100 ms), as rmw_cyclonedds and
    rmw_fastrtps do. The extreme case here: the client creates its reply reader only 20 ms
    after its request. Replying at once (as before), this client got no reply at all.
    A fresh participant: a reply reader left by another test's client must not count."""
    dp = rp.participant(0)
    rq_cls, rs_cls = rp.SERVICE_TYPES["get_parameters"]
    w = rp.writer(dp, "rq/interop_talker/get_parametersRequest", rq_cls, RELIABLE)
    deadline = time.monotonic() + 15
    while not w.get_matched_subscriptions():
        assert time.monotonic() < deadline, "request reader discovered"
        time.sleep(0.01)
    client = random.getrandbits(63)
    w.write(rq_cls(client_guid=client, sequence_number=1, names=["gain"]))
    time.sleep(0.02)
    r = rp.reader(dp, "rr/interop_talker/get_parametersReply", rs_cls, RELIABLE)
    reply = None
    deadline = time.monotonic() + 5
    while reply is None and time.monotonic() < deadline:
        reply = next((s for s in rp.take_valid(r) if s.client_guid == client), None)
        time.sleep(0.005)
    assert reply is not None, f"no reply; node output: {talker.lines}"
    assert [_value(v) for v in reply.values] == [1.5]
    # Found by the node (not sent after its wait ran out, when it warns).
    assert not [l for l in talker.lines if "reply reader is not matched" in l], talker.lines


# RIHS01 hashes as ROS 2 Jazzy's rosidl computes them (the reference values of
# msgs/tests/type_hashes.rs).
JOINT_STATE_HASH = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
GET_PARAMETERS_HASH = "RIHS01_bf9803d5c74cf989a5de3e0c2e99444599a627c7ff75f97b8c05b01003675cbc"
PARAMETER_EVENT_HASH = "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204"
# As zenoh-plugin-ros2dds quotes it for Jazzy (rosbags hashes `char` differently from rosidl).
PARTICIPANT_ENTITIES_INFO_HASH = (
    "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e"
)


def _endpoints(dp, topic_cls, topics, timeout=10.0):
    """Cyclone's own discovery data (DCPSPublication or DCPSSubscription) of `topics`."""
    from cyclonedds.builtin import BuiltinDataReader

    reader = BuiltinDataReader(dp, topic_cls)
    found = {}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not set(topics) <= set(found):
        for s in reader.take(N=256):
            if s.topic_name in topics:
                found[s.topic_name] = s
        time.sleep(0.05)
    assert set(topics) <= set(found), f"discovered only {sorted(found)}"
    return found


def test_endpoints_announce_the_jazzy_type_hash(talker, dp):
    """Jazzy's rmw puts `typehash=RIHS01_...;` into the USER_DATA of every reader and writer
    (REP-2011); `ros2 topic info -v` shows it and rosbag2 records it. Ours do too (RustDDS
    patch 16), the service's hash on its request and reply topics, as read by Cyclone."""
    from cyclonedds.builtin import BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
    from cyclonedds.qos import Policy

    def user_data(sample):
        return sample.qos[Policy.Userdata].data

    reply = "rr/interop_talker/get_parametersReply"
    pubs = _endpoints(dp, BuiltinTopicDcpsPublication, ["rt/joint_states", reply])
    assert pubs["rt/joint_states"].type_name == "sensor_msgs::msg::dds_::JointState_"
    assert user_data(pubs["rt/joint_states"]) == f"typehash={JOINT_STATE_HASH};".encode()
    assert user_data(pubs[reply]) == f"typehash={GET_PARAMETERS_HASH};".encode()
    request = "rq/interop_talker/get_parametersRequest"
    subs = _endpoints(dp, BuiltinTopicDcpsSubscription, [request])
    assert user_data(subs[request]) == f"typehash={GET_PARAMETERS_HASH};".encode()


def test_the_graph_endpoints_announce_the_jazzy_type_hash(talker, dp):
    """ros2-client makes some endpoints on its own: the participant's `ros_discovery_info`
    reader and writer, and a second `/parameter_events` writer per node. They announce their
    Jazzy hashes too: every writer on those topics (the Python peer has none)."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
    from cyclonedds.qos import Policy

    wanted = {"ros_discovery_info": PARTICIPANT_ENTITIES_INFO_HASH,
              "rt/parameter_events": PARAMETER_EVENT_HASH}
    reader = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    writers = {topic: {} for topic in wanted}
    deadline = time.monotonic() + 10.0
    # The talker's node has both /parameter_events writers; wait for two.
    while time.monotonic() < deadline and not (
        writers["ros_discovery_info"] and len(writers["rt/parameter_events"]) >= 2
    ):
        for s in reader.take(N=256):
            if s.topic_name in wanted:
                writers[s.topic_name][s.key] = s.qos[Policy.Userdata].data
        time.sleep(0.05)
    assert writers["ros_discovery_info"], "no ros_discovery_info writer discovered"
    assert len(writers["rt/parameter_events"]) >= 2, writers
    for topic, hash_ in wanted.items():
        for data in writers[topic].values():
            assert data == f"typehash={hash_};".encode(), (topic, data)


def test_rosout_carries_log_records(talker_bin, dp):
    r = rp.reader(dp, "rt/rosout", rp.Log, rp.qos(True, True, 1000))
    node = rp.NodeProcess(talker_bin, ["--duration", "1"])
    node.wait_for("DONE", timeout=20)
    node.stop()
    logs = rp.collect(r, 1, 5)
    started = [log for log in logs if "node started" in log.msg]
    assert started, [log.msg for log in logs]
    assert started[0].name == "interop_talker" and started[0].level == 20


def test_remap_and_params_from_command_line(talker_bin, dp, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    gain: 4.0\n/robot/t2:\n  ros__parameters:\n    count: 6\n")
    node = rp.NodeProcess(
        talker_bin,
        ["--ros-args", "-r", "__node:=t2", "-r", "__ns:=/robot", "-r", "/joint_states:=js",
         "--params-file", str(params), "-p", "rate:=50.0"],
    )
    assert node.wait_for("READY") == "READY /robot/t2"
    r = rp.reader(dp, "rt/robot/js", rp.JointState, rp.SENSOR_DATA)
    assert rp.collect(r, 3, 15), "remapped relative topic in the new namespace"
    pc = rp.ParamClient(dp, "/robot/t2")
    assert pc.wait_matched()
    got = pc.call("get_parameters", names=["gain", "count", "rate"]).values
    assert [_value(v) for v in got] == [4.0, 6, 50.0]
    node.stop()


@pytest.mark.parametrize(
    "args,env,needle",
    [
        (["--ros-args", "--enclave", "/e"], {}, "--enclave"),
        (["--ros-args", "--frobnicate"], {}, "--frobnicate"),
        (["--ros-args", "-p", "gain:=99.0"], {}, "gain"),
        ([], {"ROS_DOMAIN_ID": "500"}, "ROS_DOMAIN_ID"),
        ([], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "EVERYWHERE"}, "ROS_AUTOMATIC_DISCOVERY_RANGE"),
    ],
)
def test_bad_arguments_and_environment_are_named(talker_bin, args, env, needle):
    node = rp.NodeProcess(talker_bin, args, env)
    code = node.proc.wait(20)
    err = node.stderr()
    assert code != 0 and needle in err, err


def test_domain_id_and_discovery_range(talker_bin):
    """ROS_DOMAIN_ID separates graphs; OFF hides the node; LOCALHOST still reaches local peers."""
    dp7 = rp.participant(7)
    r7 = rp.reader(dp7, "rt/joint_states", rp.JointState, rp.SENSOR_DATA)
    for env, expect in [
        ({"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, True),
        ({"ROS_DOMAIN_ID": "8"}, False),
        ({"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, False),
        ({"ROS_DOMAIN_ID": "7", "ROS_LOCALHOST_ONLY": "1"}, True),
    ]:
        rp.take_valid(r7, 1000)
        node = rp.NodeProcess(talker_bin, ["--rate", "100"], env)
        node.wait_for("READY")
        got = rp.collect(r7, 3, 8 if expect else 4)
        node.stop()
        assert bool(got) == expect, env


def test_sigint_and_sigterm_shut_down_cleanly(talker_bin):
    for sig in (signal.SIGINT, signal.SIGTERM):
        node = rp.NodeProcess(talker_bin, ["--rate", "100"])
        node.wait_for("READY")
        t = time.monotonic()
        code = node.stop(sig)
        assert code == 0, node.stderr()
        assert time.monotonic() - t < 3
        assert any(line.startswith("DONE") for line in node.lines)
