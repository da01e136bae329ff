"""ROS packaging and launch files, checked without a ROS installation.

- Every package.xml parses and validates with catkin_pkg (format 3) and agrees with its crate.
- The launch files (launch/*.launch.xml) evaluate with our launcher (`hoppy launch --dry-run`)
  for the sim and hardware variants, and reference only packages, executables, `hoppy`
  subcommands and node parameters that exist.
- `hoppy launch` at the process boundary, with stand-in nodes (no DDS): the exact argv,
  Ctrl-C forwarded once to each process, a dying process stops the launch with a failing
  exit code. With the real nodes (inside scripts/netns): `hoppy launch sim hops:=3` hops and
  ends by itself.
- `colcon build` (colcon-core + colcon-ros-cargo + cargo-ament-build from PyPI) of
  hoppy_description and one node in a scratch copy of the repository, and the install layout
  it produces; the installed launch files run with our launcher from the install tree.

Environment: HOPPY_BIN_DIR (our binaries, default target/release); HOPPY_COLCON_TARGET_DIR
(the cargo target directory colcon's builds share, default hoppy_colcon/target under
$CARGO_TARGET_DIR or target/: its own, so that the build from the scratch copy neither
replaces the binaries the other tests run nor depends on what they left there);
HOPPY_COLCON_PACKAGES=all to build every ament_cargo package instead of hoppy_description +
hoppy_controller_node.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
import tomllib
from pathlib import Path

import pytest

from hoppy_bins import BIN_DIR, ROOT, binary

LAUNCH_DIR = ROOT / "launch"
SKIP_DIRS = {"target", ".venv", ".git", "build", "install", "log", "__pycache__"}
VENV_BIN = Path(sys.executable).parent


def package_xmls():
    out = []
    for p in sorted(ROOT.glob("*/package.xml")):
        if p.parent.name not in SKIP_DIRS:
            out.append(p)
    return out


def workspace_version():
    return tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]


def cargo_manifest(pkg_dir: Path):
    path = pkg_dir / "Cargo.toml"
    return tomllib.loads(path.read_text()) if path.is_file() else None


def ros_packages():
    """name -> directory of every package.xml in the repository."""
    import xml.etree.ElementTree as ET

    return {ET.parse(p).getroot().findtext("name").strip(): p.parent for p in package_xmls()}


# --------------------------------------------------------------------------------------------
# package.xml


@pytest.mark.parametrize("path", package_xmls(), ids=lambda p: p.parent.name)
def test_package_xml_is_valid_format_3(path):
    catkin = pytest.importorskip(
        "catkin_pkg.package", reason="catkin_pkg missing: pip install colcon-ros (it brings catkin_pkg)"
    )
    warnings = []
    pkg = catkin.parse_package(str(path), warnings=warnings)
    pkg.validate()
    assert warnings == [], warnings
    assert pkg.package_format == 3
    assert pkg.licenses, "a license is required"
    assert pkg.maintainers, "a maintainer is required"
    build_type = pkg.get_build_type()
    manifest = cargo_manifest(path.parent)
    if pkg.name == "hoppy_msgs":
        assert build_type == "ament_cmake"
        assert "rosidl_interface_packages" in [g.name for g in pkg.member_of_groups]
    else:
        assert build_type == "ament_cargo", "Rust crates are built by colcon-ros-cargo"
        assert manifest is not None, f"{path.parent} has no Cargo.toml"
        assert manifest["package"]["name"] == pkg.name, "crate and ROS package share the name"
        assert pkg.version == workspace_version()
    # Dependencies on our own packages name packages that exist.
    ours = ros_packages()
    for dep in pkg.build_depends + pkg.exec_depends + pkg.build_export_depends:
        if dep.name.startswith("hoppy"):
            assert dep.name in ours, f"{pkg.name} depends on unknown package {dep.name}"


def test_every_node_crate_is_a_ros_package():
    ours = ros_packages()
    for name in ["hoppy_description", "hoppy_sim_node", "hoppy_controller_node", "hoppy_driver_node", "hoppy_cli", "hoppy_msgs"]:
        assert name in ours, f"{name} has no package.xml"
    meta = cargo_manifest(ours["hoppy_description"])["package"]["metadata"]["ros"]
    entries = meta["install_to_share"]
    for entry in entries:
        assert (ours["hoppy_description"] / entry).exists(), entry
    assert {Path(e).name for e in entries} >= {"urdf", "config", "launch"}


# --------------------------------------------------------------------------------------------
# Launch files through our launcher


def hoppy():
    exe = binary("hoppy")
    probe = subprocess.run([exe, "launch", "--help"], capture_output=True, text=True)
    assert probe.returncode == 0, (
        "`hoppy launch` is missing: wire hoppy_cli/src/launch.rs into main.rs\n" + probe.stderr
    )
    return exe


def dry_run(target, *args, env=None, bin_dir=None):
    cmd = [hoppy(), "launch", str(target), *args, "--dry-run", "--format", "json"]
    if bin_dir is not None:
        cmd += ["--bin-dir", str(bin_dir)]
    run_env = dict(os.environ if env is None else env)
    out = subprocess.run(cmd, capture_output=True, text=True, env=run_env)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def crate_bins(pkg_dir: Path):
    manifest = cargo_manifest(pkg_dir)
    bins = {b["name"] for b in manifest.get("bin", [])}
    if (pkg_dir / "src" / "main.rs").is_file():
        bins.add(manifest["package"]["name"])
    return bins


def crate_source(pkg_dir: Path):
    return "\n".join(p.read_text() for p in sorted((pkg_dir / "src").rglob("*.rs")))


VARIANTS = [
    ("sim", []),
    ("sim", ["record:=true", "bag:=/tmp/hoppy_test_bag", "mode:=physical", "stepping:=realtime", "hops:=3"]),
    ("sim", ["record:=true"]),
    ("hardware", ["port:=/dev/ttyUSB7"]),
    ("hardware", ["fake_mcu:=true", "port:=/tmp/hoppy_fake_mcu", "record:=true"]),
    ("hoppy", ["source:=hardware", "speed:=0.8"]),
]


@pytest.mark.parametrize("target,args", VARIANTS, ids=lambda v: v if isinstance(v, str) else " ".join(v) or "defaults")
def test_launch_file_references_exist(target, args):
    plan = dry_run(target, *args)
    ours = ros_packages()
    procs = plan["processes"]
    assert procs, "the launch starts nothing"
    kinds = []
    for p in procs:
        assert p["on_exit_shutdown"], f"{p['label']}: every process should stop the launch when it exits"
        assert p["output"] == "screen"
        node = p["node"]
        if node is None:
            # `hoppy <subcommand>` through $(exec-in-pkg hoppy hoppy_cli).
            assert Path(p["argv"][0]).name == "hoppy", p["argv"]
            sub = p["argv"][1]
            help_ = subprocess.run([binary("hoppy"), sub, "--help"], capture_output=True, text=True)
            assert help_.returncode == 0, f"`hoppy {sub}` does not exist: {help_.stderr}"
            kinds.append(sub)
            continue
        pkg, exe = node["package"], node["executable"]
        assert pkg in ours, f"unknown package {pkg}"
        assert exe in crate_bins(ours[pkg]), f"{pkg} has no executable {exe}"
        assert Path(p["argv"][0]).name == exe
        kinds.append(pkg)
        # Every generated parameter file is a ROS 2 parameter file for this node.
        for f in plan["files"]:
            if f["path"] in p["argv"]:
                assert re.match(r"^(/\*\*|/[\w/]+):\n  ros__parameters:\n", f["contents"]), f["contents"]
    source = "hoppy_driver_node" if target == "hardware" or "source:=hardware" in args else "hoppy_sim_node"
    assert source in kinds and "hoppy_controller_node" in kinds, kinds
    assert ("record" in kinds) == ("record:=true" in args)
    assert ("fake-mcu" in kinds) == ("fake_mcu:=true" in args)
    other = "hoppy_sim_node" if source == "hoppy_driver_node" else "hoppy_driver_node"
    assert other not in kinds, "the swap starts exactly one source"


@pytest.mark.parametrize("target,args", [v for v in VARIANTS if "record:=true" in v[1]],
                         ids=lambda v: v if isinstance(v, str) else " ".join(v))
def test_launch_recorder_and_source_share_the_recording_tap(target, args):
    """The recorder listens on a tap socket and the source's (simulator's or driver's)
    tap_socket parameter names the same socket."""
    plan = dry_run(target, *args)
    rec = [p for p in plan["processes"] if p["node"] is None and p["argv"][1] == "record"]
    assert len(rec) == 1
    taps = [a for a in rec[0]["argv"] if a.startswith("--tap=")]
    assert len(taps) == 1, rec[0]["argv"]
    tap = taps[0][len("--tap="):]
    assert tap.endswith(".sock"), tap
    source = "hoppy_driver_node" if target == "hardware" else "hoppy_sim_node"
    node = [p for p in plan["processes"] if p["node"] and p["node"]["package"] == source]
    assert len(node) == 1
    files = [f["contents"] for f in plan["files"] if f["path"] in node[0]["argv"]]
    assert any(f"tap_socket: '{tap}'" in c for c in files), files


@pytest.mark.parametrize("pkg", ["hoppy_sim_node", "hoppy_controller_node", "hoppy_driver_node"])
def test_launch_parameters_are_declared_by_the_nodes(pkg):
    names = set()
    for target, args in VARIANTS:
        for p in dry_run(target, *args)["processes"]:
            if p["node"] and p["node"]["package"] == pkg:
                names.update(p["node"]["parameters"])
    assert names, f"no launch variant starts {pkg}"
    src = crate_source(ros_packages()[pkg])
    if "hoppy_ros" not in src:
        pytest.skip(f"{pkg} is not a ROS node yet (its sources do not use hoppy_ros)")
    for name in sorted(names - {"use_sim_time"}):  # use_sim_time: declared by hoppy_ros
        assert f'"{name}"' in src, f"{pkg} does not declare the parameter `{name}` the launch sets"


def test_param_values_typed_for_the_nodes():
    plan = dry_run("sim", "speed:=1", "hops:=5")
    files = {f["path"]: f["contents"] for f in plan["files"]}
    ctl = next(p for p in plan["processes"] if p["node"] and p["node"]["package"] == "hoppy_controller_node")
    contents = "".join(files[a] for a in ctl["argv"] if a in files)
    # type="float": an integer on the command line still reaches the node as a double.
    assert "    speed: 1.0\n" in contents
    assert "    use_sim_time: true\n" in contents
    sim = next(p for p in plan["processes"] if p["node"] and p["node"]["package"] == "hoppy_sim_node")
    contents = "".join(files[a] for a in sim["argv"] if a in files)
    assert "    hops: 5\n" in contents and "    mode: 'reference'\n" in contents


def _spin_waits(plan):
    """spin_wait as each node gets it (from its parameter files), by package."""
    files = {f["path"]: f["contents"] for f in plan["files"]}
    out = {}
    for p in plan["processes"]:
        if p["node"]:
            contents = "".join(files[a] for a in p["argv"] if a in files)
            m = re.findall(r"^    spin_wait: (.*)$", contents, re.M)
            out[p["node"]["package"]] = m[-1] if m else None
    return out


@pytest.mark.parametrize(
    "target,args,expected",
    [
        ("sim", [], "0.0003"),
        ("sim", ["stepping:=realtime"], "0.0"),
        ("sim", ["spin_wait:=0.001"], "0.001"),
        ("sim", ["stepping:=realtime", "spin_wait:=0"], "0.0"),
        ("hardware", [], "0.0"),
    ],
)
def test_spin_wait_auto_polls_only_for_a_lockstep_simulation(target, args, expected):
    got = _spin_waits(dry_run(target, *args))
    source = "hoppy_driver_node" if target == "hardware" else "hoppy_sim_node"
    want = {"hoppy_controller_node": expected}
    if source == "hoppy_sim_node":
        want[source] = expected
    else:
        want[source] = None  # the driver has no spin_wait
    assert got == want, got


def test_bad_arguments_are_rejected_with_the_name():
    exe = hoppy()
    out = subprocess.run([exe, "launch", "sim", "mode:=fast", "--dry-run"], capture_output=True, text=True)
    assert out.returncode != 0
    assert "mode" in out.stderr and "reference, physical" in out.stderr, out.stderr
    out = subprocess.run([exe, "launch", "sim", "--show-args"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    for name in ["source", "speed", "hops", "record", "bag", "params_file", "use_sim_time", "mode", "port"]:
        assert f"'{name}':" in out.stdout, name


# --------------------------------------------------------------------------------------------
# hoppy launch at the process boundary, with stand-in nodes

FAKE_NODE = textwrap.dedent(
    """\
    #!/bin/sh
    # Stand-in for a HOPPY node: prints its argv, stops on SIGINT, or exits with $FAKE_EXIT.
    for a in "$@"; do echo "arg: $a"; done
    trap 'echo "got INT"; exit 0' INT
    echo ready
    if [ "$(basename "$0")" = "${FAKE_DIE:-}" ]; then sleep 0.5; echo dying; exit 3; fi
    while :; do sleep 0.05; done
    """
)


@pytest.fixture
def fake_bins(tmp_path):
    d = tmp_path / "bin"
    d.mkdir()
    for name in ["hoppy_sim_node", "hoppy_controller_node", "hoppy_driver_node"]:
        f = d / name
        f.write_text(FAKE_NODE)
        f.chmod(0o755)
    return d


class Launch:
    def __init__(self, args, env):
        self.proc = subprocess.Popen(
            [hoppy(), "launch", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        self.lines = []
        self.cond = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            with self.cond:
                self.lines.append(line.rstrip("\n"))
                self.cond.notify_all()

    def wait_for(self, text, timeout=20):
        with self.cond:
            ok = self.cond.wait_for(lambda: text in self.lines, timeout)
        assert ok, f"no `{text}` in {timeout} s:\n" + "\n".join(self.lines)

    def finish(self, timeout=30):
        rc = self.proc.wait(timeout)
        self.reader.join(10)  # until EOF: every line the launcher wrote
        with self.cond:
            return rc, list(self.lines)


def env_with(fake_bins, **extra):
    env = dict(os.environ)
    env["HOPPY_BIN_DIR"] = str(fake_bins)
    env.update(extra)
    return env


def test_launch_passes_the_planned_argv_and_forwards_ctrl_c(fake_bins):
    plan = dry_run("sim", "speed:=1.3", bin_dir=fake_bins)
    expected = {p["label"]: p["argv"][1:] for p in plan["processes"]}
    assert set(expected) == {"hoppy_sim_node-1", "hoppy_controller_node-2"}
    launch = Launch(["sim", "speed:=1.3"], env_with(fake_bins))
    for label in expected:
        launch.wait_for(f"[{label}] ready")
    launch.proc.send_signal(signal.SIGINT)
    rc, lines = launch.finish()
    assert rc == 0, "\n".join(lines)
    for label, argv in expected.items():
        got = [l.split("arg: ", 1)[1] for l in lines if l.startswith(f"[{label}] arg: ")]
        # Parameter file paths differ per run (they contain the launcher's pid).
        norm = lambda a: re.sub(r"hoppy-launch-\d+", "hoppy-launch-PID", a)
        assert [norm(a) for a in got] == [norm(a) for a in argv], label
        assert lines.count(f"[{label}] got INT") == 1, "\n".join(lines)


def test_a_dying_node_stops_the_launch(fake_bins):
    launch = Launch(["sim"], env_with(fake_bins, FAKE_DIE="hoppy_controller_node"))
    rc, lines = launch.finish()
    text = "\n".join(lines)
    assert rc != 0, text
    assert "[hoppy_controller_node-2] dying" in lines
    assert "hoppy_controller_node-2 exited (exit code 3)" in text
    assert lines.count("[hoppy_sim_node-1] got INT") == 1, text


# --------------------------------------------------------------------------------------------
# With the real nodes over DDS (only inside scripts/netns)


def is_stub(pkg):
    return "not implemented yet" in crate_source(ros_packages()[pkg])


def test_sim_launch_hops_and_ends_by_itself():
    if os.environ.get("HOPPY_IN_NETNS") != "1":
        pytest.skip("speaks DDS: run inside scripts/netns (scripts/test does)")
    for pkg in ["hoppy_sim_node", "hoppy_controller_node"]:
        binary(pkg)
        if is_stub(pkg):
            pytest.skip(f"{pkg} is still a stub")
    env = dict(os.environ, HOPPY_BIN_DIR=str(BIN_DIR))
    launch = Launch(["sim", "hops:=3"], env)
    try:
        rc, lines = launch.finish(timeout=120)
    finally:
        if launch.proc.poll() is None:
            launch.proc.send_signal(signal.SIGINT)
            launch.proc.wait(30)
    text = "\n".join(lines)
    assert rc == 0, text
    assert "[INFO] [hoppy_sim_node-1]: process has finished cleanly" in text, text
    assert any(l.startswith("[hoppy_controller_node-2] ") or "hoppy_controller_node-2]: process" in l for l in lines)


# --------------------------------------------------------------------------------------------
# colcon build in a scratch copy


def colcon_tools():
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}"
    colcon = shutil.which("colcon", path=env["PATH"])
    if colcon is None:
        pytest.skip(
            "colcon not installed: pip install colcon-core colcon-cargo colcon-ros-cargo "
            "colcon-package-selection colcon-package-information"
        )
    probe = subprocess.run(["cargo", "ament-build", "--help"], env=env, capture_output=True)
    if probe.returncode != 0:
        pytest.skip("`cargo ament-build` not available: pip install cargo-ament-build (colcon-ros-cargo brings it)")
    return colcon, env


def copy_repository(dest: Path):
    """The working tree (tracked and new files, ignored ones excluded), mtimes kept."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout.split(b"\0")
    for rel in filter(None, files):
        src = ROOT / rel.decode()
        if not src.is_file():
            continue
        dst = dest / rel.decode()
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst, follow_symlinks=False)


