"""Independent readers decode every message of bags written by hoppy_bag.

The bags come from the example `write_fixture_bag` (hoppy_bag/examples), whose field values
are functions of the step index k = (log_time - T0) / 1 ms. Each bag is read with
  - rosbags (rosbags.rosbag2.Reader + a Jazzy typestore with our hoppy_msgs .msg files), and
  - mcap + mcap_ros2 (every storage file, decoded from the ros2msg schemas in the file),
and every decoded field is compared with the value the writer put there. Covered: each chunk
compression, splitting by size and by duration, and a writer killed with SIGKILL mid-run.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000
JOINTS = ["boom_yaw_joint", "boom_pitch_joint", "hip_joint", "knee_joint"]
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/contact": "hoppy_msgs/msg/Contact",
    "/motor_voltage": "hoppy_msgs/msg/MotorVoltage",
    "/chatter": "std_msgs/msg/String",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/hop_summary": "hoppy_msgs/msg/HopSummary",
}
EVERY = {"/chatter": 10, "/tf": 10, "/hop_summary": 100}


def fixture_binary() -> Path:
    bin_dir = Path(os.environ.get("HOPPY_BIN_DIR", ROOT / "target" / "release"))
    for candidate in (bin_dir / "examples" / "write_fixture_bag", bin_dir / "write_fixture_bag"):
        if candidate.is_file():
            return candidate
    pytest.skip(
        f"write_fixture_bag is not built in {bin_dir} "
        "(run `cargo build --release --workspace --all-targets`)"
    )


def write_bag(out: Path, *args: str) -> Path:
    subprocess.run([str(fixture_binary()), str(out), *args], check=True, capture_output=True)
    return out


# ---------------------------------------------------------------- expected values


def stamp(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def expected(topic: str, k: int) -> dict:
    t = T0 + k * 1_000_000
    kf = float(k)
    if topic == "/joint_states":
        return {
            "stamp": stamp(t),
            "frame_id": "",
            "name": JOINTS,
            "position": [kf * 0.001 * (j + 1) for j in range(4)],
            "velocity": [-0.5 * (j + 1) + kf * 1e-3 for j in range(4)],
            "effort": [0.25 * j + kf * 1e-6 for j in range(4)],
        }
    if topic == "/clock":
        return {"clock": stamp(t)}
    if topic == "/contact":
        return {
            "stamp": stamp(t),
            "frame_id": "toe",
            "in_contact": (k // 100) % 2 == 1,
            "normal_force": math.nan if k % 7 == 0 else kf * 0.5,
            "event": k % 3,
            "hop_index": k // 100,
            "source": 1,
        }
    if topic == "/motor_voltage":
        return {
            "stamp": stamp(t),
            "name": ["hip_joint", "knee_joint"],
            "volts": [(k % 100) * 0.1 - 5.0, 3.0 - (k % 50) * 0.2],
        }
    if topic == "/chatter":
        return {"data": f"hop {k} \u00e9t\u00e9"}
    if topic == "/tf":
        return {
            "stamp": stamp(t),
            "frame_id": "world",
            "child_frame_id": "boom",
            "translation": (kf * 0.01, 2.0, 3.0),
            "rotation": (0.0, 0.0, 0.0, 1.0),
        }
    if topic == "/hop_summary":
        return {
            "stamp": stamp(t),
            "hop_index": k // 100,
            "touchdown_stamp": stamp(t - min(300_000_000, t)),
            "liftoff_stamp": stamp(t),
            "stance_duration": 0.3,
            "flight_duration": math.nan if k == 0 else 0.2,
            "apex_height": 0.25 + kf * 1e-5,
            "touchdown_speed": 1.0,
            "liftoff_speed": 1.1,
            "mean_speed": kf * 1e-4,
            "peak_normal_force": 80.0,
            "electrical_energy": 12.5,
        }
    raise AssertionError(topic)


def st(t) -> tuple[int, int]:
    return int(t.sec), int(t.nanosec)


def fields(topic: str, m) -> dict:
    """The decoded message as the same dict shape as `expected` (works for both readers)."""
    if topic == "/joint_states":
        return {
            "stamp": st(m.header.stamp),
            "frame_id": m.header.frame_id,
            "name": list(m.name),
            "position": [float(x) for x in m.position],
            "velocity": [float(x) for x in m.velocity],
            "effort": [float(x) for x in m.effort],
        }
    if topic == "/clock":
        return {"clock": st(m.clock)}
    if topic == "/contact":
        return {
            "stamp": st(m.header.stamp),
            "frame_id": m.header.frame_id,
            "in_contact": bool(m.in_contact),
            "normal_force": float(m.normal_force),
            "event": int(m.event),
            "hop_index": int(m.hop_index),
            "source": int(m.source),
        }
    if topic == "/motor_voltage":
        return {
            "stamp": st(m.header.stamp),
            "name": list(m.name),
            "volts": [float(x) for x in m.volts],
        }
    if topic == "/chatter":
        return {"data": m.data}
    if topic == "/tf":
        (tr,) = m.transforms
        v, q = tr.transform.translation, tr.transform.rotation
        return {
            "stamp": st(tr.header.stamp),
            "frame_id": tr.header.frame_id,
            "child_frame_id": tr.child_frame_id,
            "translation": (v.x, v.y, v.z),
            "rotation": (q.x, q.y, q.z, q.w),
        }
    if topic == "/hop_summary":
        out = {"stamp": st(m.header.stamp), "hop_index": int(m.hop_index)}
        out["touchdown_stamp"] = st(m.touchdown_stamp)
        out["liftoff_stamp"] = st(m.liftoff_stamp)
        for key in (
            "stance_duration", "flight_duration", "apex_height", "touchdown_speed",
            "liftoff_speed", "mean_speed", "peak_normal_force", "electrical_energy",
        ):
            out[key] = float(getattr(m, key))
        return out
    raise AssertionError(topic)


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def check_message(topic: str, log_time: int, decoded, seen: dict[str, list[int]]) -> None:
    assert (log_time - T0) % 1_000_000 == 0
    k = (log_time - T0) // 1_000_000
    assert k % EVERY.get(topic, 1) == 0, (topic, k)
    got, want = fields(topic, decoded), expected(topic, k)
    for key in want:
        assert same(got[key], want[key]), (topic, k, key, got[key], want[key])
    seen.setdefault(topic, []).append(k)


def check_complete(seen: dict[str, list[int]], steps: int) -> None:
    """Every topic has exactly the steps 0..steps-1 (at its rate), no gaps, no duplicates."""
    assert set(seen) == set(TOPICS)
    for topic, ks in seen.items():
        every = EVERY.get(topic, 1)
        assert sorted(ks) == list(range(0, steps, every)), topic


def check_prefix(seen: dict[str, list[int]]) -> int:
    """Every topic holds a gap-free prefix of its steps, all ending within one step of each
    other (a commit may fall between two topics of one step); returns the last step."""
    assert set(seen) == set(TOPICS)
    last = max(seen["/joint_states"])
    for topic, ks in seen.items():
        every = EVERY.get(topic, 1)
        end = max(ks)
        assert sorted(ks) == list(range(0, end + 1, every)), topic
        assert last - every <= end <= last + 1, (topic, end, last)
    return last


# ---------------------------------------------------------------- readers


def typestore():
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted((ROOT / "msgs" / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"hoppy_msgs/msg/{path.stem}"))
    assert len(types) >= 3, "hoppy_msgs/msg/*.msg not found"
    store.register(types)
    return store


def read_rosbags(bag: Path) -> tuple[dict[str, list[int]], int]:
    from rosbags.rosbag2 import Reader

    store = typestore()
    seen: dict[str, list[int]] = {}
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in conns.items()} == TOPICS
        for conn, log_time, raw in reader.messages():
            check_message(conn.topic, log_time, store.deserialize_cdr(raw, conn.msgtype), seen)
        return seen, reader.message_count


def read_mcap(bag: Path) -> dict[str, list[int]]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    seen: dict[str, list[int]] = {}
    for name in meta["relative_file_paths"]:
        with open(bag / name, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == "ros2"
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                assert schema.encoding == "ros2msg"
                assert schema.name == TOPICS[channel.topic]
                assert channel.message_encoding == "cdr"
                qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
                assert qos[0]["history"] == "unknown"
                assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
                assert message.publish_time == message.log_time
                check_message(channel.topic, message.log_time, decoded, seen)
    return seen


# ---------------------------------------------------------------- tests


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_every_message_decodes_with_both_readers(tmp_path: Path, compression: str) -> None:
    steps = 1000
    bag = write_bag(
        tmp_path / "bag", "--steps", str(steps), "--compression", compression,
        "--chunk-duration-ms", "300",
    )
    seen, message_count = read_rosbags(bag)
    check_complete(seen, steps)
    check_complete(read_mcap(bag), steps)
    assert message_count == sum(len(v) for v in seen.values())

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["bag_0.mcap"]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    assert meta["duration"]["nanoseconds"] == (steps - 1) * 1_000_000
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {t: len(seen[t]) for t in TOPICS}
    clock = next(t for t in meta["topics_with_message_count"] if t["topic_metadata"]["name"] == "/clock")
    assert clock["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert meta["custom_data"] == {"generator": "hoppy_bag write_fixture_bag"}
    assert meta["ros_distro"] == "jazzy"
    # The file was finished: it has a summary with one chunk index per chunk.
    from mcap.reader import make_reader

    with open(bag / "bag_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == sum(counts.values())
    assert len(summary.chunk_indexes) >= 2
    expected_compression = "" if compression == "none" else compression
    assert {c.compression for c in summary.chunk_indexes} == {expected_compression}


@pytest.mark.parametrize(
    "split", [("--split-size", "150000"), ("--split-duration-ms", "500")], ids=["size", "duration"]
)
def test_split_bags_read_whole(tmp_path: Path, split: tuple[str, str]) -> None:
    steps = 2000
    bag = write_bag(tmp_path / "bag", "--steps", str(steps), "--compression", "zstd", *split)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    names = meta["relative_file_paths"]
    assert len(names) >= 3
    assert names == [f"bag_{i}.mcap" for i in range(len(names))]
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(names)
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"]
    if split[0] == "--split-duration-ms":
        # Log-time split: every file spans less than 500 ms.
        assert all(f["duration"]["nanoseconds"] < 500_000_000 for f in meta["files"])
    seen, _ = read_rosbags(bag)
    check_complete(seen, steps)
    check_complete(read_mcap(bag), steps)


def test_killed_writer_leaves_a_readable_bag(tmp_path: Path) -> None:
    """SIGKILL mid-run: both readers read a gap-free prefix missing at most the open chunk."""
    bag = tmp_path / "bag"
    chunk_ms = 200
    proc = subprocess.Popen(
        [str(fixture_binary()), str(bag), "--realtime", "--chunk-duration-ms", str(chunk_ms),
         "--compression", "zstd"],
        stdout=subprocess.PIPE, text=True,
    )
    last_step = -1
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 30
        while last_step < 1500 and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            last_step = int(line.split()[1])
        # Kill at a moment unrelated to chunk boundaries.
        time.sleep(0.037)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert last_step >= 1499, "writer did not run long enough"

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    seen, _ = read_rosbags(bag)
    mcap_seen = read_mcap(bag)
    assert {t: sorted(v) for t, v in seen.items()} == {t: sorted(v) for t, v in mcap_seen.items()}
    last = check_prefix(seen)
    # At most the open chunk (<= chunk_ms of log time, plus scheduling slack) is lost.
    assert last >= last_step - chunk_ms - 150, (last, last_step)
    # metadata.yaml was rewritten at the last commit: it never claims more than is stored.
    assert 0 < meta["message_count"] <= sum(len(v) for v in seen.values())


# ---------------------------------------------------------------- bags from another writer


def example_binary(name: str, crate_hint: str) -> Path:
    bin_dir = Path(os.environ.get("HOPPY_BIN_DIR", ROOT / "target" / "release"))
    for candidate in (bin_dir / "examples" / name, bin_dir / name):
        if candidate.is_file():
            return candidate
    pytest.skip(f"{name} ({crate_hint}) is not built in {bin_dir}")


def rosbags_writer_bag(path: Path, messages) -> None:
    """Writes a Jazzy (version 9, MCAP) bag with rosbags' own writer: an independent writer,
    standing in for `ros2 bag record`. `messages` yields (topic, msgtype, log_ns, msg)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, msgtype, log_ns, msg in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], log_ns, store.serialize_cdr(msg, msgtype))


