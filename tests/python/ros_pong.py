"""Cyclone DDS (Python) pong for the latency bench: echoes rt/ping to rt/pong.

Started by `ping_pong bench`; prints READY once its endpoints exist, answers from a
listener callback (no polling), exits after --duration seconds.
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import ros_peers as rp  # noqa: E402
from cyclonedds.core import Listener  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--best-effort", action="store_true", help="both topics best-effort")
    args = ap.parse_args()
    dp = rp.participant(0)
    q = rp.qos(reliable=not args.best_effort, depth=5)
    w = rp.writer(dp, "rt/pong", rp.JointState, q)

    def on_data(reader):
        for s in rp.take_valid(reader):
            w.write(s)

    reader = DataReader(
        dp, Topic(dp, "rt/ping", rp.JointState), qos=q, listener=Listener(on_data_available=on_data)
    )
    print("READY", flush=True)
    time.sleep(args.duration)
    del reader


if __name__ == "__main__":
    main()