@pytest.fixture(scope="module")
def colcon_install():
    colcon, env = colcon_tools()
    target_root = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    scratch = target_root / "hoppy_colcon"
    cargo_target = Path(os.environ.get("HOPPY_COLCON_TARGET_DIR", scratch / "target"))
    ws = scratch / "ws"
    shutil.rmtree(ws, ignore_errors=True)
    ws.mkdir(parents=True)
    # A colcon run from the repository root must not find this copy's packages.
    (scratch / "COLCON_IGNORE").touch()
    copy_repository(ws)
    if os.environ.get("HOPPY_COLCON_PACKAGES") == "all":
        selected = [n for n in ros_packages() if n != "hoppy_msgs"]
    else:
        selected = ["hoppy_description", "hoppy_controller_node"]
    # colcon gives each package `--target-dir build/<pkg>`: point them all at one cargo target
    # directory, so dependencies are compiled once.
    (ws / "build").mkdir()
    (ws / "build" / "COLCON_IGNORE").touch()  # do not crawl into the cargo target directory
    cargo_target.mkdir(parents=True, exist_ok=True)
    for name in selected:
        (ws / "build" / name).symlink_to(cargo_target, target_is_directory=True)
    env.pop("AMENT_PREFIX_PATH", None)
    env["CARGO_NET_OFFLINE"] = "true"  # everything is in Cargo.lock and the local registry
    # console_direct (colcon-core's one output handler) passes cargo's own output through, so a
    # failing build shows cargo's error below instead of only colcon's "Failed <<< pkg".
    cmd = [colcon, "build", "--packages-ignore", "hoppy_msgs", "--packages-select", *selected,
           "--event-handlers", "console_direct+", "--cargo-args", "--release"]
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True)
    took = time.monotonic() - t0
    print(f"\ncolcon build of {', '.join(selected)}: {took:.1f} s (cargo target {cargo_target})")
    if out.returncode != 0:
        free = shutil.disk_usage(cargo_target).free / 2**30
        pytest.fail(f"colcon build failed ({free:.1f} GiB free where cargo builds):\n"
                    + out.stdout[-6000:] + "\n--- stderr:\n" + out.stderr[-6000:])
    return ws / "install", selected