def test_our_reader_reads_a_rosbags_written_bag(tmp_path: Path) -> None:
    dump = example_binary("dump_bag", "hoppy_bag")
    store = typestore()
    Str = store.types["std_msgs/msg/String"]
    Contact = store.types["hoppy_msgs/msg/Contact"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    written = []
    for k in range(300):
        t = T0 + k * 1_000_000
        written.append(("/chatter", "std_msgs/msg/String", t, Str(data=f"m{k}")))
        contact = Contact(
            header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="toe"),
            in_contact=k % 2 == 0, normal_force=float(k), event=0, hop_index=k, source=1,
        )
        written.append(("/contact", "hoppy_msgs/msg/Contact", t, contact))
    rosbags_writer_bag(tmp_path / "bag", written)
    out = subprocess.run([str(dump), str(tmp_path / "bag")], check=True, capture_output=True, text=True)
    lines = [l for l in out.stdout.splitlines() if not l.startswith("#")]
    assert not [l for l in out.stdout.splitlines() if l.startswith("#")], out.stdout[:500]
    assert len(lines) == len(written)
    got = sorted(tuple(l.split("\t")) for l in lines)
    want = sorted(
        (topic, msgtype, str(t), str(t), store.serialize_cdr(msg, msgtype).hex())
        for topic, msgtype, t, msg in written
    )
    assert got == want


