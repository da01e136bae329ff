"""Cost of the live view on the 1 kHz realtime loop: runs `hoppy run --view --stepping realtime`
twice for the same duration, once with nobody watching and once with a headless Chromium on
the page plus a Foxglove client subscribed to every channel, and prints the simulator's
/diagnostics counters (overruns, late commands, timeouts, real-time factor) and the CPU time of
the `hoppy` process (monitor + viewer) for each. No pass/fail: numbers for the README.

    scripts/netns .venv/bin/python hoppy_view/tools/measure_cost.py [--duration 30]
"""

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import websocket

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("HOPPY_BIN_DIR", ROOT / "target" / "release"))
TICK = os.sysconf("SC_CLK_TCK")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_s(pid):
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / TICK


def page_status(port):
    ws = websocket.create_connection(f"ws://127.0.0.1:{port}/ws", timeout=10)
    deadline = time.time() + 5
    status = {}
    while time.time() < deadline:
        m = json.loads(ws.recv())
        if m.get("type") == "frame" and m["status"].get("diag:hoppy_sim: stepping"):
            status = m["status"]
            break
    ws.close()
    return status


def foxglove_all(port, stop, counter):
    ws = websocket.create_connection(f"ws://127.0.0.1:{port}/", timeout=10,
                                     subprotocols=["foxglove.websocket.v1"])
    chans = None
    while chans is None:
        m = json.loads(ws.recv())
        if m["op"] == "advertise":
            chans = m["channels"]
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": i, "channelId": c["id"]} for i, c in enumerate(chans)]}))
    while not stop.is_set():
        op, _ = ws.recv_data()
        if op == websocket.ABNF.OPCODE_BINARY:
            counter[0] += 1
    ws.close()


def run(duration, watched):
    port = free_port()
    proc = subprocess.Popen([str(BIN / "hoppy"), "run", "--view", "--view-port", str(port),
                             "--stepping", "realtime", "--duration", str(duration + 30)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ, HOPPY_BIN_DIR=str(BIN)))
    browser, stop, counter, profile = None, threading.Event(), [0], None
    try:
        deadline = time.time() + 20
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=1)
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        time.sleep(3)
        if watched:
            profile = tempfile.mkdtemp(prefix="hoppy_cost_")
            browser = subprocess.Popen(
                [shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
                 "--window-size=1400,1000", f"http://127.0.0.1:{port}/"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            threading.Thread(target=foxglove_all, args=(port, stop, counter), daemon=True).start()
        s0 = page_status(port)["diag:hoppy_sim: stepping"]
        c0, t0 = cpu_s(proc.pid), time.time()
        time.sleep(duration)
        s1 = page_status(port)["diag:hoppy_sim: stepping"]
        c1, t1 = cpu_s(proc.pid), time.time()
    finally:
        stop.set()
        if browser:
            browser.terminate()
            browser.wait(timeout=10)
            shutil.rmtree(profile, ignore_errors=True)
        proc.send_signal(2)
        proc.wait(timeout=20)
    d = lambda k: int(s1[k]) - int(s0[k])
    return {
        "watched": watched,
        "steps": d("steps"),
        "overruns": d("overruns"),
        "late_commands": d("late_commands"),
        "missed_commands": d("missed_commands"),
        "command_timeouts": d("command_timeouts"),
        "real_time_factor": float(s1["real_time_factor"]),
        "hoppy_cpu_pct": 100 * (c1 - c0) / (t1 - t0),
        "foxglove_msgs": counter[0],
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30)
    a = ap.parse_args()
    rows = [run(a.duration, False), run(a.duration, True)]
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.2f}" if isinstance(r[k], float) else str(r[k]) for k in keys))


if __name__ == "__main__":
    sys.exit(main())
