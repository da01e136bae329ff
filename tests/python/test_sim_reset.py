"""`/sim/reset` in a running closed loop, driven by an independent DDS peer (Python cyclonedds).

A reset puts HOPPY back at the start state while the clock runs on; the hop count starts again
and the first hop after it is a first hop (no cycle mean speed), not a cycle spanning the jump
back along the boom.
"""

import json
import math
import subprocess
import time

import ros_peers as rp
from hoppy_bins import binary


RELIABLE = rp.qos(reliable=True, depth=200)


def test_a_reset_mid_run_starts_the_hops_again():
    dp = rp.participant(0)
    hops = rp.reader(dp, "rt/hop_summary", rp.HopSummary, RELIABLE)
    reset = rp.writer(dp, "rt/sim/reset", rp.Bool, rp.qos(reliable=True, depth=10))
    run = subprocess.Popen(
        [str(binary("hoppy")), "run", "--duration", "14", "--format", "json", "--timeout", "120"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen = []
    sent = False
    deadline = time.monotonic() + 120
    while run.poll() is None and time.monotonic() < deadline:
        seen.extend(rp.take_valid(hops))
        if not sent and len(seen) >= 10 and reset.get_matched_subscriptions():
            reset.write(rp.Bool(data=True))
            sent = True
        time.sleep(0.01)
    out, err = run.communicate(timeout=30)
    seen.extend(rp.take_valid(hops))
    assert run.returncode == 0, err[-2000:]
    assert sent, f"no reset sent: {len(seen)} hop summaries seen"
    index = [h.hop_index for h in seen]
    restart = next((i for i in range(1, len(index)) if index[i] < index[i - 1]), None)
    assert restart is not None, f"the hop count never started again: {index}"
    first_after = seen[restart]
    assert first_after.hop_index == 1, index
    # A first hop: no previous liftoff to measure a cycle from.
    assert math.isnan(first_after.mean_speed), first_after
    # Every measured cycle is a real one (HOPPY hops at about 1 m/s, never 3).
    speeds = [h.mean_speed for h in seen if not math.isnan(h.mean_speed)]
    assert speeds and all(abs(v) < 3.0 for v in speeds), speeds
    # And it hops again after the reset.
    assert len(seen) - restart >= 10, index
    assert json.loads(out)["summary"]["hops_completed"] >= 10