def test_analysis_of_a_rosbags_written_hopping_bag(tmp_path: Path) -> None:
    """A bag as `ros2 bag record` would write it (wall-clock stamps): the analysis finds the
    hops at the written contact times and the speed set by the yaw rate."""
    analyze = example_binary("analyze_bag", "hoppy_analysis")
    store = typestore()
    JointState = store.types["sensor_msgs/msg/JointState"]
    Contact = store.types["hoppy_msgs/msg/Contact"]
    MotorVoltage = store.types["hoppy_msgs/msg/MotorVoltage"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    import numpy as np

    rboom = 0.556  # HOPPY_MODEL.md LB
    speed = 0.8
    omega = speed / rboom
    touchdowns_ms = [300 + 500 * n for n in range(6)]
    stance_ms = 150

    def in_stance(ms: int) -> bool:
        return any(td <= ms < td + stance_ms for td in touchdowns_ms)

    msgs = []
    for ms in range(3300):
        t = T0 + ms * 1_000_000
        header = Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="")
        q = np.array([omega * ms * 1e-3, 0.0, 1.0472, -1.5708])
        dq = np.array([omega, 0.0, 0.0, 0.0])
        msgs.append(("/joint_states", "sensor_msgs/msg/JointState", t, JointState(
            header=header, name=JOINTS, position=q, velocity=dq, effort=np.zeros(4))))
        msgs.append(("/contact", "hoppy_msgs/msg/Contact", t, Contact(
            header=header, in_contact=in_stance(ms), normal_force=50.0 if in_stance(ms) else 0.0,
            event=0, hop_index=0, source=2)))
        msgs.append(("/motor_voltage", "hoppy_msgs/msg/MotorVoltage", t, MotorVoltage(
            header=header, name=["hip_joint", "knee_joint"], volts=np.array([1.0, 1.0]))))
    rosbags_writer_bag(tmp_path / "bag", msgs)
    out = tmp_path / "analysis"
    subprocess.run([str(analyze), str(tmp_path / "bag"), str(out)], check=True, capture_output=True)
    rows = [l.split(",") for l in (out / "hops.csv").read_text().splitlines()]
    header, rows = rows[0], rows[1:]
    assert header[:8] == ["hop", "touchdown_s", "liftoff_s", "stance_s", "apex_hip_height_m",
                          "liftoff_speed_mps", "touchdown_speed_mps", "peak_grf_z_n"]
    assert len(rows) == len(touchdowns_ms)
    for row, td in zip(rows, touchdowns_ms):
        col = dict(zip(header, row))
        assert abs(float(col["touchdown_s"]) - td * 1e-3) < 1e-9
        assert abs(float(col["stance_s"]) - stance_ms * 1e-3) < 1e-9
        assert abs(float(col["liftoff_speed_mps"]) - speed) < 1e-3
        assert abs(float(col["peak_grf_z_n"]) - 50.0) < 1e-9
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["hops"] == len(touchdowns_ms)
    assert abs(summary["mean_speed_mps"] - speed) < 1e-3
    for name in ("figure.png", "experiments.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
