"""scripts/netns: every DDS process runs in a private network namespace with only loopback up.

A fresh machine may lack iproute2's `ip` (a minimal Debian image has Rust and Python, not
iproute2), and `./hoppy run` goes through scripts/netns before any setup script runs, so the
script brings `lo` up with Python's ioctl there. Both ways are checked from the inside: `lo`
is up (IFF_UP in its flags), a datagram reaches 127.0.0.1, and no other interface exists.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NETNS = ROOT / "scripts" / "netns"

# Run inside the namespace: print lo's flags, the interfaces, and whether a UDP datagram to
# 127.0.0.1 came back. (Not from /sys/class/net: sysfs shows the namespace it was mounted in.)
PROBE = """
import fcntl, socket, struct
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
ifr = fcntl.ioctl(s, 0x8913, struct.pack("16sH14x", b"lo", 0))  # SIOCGIFFLAGS
flags = struct.unpack("16sH14x", ifr)[1]
interfaces = ",".join(sorted(name for _, name in socket.if_nameindex()))
s.settimeout(2)
s.bind(("127.0.0.1", 0))
s.sendto(b"hop", s.getsockname())
print(flags, interfaces, s.recv(8).decode())
"""


def run_netns(path_dir):
    env = {k: v for k, v in os.environ.items() if k != "HOPPY_IN_NETNS"}
    env["PATH"] = str(path_dir)
    return subprocess.run(
        [str(NETNS), sys.executable, "-c", PROBE],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def tools_dir(tmp_path, names):
    """A PATH directory with only these commands (links to the real ones)."""
    d = tmp_path / "bin"
    d.mkdir()
    for name in names:
        real = shutil.which(name)
        assert real, f"{name} not found on this machine"
        (d / name).symlink_to(os.path.realpath(real))
    # The script's fallback calls `python3`: the interpreter running this test.
    (d / "python3").symlink_to(os.path.realpath(sys.executable))
    return d


def check_loopback_only(result):
    assert result.returncode == 0, f"scripts/netns failed: {result.stderr}"
    flags, interfaces, echo = result.stdout.split()
    assert int(flags) & 0x1, f"lo is not up: flags {int(flags):#x}"
    assert interfaces == "lo", f"the namespace has interfaces {interfaces}"
    assert echo == "hop"


def test_without_ip_lo_comes_up_through_python(tmp_path):
    d = tools_dir(tmp_path, ["bash", "unshare", "id", "true"])
    assert not (d / "ip").exists()
    check_loopback_only(run_netns(d))


@pytest.mark.skipif(shutil.which("ip") is None, reason="iproute2 not installed")
def test_with_ip_lo_comes_up_the_same(tmp_path):
    d = tools_dir(tmp_path, ["bash", "unshare", "id", "true", "ip"])
    check_loopback_only(run_netns(d))


def test_neither_ip_nor_python_is_a_clear_failure(tmp_path):
    d = tools_dir(tmp_path, ["bash", "unshare", "id", "true"])
    (d / "python3").unlink()
    r = run_netns(d)
    assert r.returncode != 0
    assert "python3" in r.stderr
