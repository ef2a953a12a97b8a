"""The Pinocchio side of `cargo xtask models` (xtask/src/models.rs).

Reads a job file (JSON) naming URDF files, a tip link, the values of locked joints and
joint states; for each robot it builds the model with Pinocchio's own URDF parser (fixed
base), locks every joint off the root-to-tip chain with `buildReducedModel` at its value
(the given one, 0 for others, and a mimic joint at multiplier * leader + offset, read here
from the URDF independently of fmc), and prints, per state, the tip frame's pose, its
Jacobian (LOCAL_WORLD_ALIGNED: the tip origin's velocity and the angular velocity in the
base frame, linear rows first, as fmc) and the RNEA torques and the CRBA mass matrix, all
in the order of fmc's chain joints (by name).

Usage: python pinocchio_models.py JOB.json  ->  one JSON document on standard output.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin


def mimics(urdf_path):
    """Joint name -> (leader, multiplier, offset) for the URDF's mimic joints."""
    out = {}
    for joint in ET.parse(urdf_path).getroot().iter("joint"):
        m = joint.find("mimic")
        if m is not None and joint.get("type") != "fixed":
            out[joint.get("name")] = (
                m.get("joint"),
                float(m.get("multiplier", "1")),
                float(m.get("offset", "0")),
            )
    return out


def lock_value(name, given, mimic, depth=0):
    """The value a locked joint is held at."""
    if name in mimic:
        if depth > 100:
            raise ValueError(f"mimic cycle through {name}")
        leader, multiplier, offset = mimic[name]
        return multiplier * lock_value(leader, given, mimic, depth + 1) + offset
    return given.get(name, 0.0)


def set_joint(model, q, joint_id, value):
    """Writes a one-degree-of-freedom joint value into configuration q (a continuous
    joint is stored as cos, sin)."""
    joint = model.joints[joint_id]
    if joint.nq == 1:
        q[joint.idx_q] = value
    elif joint.nq == 2 and joint.nv == 1:
        q[joint.idx_q] = math.cos(value)
        q[joint.idx_q + 1] = math.sin(value)
    else:
        raise ValueError(
            f"joint {model.names[joint_id]} has nq={joint.nq}, nv={joint.nv}; only "
            "one-degree-of-freedom joints are compared"
        )


def robot(job):
    full = pin.buildModelFromUrdf(job["urdf"])
    tip = job["tip"]
    if not full.existFrame(tip):
        raise ValueError(f"{job['name']}: Pinocchio has no frame {tip}")
    tip_joint = full.frames[full.getFrameId(tip)].parentJoint
    chain = set(full.supports[tip_joint])
    mimic = mimics(job["urdf"])
    qref = pin.neutral(full)
    locked = []
    for joint_id in range(1, full.njoints):
        if joint_id in chain:
            continue
        name = full.names[joint_id]
        set_joint(full, qref, joint_id, lock_value(name, job["lock"], mimic))
        locked.append(joint_id)
    reduced = pin.buildReducedModel(full, locked, qref)
    data = reduced.createData()
    names = job["joints"]
    ids = []
    for name in names:
        if not reduced.existJointName(name):
            raise ValueError(f"{job['name']}: the reduced model has no joint {name}")
        ids.append(reduced.getJointId(name))
    if len(ids) != reduced.nv:
        raise ValueError(
            f"{job['name']}: fmc's chain has {len(ids)} joints, Pinocchio's reduced model "
            f"{reduced.nv} degrees of freedom"
        )
    vidx = [reduced.joints[i].idx_v for i in ids]
    frame = reduced.getFrameId(tip)
    states = []
    for state in job["states"]:
        q = pin.neutral(reduced)
        v = np.zeros(reduced.nv)
        a = np.zeros(reduced.nv)
        for k, joint_id in enumerate(ids):
            set_joint(reduced, q, joint_id, state["q"][k])
            v[vidx[k]] = state["qd"][k]
            a[vidx[k]] = state["qdd"][k]
        pin.computeJointJacobians(reduced, data, q)
        pin.updateFramePlacements(reduced, data)
        pose = data.oMf[frame].homogeneous
        jac = pin.getFrameJacobian(reduced, data, frame, pin.LOCAL_WORLD_ALIGNED)
        tau = pin.rnea(reduced, data, q, v, a)
        mass = pin.crba(reduced, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        states.append(
            {
                "T": [float(x) for x in pose.reshape(-1)],
                "J": [float(jac[r, c]) for r in range(6) for c in vidx],
                "tau": [float(tau[c]) for c in vidx],
                "M": [float(mass[r, c]) for r in vidx for c in vidx],
            }
        )
    return {
        "name": job["name"],
        "locked": [full.names[i] for i in locked],
        "total_mass_kg": float(sum(reduced.inertias[i].mass for i in range(1, reduced.njoints))),
        "states": states,
    }


def main():
    with open(sys.argv[1]) as f:
        job = json.load(f)
    out = {"pinocchio": pin.__version__, "robots": [robot(r) for r in job["robots"]]}
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
