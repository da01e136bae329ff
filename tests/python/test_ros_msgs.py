"""hoppy_msgs against independent implementations.

- rosbags (Ternaris) has its own REP-2011 hash computation and the Jazzy type store: every
  type hash we compute must equal its value; our own .msg files are loaded into it too.
- mcap-ros2-support parses the `ros2msg` schema text we produce and decodes the CDR bytes our
  Rust serde types produce with it: schema and encoding must agree field for field.
"""

import dataclasses
import json
import subprocess
from pathlib import Path

import pytest
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from hoppy_bins import ROOT, binary

MSG_DIR = ROOT / "msgs" / "msg"


@pytest.fixture(scope="module")
def infos():
    out = subprocess.run([binary("msg_info")], check=True, capture_output=True, text=True).stdout
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert len(lines) >= 10
    return {info["type"]: info for info in lines}


@pytest.fixture(scope="module")
def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"hoppy_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def test_hashes_match_rosbags(infos, typestore):
    for name, info in infos.items():
        assert info["hash"] == typestore.hash_rihs01(name), name


def test_dds_names(infos):
    for name, info in infos.items():
        pkg, kind, short = name.split("/")
        assert info["dds"] == f"{pkg}::{kind}::dds_::{short}_"


def _plain(value):
    """Message objects of either library as plain dicts/lists (constants left out)."""
    if dataclasses.is_dataclass(value):
        fields = [f.name for f in dataclasses.fields(value)]
    elif hasattr(value, "__slots__") or hasattr(value, "__dict__"):
        fields = getattr(value, "__slots__", None) or vars(value).keys()
    else:
        fields = None
    if fields is not None:
        return {
            k: _plain(getattr(value, k))
            for k in fields
            if not k.startswith("_") and not k.isupper()
        }
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def test_mcap_decodes_our_cdr_with_our_schema(infos, typestore):
    for name, info in infos.items():
        decoders = generate_dynamic(name, info["definition"])
        data = bytes.fromhex(info["cdr"])
        ours = _plain(decoders[name](data))
        theirs = _plain(typestore.deserialize_cdr(data, name))
        assert ours == theirs, name


def test_joint_state_sample_values(infos):
    js = generate_dynamic("sensor_msgs/msg/JointState", infos["sensor_msgs/msg/JointState"]["definition"])
    msg = js["sensor_msgs/msg/JointState"](bytes.fromhex(infos["sensor_msgs/msg/JointState"]["cdr"]))
    assert list(msg.name) == ["hip_joint", "knee_joint"]
    assert list(msg.position) == [0.5, -1.25]
    assert msg.header.stamp.sec == 12 and msg.header.frame_id == "world"


def test_definition_lists_dependencies_like_rosbag2(infos):
    text = infos["tf2_msgs/msg/TFMessage"]["definition"]
    sep = "\n" + "=" * 80 + "\n"
    names = [part.split("\n", 1)[0] for part in text.split(sep)[1:]]
    assert names == [
        # sorted by name as written, depth first, each once (rosbag2's order)
        "MSG: geometry_msgs/TransformStamped",
        "MSG: geometry_msgs/Transform",
        "MSG: geometry_msgs/Quaternion",
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]


def test_contact_sample_values(infos):
    name = "hoppy_msgs/msg/Contact"
    msg = generate_dynamic(name, infos[name]["definition"])[name](bytes.fromhex(infos[name]["cdr"]))
    assert (msg.in_contact, msg.normal_force, msg.event, msg.hop_index, msg.source) == (
        True,
        42.5,
        1,
        3,
        1,
    )


def test_cyclonedds_encodes_joint_state_like_we_do(infos):
    """An independent CDR encoder (Python cyclonedds, ROS IDL types) gives our bytes."""
    import ros_peers as rp

    js = rp.JointState(
        header=rp.Header(stamp=rp.Time(sec=12, nanosec=345), frame_id="world"),
        name=["hip_joint", "knee_joint"],
        position=[0.5, -1.25],
        velocity=[0.0, 2.0],
        effort=[],
    )
    ours = bytes.fromhex(infos["sensor_msgs/msg/JointState"]["cdr"])
    theirs = js.serialize()
    assert theirs[:2] == b"\x00\x01", "plain little-endian CDR encapsulation"
    assert theirs[4:] == ours[4:]


def test_cyclonedds_encodes_contact_like_we_do(infos):
    import ros_peers as rp

    c = rp.Contact(
        header=rp.Header(stamp=rp.Time(sec=12, nanosec=345), frame_id="world"),
        in_contact=True,
        normal_force=42.5,
        event=1,
        hop_index=3,
        source=1,
    )
    ours = bytes.fromhex(infos["hoppy_msgs/msg/Contact"]["cdr"])
    assert c.serialize()[4:] == ours[4:]
