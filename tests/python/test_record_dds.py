"""`hoppy record` over real DDS, read back by independent readers.

The recorder is its own process subscribed to every topic while `hoppy run` hops the simulated
robot (simulator and controller nodes, lockstep). The bag is read with rosbags (AnyReader, types
from the message definitions stored in the bag) and with mcap + mcap_ros2, and checked against
what the loop itself reported: the hop table `hoppy run` printed must be in the bag's
/hop_summary, and /joint_states must hold every control step (reliable QoS: nothing dropped).
A recorder killed with SIGKILL mid-run must leave a bag both readers open, with a gap-free
prefix of the steps.

Runs inside the private network namespace that scripts/test provides (DDS stays on loopback).
"""

from __future__ import annotations

import csv
import io
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from hoppy_bins import binary

PERIOD_NS = 1_000_000


def env(domain: int) -> dict[str, str]:
    e = dict(os.environ)
    e["ROS_DOMAIN_ID"] = str(domain)
    e["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    e.pop("RUST_LOG", None)
    return e


def start_recorder(bag: Path, domain: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [str(binary("hoppy")), "record", "-a", "-o", str(bag)],
        env=env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    # Give discovery a moment so that the recorder is there when the nodes start.
    time.sleep(1.0)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    return proc


def read_rosbags(bag: Path) -> dict[str, list]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def read_mcap(bag: Path) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, _message, decoded in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(decoded)
    return out


def time_ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def stamp_ns(header) -> int:
    return time_ns(header.stamp)


def distinct_steps(joint_states: list) -> list[int]:
    """Step indices of /joint_states (lockstep may resend a step: same stamp)."""
    return sorted({stamp_ns(m.header) // PERIOD_NS for m in joint_states})


def read_both(bag: Path) -> dict[str, list]:
    """The bag's messages by topic (rosbags), after checking that the metadata and the
    independent MCAP reader agree with it and that every topic of the loop is there."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    seen = read_rosbags(bag)
    counts = {t: len(v) for t, v in seen.items()}
    assert sum(counts.values()) == meta["message_count"]
    # The independent MCAP reader decodes the same messages, custom types included.
    assert {t: len(v) for t, v in read_mcap(bag).items()} == counts
    for topic in ("/joint_states", "/contact", "/motor_voltage", "/clock", "/hop_summary",
                  "/robot_description", "/tf", "/diagnostics"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    return seen


def assert_hop_table(table: list[dict], seen: dict[str, list]) -> None:
    # The hop table printed by `hoppy run` is the one the simulator published.
    hops = seen["/hop_summary"]
    assert [h.hop_index for h in hops] == list(range(1, 9))
    for row, h in zip(table, hops):
        assert abs(time_ns(h.touchdown_stamp) * 1e-9 - float(row["touchdown_s"])) < 1e-4
        assert abs(time_ns(h.liftoff_stamp) * 1e-9 - float(row["liftoff_s"])) < 1e-4
        assert abs(h.stance_duration - float(row["stance_s"])) < 1e-4
        assert abs(h.peak_normal_force - float(row["peak_grf_z_n"])) < 0.05
    # Contact events are consistent with the hops: 8 touchdowns sensed (the run stops at the
    # 8th liftoff, before a sample could show it).
    touchdowns = [c for c in seen["/contact"] if c.event == 1]
    assert len(touchdowns) == 8


def test_recorded_loop_holds_every_step_and_the_printed_hop_table(tmp_path: Path) -> None:
    domain = 40 + os.getpid() % 40
    bag = tmp_path / "bag"
    rec = start_recorder(bag, domain)
    try:
        run = subprocess.run(
            [str(binary("hoppy")), "run", "--hops", "8", "--format", "csv", "--timeout", "120"],
            env=env(domain), capture_output=True, text=True, timeout=180,
        )
        assert run.returncode == 0, run.stderr
        time.sleep(0.5)
    finally:
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=20)
    assert rec.returncode == 0, rec.stderr.read() if rec.stderr else ""
    table = list(csv.DictReader(io.StringIO(run.stdout)))
    assert len(table) == 8

    seen = read_both(bag)

    # Every control step from the first recorded one is there, with no gap. With -a the
    # recorder subscribes to a topic once it discovers it, as `ros2 bag record -a` does, so the
    # first few milliseconds of a node that starts after it can be missing.
    steps = distinct_steps(seen["/joint_states"])
    last_liftoff = float(table[-1]["liftoff_s"])
    assert steps[0] <= 50, steps[:5]
    assert steps == list(range(steps[0], steps[-1] + 1))
    assert steps[-1] * PERIOD_NS >= (last_liftoff - 0.002) * 1e9
    js = seen["/joint_states"][0]
    assert list(js.name) == ["boom_yaw_joint", "boom_pitch_joint", "hip_joint", "knee_joint"]
    # Each step's command is recorded too (the controller answers with the step's stamp), from
    # when the controller's writer has matched the recorder's reader on. That match is the two
    # participants' own discovery, beside the loop's: nearly always before step 0, but once (a
    # CI run of session 30, not again in 20 runs with or without load) none of the first 75+
    # commands was recorded while /joint_states was from step 0. So: no gap after the first
    # recorded command, which comes within the first half of the run.
    answered = sorted({stamp_ns(m.header) // PERIOD_NS for m in seen["/motor_voltage"]})
    assert answered, "no /motor_voltage recorded"
    first = answered[0]
    assert set(range(first, steps[-1])) <= set(answered), (first, steps[0], steps[-1])
    assert first <= steps[0] + len(steps) // 2, (first, steps[0], steps[-1])
    if first > steps[0] + 50:
        print(f"the first recorded command is step {first}, the first joint state step {steps[0]}")

    assert_hop_table(table, seen)


def test_recorder_killed_mid_run_leaves_a_readable_bag(tmp_path: Path) -> None:
    domain = 80 + os.getpid() % 40
    bag = tmp_path / "bag"
    rec = start_recorder(bag, domain)
    # Long enough to outlast the recorder's first commit (about 1 s) and the kill: lockstep
    # runs at 20-28x real time here since session 19, and 40 hops had ended by then. Long
    # enough, too, for the killed recorder's unacknowledged samples to fill the writers' send
    # windows (8192 samples) well before its lease runs out: before RustDDS patch 7 the
    # controller's publish then failed and the run died.
    run = subprocess.Popen(
        [str(binary("hoppy")), "run", "--hops", "600", "--format", "csv", "--timeout", "120"],
        env=env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        # Kill once the recorder has committed a chunk (metadata.yaml is rewritten at each
        # commit; chunks close after 1 s of log time), at no particular moment after that.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and run.poll() is None:
            try:
                text = (bag / "metadata.yaml").read_text()
                info = yaml.safe_load(text)["rosbag2_bagfile_information"]
                if info["message_count"] > 0:
                    break
            except (OSError, yaml.YAMLError, KeyError, TypeError):
                pass
            time.sleep(0.05)
        time.sleep(0.623)
        assert run.poll() is None, "the loop ended before the recorder was killed"
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
        out, err = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            run.kill()
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == -signal.SIGKILL
    assert run.returncode == 0, err  # the loop does not depend on its recorder

    seen = read_rosbags(bag)
    mcap_seen = read_mcap(bag)
    assert {t: len(v) for t, v in seen.items()} == {t: len(v) for t, v in mcap_seen.items()}
    steps = distinct_steps(seen["/joint_states"])
    # A gap-free prefix of the run, long enough to show the recording ran.
    assert steps[0] <= 50 and steps == list(range(steps[0], steps[-1] + 1))
    assert steps[-1] >= 500, steps[-1]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    # metadata.yaml never claims more than the storage holds.
    assert 0 < meta["message_count"] <= sum(len(v) for v in seen.values())


def test_run_record_takes_every_step_through_the_simulator_tap(tmp_path: Path) -> None:
    """`hoppy run --record`: the 1 kHz topics come through the simulator's recording tap (no
    DDS reader of them), the rest over DDS, all in one bag that both readers decode."""
    domain = 40 + (os.getpid() + 7) % 40
    bag = tmp_path / "bag"
    run = subprocess.run(
        [str(binary("hoppy")), "run", "--hops", "8", "--format", "csv", "--timeout", "120",
         "--record", str(bag)],
        env=env(domain), capture_output=True, text=True, timeout=180,
    )
    assert run.returncode == 0, run.stderr
    table = list(csv.DictReader(io.StringIO(run.stdout)))
    assert len(table) == 8
    seen = read_both(bag)
    # The tap starts with the simulator: every step from the very first one, none missing.
    steps = distinct_steps(seen["/joint_states"])
    assert steps == list(range(0, steps[-1] + 1)), steps[:5]
    assert steps[-1] * PERIOD_NS >= (float(table[-1]["liftoff_s"]) - 0.002) * 1e9
    answered = {stamp_ns(m.header) // PERIOD_NS for m in seen["/motor_voltage"]}
    assert set(steps[:-1]) <= answered
    assert len(distinct_steps(seen["/contact"])) == len(steps)
    assert_hop_table(table, seen)

    # Log times are the simulated time: a step's samples are logged at their stamp, and the
    # topics that came over DDS fall inside the run.
    from mcap.reader import make_reader

    last_step_ns = steps[-1] * PERIOD_NS
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            assert 0 <= message.log_time <= last_step_ns + 50 * PERIOD_NS, (
                channel.topic, message.log_time)
            if channel.topic == "/clock":
                stamp = int.from_bytes(message.data[4:8], "little") * 1_000_000_000 + \
                    int.from_bytes(message.data[8:12], "little")
                assert message.log_time == stamp


def test_launch_with_record_takes_every_step_through_the_tap(tmp_path: Path) -> None:
    """`hoppy launch sim record:=true`: the recorder (its own process, started with the nodes
    in any order) gets the simulator's 1 kHz topics through the recording tap."""
    domain = 40 + (os.getpid() + 13) % 40
    bag = tmp_path / "bag"
    e = env(domain)
    e["XDG_RUNTIME_DIR"] = str(tmp_path)
    out = subprocess.run(
        [str(binary("hoppy")), "launch", "sim", "hops:=5", "record:=true", f"bag:={bag}"],
        env=e, capture_output=True, text=True, timeout=180,
    )
    assert out.returncode == 0, out.stderr + out.stdout
    assert f"recording tap at {tmp_path}/hoppy_record_tap_{domain}.sock" in out.stdout + out.stderr
    seen = read_both(bag)
    steps = distinct_steps(seen["/joint_states"])
    assert steps == list(range(0, steps[-1] + 1)), steps[:5]
    assert len(seen["/hop_summary"]) == 5
    assert set(steps[:-1]) <= {stamp_ns(m.header) // PERIOD_NS for m in seen["/motor_voltage"]}
    # The recorder removes its socket when it stops.
    assert not list(tmp_path.glob("*.sock"))


def test_launch_hardware_with_record_takes_the_driver_samples_through_the_tap(tmp_path: Path) -> None:
    """`hoppy launch hardware fake_mcu:=true record:=true`: the driver's samples reach the bag
    through its recording tap (each logged at its own stamp), with the controller's answers."""
    domain = 40 + (os.getpid() + 19) % 40
    bag = tmp_path / "bag"
    params = tmp_path / "params.yaml"
    # As hoppy_cli/tests/hardware_loop.rs: calibrated at the fake robot's start pose, enabled.
    params.write_text("hoppy_driver:\n  ros__parameters:\n    calibration: at_startup\n"
                      "    auto_enable: true\n    sensor_timeout_ms: 150.0\n")
    e = env(domain)
    e["XDG_RUNTIME_DIR"] = str(tmp_path)
    proc = subprocess.Popen(
        [str(binary("hoppy")), "launch", "hardware", "fake_mcu:=true",
         f"port:={tmp_path / 'mcu'}", "record:=true", f"bag:={bag}", f"params_file:={params}"],
        env=e, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    at_stamp = 0
    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as stream:
            for _schema, channel, message in make_reader(stream).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == "/joint_states":
                    sec = int.from_bytes(message.data[4:8], "little", signed=True)
                    nsec = int.from_bytes(message.data[8:12], "little")
                    at_stamp += message.log_time == sec * 1_000_000_000 + nsec
    joint_states = counts.get("/joint_states", 0)
    assert joint_states > 2000, (counts, out[-2000:])
    assert at_stamp == joint_states, "tapped samples are logged at their stamp"
    assert counts.get("/contact", 0) == joint_states
    assert counts.get("/motor_voltage", 0) > 0.9 * joint_states, counts
    # Both readers agree on the whole bag.
    seen = read_rosbags(bag)
    assert {t: len(v) for t, v in read_mcap(bag).items()} == {t: len(v) for t, v in seen.items()}
