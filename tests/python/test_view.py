"""The live view (hoppy_view) end to end: `hoppy run --view` in realtime, then
(a) a Foxglove WebSocket client checks the advertised channels and schemas, the latched URDF,
    and that joint states arrive at about the published rate;
(b) headless Chromium (Debian's package) opens the page over the DevTools protocol: two
    screenshots differ where the robot and the plots are drawn, and moving the speed control
    changes the robot's measured speed.

Run inside the network namespace:
    scripts/netns .venv/bin/python -m pytest -q tests/python/test_view.py
Needs `websocket-client` (pip) and Debian's `chromium` for (b).
"""

import json
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import urllib.request
import zlib
from pathlib import Path

import pytest

from hoppy_bins import binary

websocket = pytest.importorskip("websocket", reason="pip install websocket-client")

SIM_RATE_HZ = 1000.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url: str, timeout: float) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=1) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"{url} did not answer within {timeout} s")


@pytest.fixture(scope="module")
def chromium():
    """Headless Chromium with the DevTools protocol, started before the simulation so that
    its start-up (seconds of CPU on a 2-core machine) does not starve the realtime loop.
    None if Debian's chromium is not installed (the browser tests then skip)."""
    exe = shutil.which("chromium")
    if exe is None:
        yield None
        return
    profile = tempfile.mkdtemp(prefix="hoppy_chromium_")
    # At a lower priority than the 1 kHz loop: on a 2-core CI machine the browser's software
    # rendering otherwise takes whole scheduler slices from the simulator and the controller.
    # (The loop's own behaviour under such load is measured and documented, not tested here:
    # hoppy_view/README.md, hoppy_controller_node/README.md "Losing the gait".)
    proc = subprocess.Popen(
        ["nice", "-n", "15", exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={profile}", "--remote-debugging-port=0", "--window-size=1400,1000",
         "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        deadline = time.time() + 30
        while not port_file.exists() and time.time() < deadline:
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
            target = next(t for t in json.load(r) if t["type"] == "page")
        dt = DevTools(target["webSocketDebuggerUrl"])
        dt.call("Page.enable")
        time.sleep(2)  # let the start-up settle
        yield dt
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def live_run(chromium):
    if os.environ.get("HOPPY_IN_NETNS") != "1":
        pytest.skip("DDS test: run inside scripts/netns")
    hoppy = binary("hoppy")
    binary("hoppy_sim_node")
    binary("hoppy_controller_node")
    port = free_port()
    log = tempfile.NamedTemporaryFile(prefix="hoppy_view_", suffix=".log", delete=False)
    env = dict(os.environ, HOPPY_BIN_DIR=str(hoppy.parent))
    proc = subprocess.Popen(
        [str(hoppy), "run", "--view", "--view-port", str(port), "--duration", "120",
         "--stepping", "realtime", "--speed", "1.0"],
        stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        wait_http(f"http://127.0.0.1:{port}/", 20)
        yield {"port": port, "proc": proc}
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        print(Path(log.name).read_text()[-3000:])


# ---- Foxglove ---------------------------------------------------------------------------

def foxglove_connect(port):
    ws = websocket.create_connection(
        f"ws://127.0.0.1:{port}/", subprotocols=["foxglove.websocket.v1"], timeout=10)
    assert ws.getsubprotocol() == "foxglove.websocket.v1"
    return ws


def read_ops(ws, want, timeout=10.0):
    got = {}
    deadline = time.time() + timeout
    while time.time() < deadline and not want <= set(got):
        op, data = ws.recv_data()
        if op == websocket.ABNF.OPCODE_TEXT:
            m = json.loads(data)
            got[m["op"]] = m
    return got


def cdr_strings(buf, off, count):
    out = []
    for _ in range(count):
        off = (off + 3) & ~3
        (n,) = struct.unpack_from("<I", buf, off)
        off += 4
        out.append(buf[off:off + n - 1].decode())
        off += n
    return out, off


def joint_names(cdr: bytes):
    """Names of a CDR sensor_msgs/JointState (after the 4-byte encapsulation header)."""
    b = cdr[4:]
    off = 8  # stamp
    (n,) = struct.unpack_from("<I", b, off)
    off += 4 + n  # frame_id
    off = (off + 3) & ~3
    (count,) = struct.unpack_from("<I", b, off)
    names, _ = cdr_strings(b, off + 4, count)
    return names


def test_foxglove_channels_schemas_and_joint_state_rate(live_run):
    ws = foxglove_connect(live_run["port"])
    ops = read_ops(ws, {"serverInfo", "advertise"})
    assert "time" in ops["serverInfo"]["capabilities"]
    chans = {c["topic"]: c for c in ops["advertise"]["channels"]}
    expected = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/contact": "hoppy_msgs/msg/Contact",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
        "/hop_summary": "hoppy_msgs/msg/HopSummary",
        "/cmd_speed": "std_msgs/msg/Float64",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    for topic, type_name in expected.items():
        c = chans[topic]
        assert c["schemaName"] == type_name
        assert c["encoding"] == "cdr" and c["schemaEncoding"] == "ros2msg"
    js_schema = chans["/joint_states"]["schema"]
    assert "string[] name" in js_schema and "MSG: std_msgs/Header" in js_schema
    assert "MSG: builtin_interfaces/Time" in js_schema
    assert "MSG: geometry_msgs/Transform" in chans["/tf"]["schema"]

    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": 10, "channelId": chans["/joint_states"]["id"]},
        {"id": 11, "channelId": chans["/robot_description"]["id"]},
    ]}))
    # Let the stream start, then count over a window of wall time.
    urdf = None
    names = None
    counts = {10: 0, 11: 0}
    stamps = []
    warm = time.time() + 3.0
    while time.time() < warm:
        op, data = ws.recv_data()
        if op == websocket.ABNF.OPCODE_BINARY and data[0] == 1:
            sub, = struct.unpack_from("<I", data, 1)
            if sub == 11:
                (n,) = struct.unpack_from("<I", data, 13 + 4)
                urdf = data[13 + 8:13 + 8 + n - 1].decode()
            if sub == 10 and names is None:
                names = joint_names(data[13:])
    window = 4.0
    end = time.time() + window
    while time.time() < end:
        op, data = ws.recv_data()
        if op == websocket.ABNF.OPCODE_BINARY and data[0] == 1:
            sub, stamp = struct.unpack_from("<IQ", data, 1)
            counts[sub] = counts.get(sub, 0) + 1
            if sub == 10:
                stamps.append(stamp)
    ws.close()
    assert urdf is not None and "<robot" in urdf and "hip_joint" in urdf, "latched URDF"
    assert names is not None and "hip_joint" in names and "knee_joint" in names
    # The simulator publishes at 1 kHz of simulated time, stepped on the wall clock.
    rate = counts[10] / window
    assert 0.6 * SIM_RATE_HZ <= rate <= 1.2 * SIM_RATE_HZ, f"joint states at {rate:.0f} Hz"
    # Stamps advance by the step period (1 ms), none out of order.
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert min(steps) > 0
    assert sorted(steps)[len(steps) // 2] == 1_000_000


def test_foxglove_rejects_unknown_channels(live_run):
    ws = foxglove_connect(live_run["port"])
    read_ops(ws, {"serverInfo", "advertise"})
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999}]}))
    ops = read_ops(ws, {"status"})
    assert ops["status"]["level"] == 2 and "999" in ops["status"]["message"]
    ws.close()


