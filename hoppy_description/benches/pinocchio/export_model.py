"""Writes the kinematic tree Pinocchio builds from OUR URDF as plain numbers, for bench.cpp.

The C++ benchmark builds its pinocchio::Model from this file (header-only Pinocchio: the
wheel's prebuilt URDF parser library is not linked, see ../../README.md), so both sides of the
comparison use exactly the packaged URDF and no number is typed twice.

usage: export_model.py URDF OUT.txt
"""

import sys

import numpy as np
import pinocchio as pin


def flat(a):
    return " ".join(repr(float(x)) for x in np.asarray(a).reshape(-1))


def main(urdf, out):
    m = pin.buildModelFromUrdf(urdf)
    lines = [f"gravity {flat(m.gravity.linear)}"]
    for j in range(1, m.njoints):
        shortname = m.joints[j].shortname()  # JointModelRX / RY / RZ
        axis = shortname[-1]
        if shortname not in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            raise SystemExit(f"joint {m.names[j]}: {shortname} not supported by bench.cpp")
        p = m.jointPlacements[j]
        inertia = m.inertias[j]
        lines.append(
            f"joint {m.names[j]} {axis} {m.parents[j]} {flat(p.rotation)} {flat(p.translation)} "
            f"{inertia.mass!r} {flat(inertia.lever)} {flat(inertia.inertia)}"
        )
    toe = m.frames[m.getFrameId("toe_link")]
    lines.append(f"frame toe_link {toe.parentJoint} {flat(toe.placement.rotation)} {flat(toe.placement.translation)}")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
