#!/usr/bin/env python3
"""Compare `hoppy launch --dry-run` with ROS 2 Jazzy's own launch implementation.

ROS 2 launch is not on PyPI, so this is a manual check, not a CI test. It imports the
`launch`, `launch_xml` and `launch_ros` Python packages from source checkouts of the jazzy
branches of github.com/ros2/launch and github.com/ros2/launch_ros (ROS-only modules such as
rclpy are stubbed: parsing and substitution do not need them), evaluates a launch file with
them, records the command line of every process instead of starting it, and compares with our
plan: labels, argv, and the parsed contents of the generated parameter files.

    python3 -m venv /tmp/rl && /tmp/rl/bin/pip install lark pyyaml osrf-pycommon packaging importlib_metadata
    /tmp/rl/bin/python hoppy_launch/tools/ros_crosscheck.py --ros-src SRC --hoppy target/release/hoppy \\
        --prefix INSTALL_OR_FAKE_PREFIX [--share pkg=DIR ...] FILE [name:=value ...] [:: FILE [name:=value ...] ...]

SRC holds launch/ (the ros2/launch repository) and launch_ros/ (ros2/launch_ros). Every
package the files use must be findable: `--prefix` directories (colcon install prefixes or a
fake prefix with share/<pkg>/package.xml and lib/<pkg>/<exe>) and `--share pkg=DIR`.
Exit status 0 when all files give identical results.
"""

import argparse
import json
import os
import subprocess
import sys
import types
from unittest import mock

import yaml


def setup_ros(src, prefixes, shares):
    # The Python packages inside the two repositories.
    for sub in ("launch/launch", "launch/launch_xml", "launch_ros/launch_ros"):
        sys.path.insert(0, os.path.join(src, sub))
    shares = dict(shares, launch=os.path.join(src, "launch", "launch", "share", "launch"))

    class PackageNotFoundError(KeyError):
        pass

    def share(pkg):
        if pkg in shares:
            return shares[pkg]
        for p in prefixes:
            if os.path.isfile(os.path.join(p, "share", pkg, "package.xml")):
                return os.path.join(p, "share", pkg)
        raise PackageNotFoundError(pkg)

    def prefix(pkg):
        for p in prefixes:
            if os.path.isfile(os.path.join(p, "share", pkg, "package.xml")):
                return p
        raise PackageNotFoundError(pkg)

    pk = types.ModuleType("ament_index_python.packages")
    pk.get_package_share_directory, pk.get_package_prefix = share, prefix
    pk.PackageNotFoundError = PackageNotFoundError
    aip = types.ModuleType("ament_index_python")
    aip.packages = pk
    sys.modules.update({"ament_index_python": aip, "ament_index_python.packages": pk})
    for m in ["rclpy", "rclpy.validate_namespace", "rclpy.validate_node_name", "rclpy.logging",
              "rclpy.parameter", "rclpy.executors", "rclpy.node", "rclpy.qos", "rclpy.task",
              "lifecycle_msgs", "lifecycle_msgs.msg", "lifecycle_msgs.srv", "composition_interfaces",
              "composition_interfaces.srv", "rcl_interfaces", "rcl_interfaces.msg", "rcl_interfaces.srv"]:
        sys.modules[m] = mock.MagicMock()
    import launch  # noqa: F401
    import launch_ros.actions  # noqa: F401  (registers <node>, <push-ros-namespace>, ...)
    import launch_ros.substitutions  # noqa: F401  ($(find-pkg-share), $(exec-in-pkg))
    import launch_xml
    from launch.actions import ExecuteLocal
    from launch.frontend import Parser

    Parser.frontend_parsers = {"xml": launch_xml.Parser}
    Parser.extensions_loaded = True
    started = []

    def record_instead_of_start(self, context):
        self.process_description.prepare(context, self)
        started.append((self.process_description.final_name, list(self.process_description.final_cmd)))

    ExecuteLocal.execute = record_instead_of_start
    return started


def ros_plan(started, file, args):
    import launch
    import launch.descriptions.executable as executable
    import launch_xml
    from launch.utilities import visit_all_entities_and_collect_futures

    started.clear()
    executable._executable_process_counter = 0
    entity, parser = launch_xml.Parser.load(file)
    description = parser.parse_description(entity)
    context = launch.LaunchContext()
    context.extend_locals({"current_launch_file_path": file,
                           "current_launch_file_directory": os.path.dirname(file)})
    for a in args:
        k, v = a.split(":=", 1)
        context.launch_configurations[k] = v
    visit_all_entities_and_collect_futures(description, context)
    return list(started)


def normalize(argv, generated):
    out = [os.path.basename(argv[0])]
    for a in argv[1:]:
        if a in generated:
            out.append(("file", generated[a]))
        elif os.path.basename(a).startswith("launch_params_") and os.path.isfile(a):
            with open(a) as f:
                out.append(("file", yaml.safe_load(f)))
        else:
            out.append(a)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ros-src", required=True)
    ap.add_argument("--hoppy", required=True)
    ap.add_argument("--prefix", action="append", default=[])
    ap.add_argument("--share", action="append", default=[], help="pkg=DIR")
    ap.add_argument("runs", nargs=argparse.REMAINDER, help="FILE [name:=value ...], runs separated by ::")
    opts = ap.parse_args()
    runs, cur = [], []
    for w in opts.runs + ["::"]:
        if w == "::":
            if cur:
                runs.append(cur)
            cur = []
        else:
            cur.append(w)
    shares = dict(s.split("=", 1) for s in opts.share)
    started = setup_ros(opts.ros_src, opts.prefix, shares)
    env = dict(os.environ, AMENT_PREFIX_PATH=os.pathsep.join(opts.prefix),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("HOPPY_BIN_DIR", None)
    ok = True
    for file, *args in runs:
        file = os.path.abspath(file)
        theirs = [(label, normalize(cmd, {})) for label, cmd in ros_plan(started, file, args)]
        out = subprocess.run([opts.hoppy, "launch", file, *args, "--dry-run", "--format", "json",
                              "--bin-dir", "/nonexistent"], env=env, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"ERROR {file}: {out.stderr}")
            ok = False
            continue
        plan = json.loads(out.stdout)
        generated = {f["path"]: yaml.safe_load(f["contents"]) for f in plan["files"]}
        ours = [(p["label"], normalize(p["argv"], generated)) for p in plan["processes"]]
        same = ours == theirs
        ok &= same
        print(("SAME " if same else "DIFF ") + " ".join([file, *args]))
        if not same:
            print("  ros2 launch:", json.dumps(theirs))
            print("  hoppy      :", json.dumps(ours))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
