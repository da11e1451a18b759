"""Cross-check of our dynamics against MuJoCo on the exported MJCF.

Reads {"mjcf": PATH, "cases": [{"q", "qd", "coordinates", "mass_matrix", "gravity", "coriolis"}]}
on stdin (our numbers for the floating model at rest base), loads the MJCF in MuJoCo, sets the same
joint angles and rates, and compares the joint block of the mass matrix (minus MuJoCo's armature,
which our rigid-body M does not contain), the gravity and the Coriolis terms. Prints the largest
differences as JSON and exits 1 if any exceeds 1e-9 of the largest entry.
"""
import json
import sys

import mujoco
import numpy as np

job = json.load(sys.stdin)
m = mujoco.MjModel.from_xml_path(job["mjcf"])
d = mujoco.MjData(m)
dof = {m.joint(i).name: m.jnt_dofadr[i] for i in range(m.njnt) if m.joint(i).name != "root"}
qadr = {m.joint(i).name: m.jnt_qposadr[i] for i in range(m.njnt) if m.joint(i).name != "root"}
worst = {"mass_matrix": 0.0, "gravity": 0.0, "coriolis": 0.0, "base_mass": 0.0}
for case in job["cases"]:
    names = case["coordinates"][6:]
    p = [dof[n] for n in names]
    d.qpos[:] = 0.0
    d.qpos[2] = 1.0
    d.qpos[3] = 1.0  # free joint quaternion w: the pelvis level
    d.qvel[:] = 0.0
    for n in names:
        number = int(n[1:3])
        d.qpos[qadr[n]] = case["q"][number - 1]
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    ours = np.array(case["mass_matrix"])
    mj = full[np.ix_(p, p)] - np.diag([m.dof_armature[k] for k in p])
    scale = np.max(np.abs(ours[6:, 6:]))
    worst["mass_matrix"] = max(worst["mass_matrix"], float(np.max(np.abs(mj - ours[6:, 6:])) / scale))
    worst["base_mass"] = max(worst["base_mass"], abs(full[0, 0] - ours[0][0]) / ours[0][0])
    g = np.array([d.qfrc_bias[k] for k in p])
    gs = max(1.0, float(np.max(np.abs(g))))
    worst["gravity"] = max(worst["gravity"], float(np.max(np.abs(g - np.array(case["gravity"][6:])))) / gs)
    # With joint rates: MuJoCo's bias is Coriolis + gravity.
    for n in names:
        number = int(n[1:3])
        d.qvel[dof[n]] = case["qd"][number - 1]
    mujoco.mj_forward(m, d)
    b = np.array([d.qfrc_bias[k] for k in p])
    ours_b = np.array(case["coriolis"][6:]) + np.array(case["gravity"][6:])
    worst["coriolis"] = max(worst["coriolis"], float(np.max(np.abs(b - ours_b))) / max(1.0, float(np.max(np.abs(b)))))
print(json.dumps(worst))
sys.exit(0 if all(v < 1e-9 for v in worst.values()) else 1)
