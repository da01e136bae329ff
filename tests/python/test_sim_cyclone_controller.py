"""The simulator node with an independent DDS peer (Python cyclonedds) as its controller.

A realtime simulator holds the robot and `/clock` until its first `/motor_voltage` command
(`wait_for_first_command`), then runs on the wall clock; after that single command the peer
goes silent, so the command timeout applies zero volts and the unpowered robot goes down. In
physical mode it comes to rest on its hip housing, which `/diagnostics` reports as the lowest
hip height.
"""

import time

import ros_peers as rp
from hoppy_bins import binary

RELIABLE = rp.qos(reliable=True, depth=200)
BEST_EFFORT = rp.qos(reliable=False, depth=200)
DURATION = 3.0  # simulated s after the first command


def stamp_s(t):
    return t.sec + t.nanosec * 1e-9


def diagnostics_values(arrays, name="hoppy_sim: stepping"):
    """Key -> value of the last status called `name`."""
    values = {}
    for a in arrays:
        for s in a.status:
            if s.name == name:
                values = {kv.key: kv.value for kv in s.values}
    return values


def test_a_realtime_simulator_waits_for_a_cyclone_controller_then_an_unpowered_robot_lies_on_its_housing():
    dp = rp.participant(0)
    clock = rp.reader(dp, "rt/clock", rp.Clock, BEST_EFFORT)
    joints = rp.reader(dp, "rt/joint_states", rp.JointState, BEST_EFFORT)
    diagnostics = rp.reader(dp, "rt/diagnostics", rp.DiagnosticArray, RELIABLE)
    command = rp.writer(dp, "rt/motor_voltage", rp.MotorVoltage, rp.qos(reliable=True, depth=10))
    sim = rp.NodeProcess(
        binary("hoppy_sim_node"),
        [
            "--ros-args",
            "-p", "stepping:=realtime",
            "-p", "mode:=physical",
            "-p", f"duration:={DURATION}",
        ],
    )
    try:
        deadline = time.monotonic() + 20
        while not command.get_matched_subscriptions() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert command.get_matched_subscriptions(), "the simulator subscribes /motor_voltage"

        # Held: the first sample again and again (every 20 ms), the clock at 0.
        held_clocks = rp.collect(clock, 10, 5)
        time.sleep(0.3)
        held_clocks += rp.take_valid(clock, 1000)
        held_joints = rp.take_valid(joints, 1000)
        assert len(held_clocks) >= 10, len(held_clocks)
        assert all(stamp_s(c.clock) == 0.0 for c in held_clocks), [c.clock for c in held_clocks]
        assert len(held_joints) >= 5
        assert all(j.position == held_joints[0].position for j in held_joints), "start pose held"
        assert all(stamp_s(j.header.stamp) == 0.0 for j in held_joints)

        # The first command, stamped for the first step (t = 0); then silence.
        sent_at = time.monotonic()
        command.write(
            rp.MotorVoltage(
                header=rp.Header(stamp=rp.Time(0, 0)),
                name=["hip_joint", "knee_joint"],
                volts=[0.0, 0.0],
            )
        )
        (clocks, arrays), ended = rp.collect_until_exit(
            sim.proc, [clock, diagnostics], 4 * DURATION + 10
        )
        ran_for = ended - sent_at
        assert sim.proc.poll() == 0, sim.stderr()[-2000:]
    finally:
        sim.stop()

    times = [stamp_s(c.clock) for c in clocks]
    assert times and max(times) >= DURATION - 0.1, max(times, default=None)
    assert times == sorted(times), "the clock never runs backwards"
    # Realtime: simulated time went as fast as the wall clock from the command on, not faster.
    assert ran_for >= 0.9 * DURATION, ran_for
    values = diagnostics_values(arrays)
    assert values.get("finished") == "true", values
    lowest = float(values["lowest_hip_height_m"])
    # The hip housing reaches 2.5 cm below the hip axis (URDF collision box); resting on it,
    # the spring-damper contact sinks a few millimetres. Without the body contact the hip
    # would go through the floor (below 0).
    assert 0.015 < lowest < 0.03, lowest
    assert int(values["command_timeouts"]) > 0, "zero volts came from the command timeout"


def test_a_late_transient_local_reader_gets_every_hop_summary_a_volatile_one_only_the_live_ones():
    dp = rp.participant(0)
    run = rp.NodeProcess(
        binary("hoppy"),
        ["run", "--stepping", "realtime", "--duration", "3", "--format", "json", "--timeout", "60"],
    )
    try:
        # Join after the first hops (HOPPY hops about every 0.2 s from the first command).
        time.sleep(2.0)
        late = rp.reader(dp, "rt/hop_summary", rp.HopSummary, rp.qos(reliable=True, transient_local=True, depth=1000))
        live = rp.reader(dp, "rt/hop_summary", rp.HopSummary, rp.qos(reliable=True, depth=1000))
        (got_late, got_live), _ = rp.collect_until_exit(run.proc, [late, live], 60)
        assert run.proc.returncode == 0, run.stderr()[-2000:]
    finally:
        run.stop()
    late_hops = [h.hop_index for h in got_late]
    live_hops = [h.hop_index for h in got_live]
    assert late_hops and late_hops[0] == 1, late_hops
    assert late_hops == list(range(1, len(late_hops) + 1)), "every hop, in order"
    assert len(late_hops) >= 8, late_hops
    # The volatile reader matched the same writer at the same time and missed the first hops.
    assert live_hops and live_hops[0] > 1, live_hops
    assert live_hops == late_hops[-len(live_hops):]