# ---- Chromium over the DevTools protocol --------------------------------------------------

def png_pixels(png: bytes):
    """(width, height, rows of bytes) of an 8-bit RGB/RGBA PNG, without external libraries."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    off, idat, w = 8, b"", 0
    while off < len(png):
        (n,) = struct.unpack_from(">I", png, off)
        kind = png[off + 4:off + 8]
        body = png[off + 8:off + 8 + n]
        if kind == b"IHDR":
            w, h, depth, color = struct.unpack_from(">IIBB", body)
            assert depth == 8 and color in (2, 6)
            bpp = 3 if color == 2 else 4
        elif kind == b"IDAT":
            idat += body
        off += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows


def changed_pixels(a: bytes, b: bytes) -> int:
    wa, ha, bpp, ra = png_pixels(a)
    wb, hb, _, rb = png_pixels(b)
    assert (wa, ha) == (wb, hb)
    n = 0
    for x, y in zip(ra, rb):
        if x != y:
            n += sum(1 for i in range(0, len(x), bpp) if x[i:i + 3] != y[i:i + 3])
    return n


class DevTools:
    def __init__(self, ws_url):
        self.ws = websocket.create_connection(ws_url, timeout=30, suppress_origin=True)
        self.next = 0

    def call(self, method, **params):
        self.next += 1
        self.ws.send(json.dumps({"id": self.next, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == self.next:
                if "error" in m:
                    raise AssertionError(f"{method}: {m['error']}")
                return m["result"]

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True)
        return r["result"].get("value")

    def shot(self, rect):
        import base64
        clip = dict(x=rect["x"], y=rect["y"], width=rect["w"], height=rect["h"], scale=1)
        return base64.b64decode(self.call("Page.captureScreenshot", format="png", clip=clip)["data"])


@pytest.fixture(scope="module")
def browser(chromium, live_run):
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    chromium.call("Page.navigate", url=f"http://127.0.0.1:{live_run['port']}/")
    return chromium


def wait_for(dt, expr, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if dt.eval(expr):
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what} ({expr})")


def rect_of(dt, canvas_id):
    return dt.eval(
        f"(() => {{ const r = document.getElementById('{canvas_id}').getBoundingClientRect();"
        f" return {{x: r.x, y: r.y, w: r.width, h: r.height}}; }})()")


def test_page_draws_a_moving_robot_and_moving_plots(browser):
    dt = browser
    wait_for(dt, "window.hoppy && window.hoppy.model !== null && window.hoppy.samples.length > 50",
             30, "model and samples")
    assert dt.eval("window.hoppy.controls") is True
    assert dt.eval("window.hoppy.model.joints.join(',')") == \
        "boom_yaw_joint,boom_pitch_joint,hip_joint,knee_joint"
    regions = {k: rect_of(dt, k) for k in ("side", "three", "plot_speed", "plot_height",
                                           "plot_force", "plot_torque")}
    first = {k: dt.shot(r) for k, r in regions.items()}
    t0 = dt.eval("window.hoppy.lastT")
    time.sleep(1.0)
    second = {k: dt.shot(r) for k, r in regions.items()}
    t1 = dt.eval("window.hoppy.lastT")
    assert t1 > t0 + 0.3, "data time advances on the page"
    for k in regions:
        n = changed_pixels(first[k], second[k])
        area = regions[k]["w"] * regions[k]["h"]
        # Something is drawn and it moves: at least 0.2 % of the panel changed.
        assert n > 0.002 * area, f"{k}: only {n} pixels changed"
    # The robot itself is drawn: the leg colour is present in the side view.
    w, h, bpp, rows = png_pixels(second["side"])
    # (#1565c0 and #0d47a1, antialiased: strongly blue pixels)
    leg = sum(1 for r in rows for i in range(0, len(r), bpp)
              if r[i + 2] > 140 and r[i] < 60 and r[i + 1] < 130)
    assert leg > 100, f"{leg} leg pixels in the side view"


def test_speed_control_changes_the_measured_speed(browser):
    dt = browser
    wait_for(dt, "window.hoppy && window.hoppy.samples.length > 50", 30, "samples")
    # Settle at the start speed (1.0 m/s), read the page's measured speed (boom travel / 1 s).
    wait_for(dt, "window.hoppy.lastT > 8", 40, "8 s of hopping")
    before = dt.eval("window.hoppy.speed")
    assert before > 0.7, f"hopping forward at ~1 m/s before the change, got {before}"
    dt.eval("window.hoppy.setSpeed(0.5)")
    wait_for(dt, "window.hoppy.status.cmd_speed_sent !== undefined && "
                 "Math.abs(window.hoppy.status.cmd_speed_sent - 0.5) < 1e-9", 10,
             "the viewer publishing /cmd_speed")
    t_change = dt.eval("window.hoppy.lastT")
    wait_for(dt, f"window.hoppy.lastT > {t_change} + 8", 30, "8 s after the change")
    after = dt.eval("window.hoppy.speed")
    assert after < before - 0.25, f"speed went from {before:.2f} to {after:.2f} m/s"
    assert abs(after - 0.5) < 0.2, f"tracking 0.5 m/s, got {after:.2f}"