def test_colcon_install_layout(colcon_install):
    install, selected = colcon_install
    desc = install / "hoppy_description" / "share" / "hoppy_description"
    for rel in ["package.xml", "urdf/hoppy.urdf", "config/hoppy.yaml",
                "launch/sim.launch.xml", "launch/hardware.launch.xml", "launch/hoppy.launch.xml"]:
        assert (desc / rel).is_file(), rel
    assert (desc / "launch/sim.launch.xml").read_text() == (LAUNCH_DIR / "sim.launch.xml").read_text()
    for name in selected:
        prefix = install / name
        assert (prefix / "share" / name / "package.xml").is_file(), name
        assert (prefix / "share/ament_index/resource_index/packages" / name).is_file(), name
        manifest = cargo_manifest(ros_packages()[name])
        for exe in crate_bins(ros_packages()[name]):
            path = prefix / "lib" / name / exe
            assert path.is_file() and os.access(path, os.X_OK), f"{path} missing"
        assert manifest["package"]["name"] == name
    assert (install / "setup.sh").is_file()


def test_installed_launch_files_run_from_the_install_tree(colcon_install, tmp_path):
    install, selected = colcon_install
    env = {k: v for k, v in os.environ.items() if k not in ("HOPPY_SOURCE_DIR", "HOPPY_BIN_DIR")}
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(str(install / n) for n in selected)
    launch = install / "hoppy_description/share/hoppy_description/launch/sim.launch.xml"
    # No binary directory: executables come from the install prefixes only.
    plan = dry_run(launch, env=env, bin_dir=tmp_path / "none")
    ctl = next(p for p in plan["processes"] if p["node"] and p["node"]["package"] == "hoppy_controller_node")
    assert ctl["argv"][0] == str(install / "hoppy_controller_node/lib/hoppy_controller_node/hoppy_controller_node")
    assert ctl["program_exists"]
    # The include went through find-pkg-share into the install tree, not the source tree.
    assert ctl["source"].startswith(str(install)), ctl["source"]
