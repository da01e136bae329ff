"""Independent check of the HOPPY description with Pinocchio (PyPI `pin`).

Pinocchio loads OUR URDF (hoppy_description/urdf/hoppy.urdf) and, at the 20 states of the
original simulator's reference file, its mass matrix (CRBA), Coriolis matrix, nonLinearEffects,
generalized gravity, toe frame position / Jacobian / classical acceleration (dJ dq), centre of
mass and energies are compared
  1. with the reference file (the original MATLAB model): validates the URDF with an
     independent rigid-body library, and
  2. with what our Rust model prints (example `dump_model --json`): validates our Rust code
     against Pinocchio.
Gravity is read from our parameters file (hoppy_description/config/hoppy.yaml).
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin  # PyPI `pin`, installed by scripts/setup: a missing peer is a failure
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DESC = ROOT / "hoppy_description"
URDF = DESC / "urdf" / "hoppy.urdf"
PARAMS = DESC / "config" / "hoppy.yaml"
REFERENCE = DESC / "tests" / "data" / "original_model_states.json"
JOINTS = ["boom_yaw_joint", "boom_pitch_joint", "hip_joint", "knee_joint"]
TOL_REF = 1e-9  # against the original model (the tolerance)
TOL_OURS = 1e-10  # Rust vs Pinocchio: both evaluate the same URDF


def dump_model_binary() -> Path:
    bin_dir = Path(os.environ.get("HOPPY_BIN_DIR", ROOT / "target" / "release"))
    for candidate in (bin_dir / "examples" / "dump_model", bin_dir / "dump_model"):
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    pytest.skip(
        f"dump_model is not built in {bin_dir} "
        "(run `cargo build --release -p hoppy_description --examples`)"
    )


@pytest.fixture(scope="module")
def model():
    m = pin.buildModelFromUrdf(str(URDF))
    g = yaml.safe_load(PARAMS.read_text())["environment"]["gravity"]
    m.gravity.linear = np.array([0.0, 0.0, -g])
    return m


@pytest.fixture(scope="module")
def reference():
    return json.loads(REFERENCE.read_text())["states"]


def contact_rows(pf):
    """Held directions (y, z) of the stance contact frame at touchdown point pf (spec sec. 4)."""
    x = np.array([pf[0], pf[1], 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    return np.vstack([np.cross(z, x), z])


def pinocchio_terms(m, q, dq, pf):
    d = m.createData()
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    mass = pin.crba(m, d, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    coriolis = pin.computeCoriolisMatrix(m, d, q, dq).copy()
    nle = pin.nonLinearEffects(m, d, q, dq).copy()
    grav = pin.computeGeneralizedGravity(m, d, q).copy()
    toe = m.getFrameId("toe_link")
    hip = m.getJointId("hip_joint")
    pin.forwardKinematics(m, d, q, dq, np.zeros(m.nv))
    pin.updateFramePlacements(m, d)
    p_toe = d.oMf[toe].translation.copy()
    p_hip = d.oMi[hip].translation.copy()
    jac = pin.computeFrameJacobian(m, d, q, toe, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
    pin.forwardKinematics(m, d, q, dq, np.zeros(m.nv))
    jdq = pin.getFrameClassicalAcceleration(m, d, toe, pin.LOCAL_WORLD_ALIGNED).linear.copy()
    rows = contact_rows(pf)
    return {
        "M": mass,
        "C": coriolis,
        "Cdq": coriolis @ dq,
        "G": grav,
        "bias": nle,
        "p_toe": p_toe,
        "J_toe": jac,
        "dJ_toe_dq": jdq,
        "p_hip": p_hip,
        "Jhc": rows @ jac,
        "dJhc_dq": rows @ jdq,
        "CoM": pin.centerOfMass(m, d, q).copy(),
        "kinetic_energy": pin.computeKineticEnergy(m, d, q, dq),
        "potential_energy": pin.computePotentialEnergy(m, d, q),
    }


def test_pinocchio_reads_our_chain(model):
    assert [model.names[i] for i in range(1, model.njoints)] == JOINTS
    assert model.nq == model.nv == 4
    total = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert abs(total - 3.438) < 1e-12  # HOPPY_MODEL.md section 1
    assert model.existFrame("toe_link")


def test_urdf_in_pinocchio_matches_the_original_model(model, reference):
    keys = ["M", "C", "Cdq", "G", "p_toe", "J_toe", "p_hip", "Jhc", "dJhc_dq", "CoM"]
    for i, s in enumerate(reference):
        ours = pinocchio_terms(model, s["q"], s["dq"], s["pf"])
        for key in keys:
            err = np.abs(ours[key] - np.array(s[key])).max()
            assert err <= TOL_REF, f"state {i} {key}: Pinocchio vs original {err:.3e}"
        bias = np.array(s["Cdq"]) + np.array(s["G"])
        assert np.abs(ours["bias"] - bias).max() <= TOL_REF, f"state {i} nonLinearEffects"


def test_our_rust_model_matches_pinocchio(model, reference):
    exe = dump_model_binary()
    out = subprocess.run(
        [str(exe), "--json", str(REFERENCE)], capture_output=True, text=True, timeout=60, check=True
    )
    dumped = json.loads(out.stdout)
    assert dumped["joint_names"] == JOINTS
    assert len(dumped["states"]) == len(reference)
    keys = [
        "M", "C", "Cdq", "G", "bias", "p_toe", "J_toe", "dJ_toe_dq", "p_hip", "Jhc", "dJhc_dq",
        "CoM", "kinetic_energy", "potential_energy",
    ]
    worst = {}
    for i, s in enumerate(dumped["states"]):
        pin_terms = pinocchio_terms(model, s["q"], s["dq"], s["pf"])
        for key in keys:
            err = float(np.abs(np.array(s[key]) - pin_terms[key]).max())
            worst[key] = max(worst.get(key, 0.0), err)
            assert err <= TOL_OURS, f"state {i} {key}: Rust vs Pinocchio {err:.3e}"
        # The energy is 1/2 dq^T M dq in both.
        dq = np.array(s["dq"])
        assert abs(s["kinetic_energy"] - 0.5 * dq @ pin_terms["M"] @ dq) < TOL_OURS
    print("worst Rust-vs-Pinocchio error per term:", worst)
