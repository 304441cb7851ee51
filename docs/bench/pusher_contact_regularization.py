"""Why MuJoCo's Pusher-v5 arm passes through its object: the contact's regularization.

Replays recorded case 3 (a scripted push) in MuJoCo's model of pusher_v5.xml and prints, for the
physics steps around the first contact of the wrist with the object, the object's slide speeds,
the contact's distance (negative: penetration) and normal force, then the object's and the wrist's
`body_invweight0` and the contact rows' regularizer R. The object weighs 7.85 mg (density 0.01),
so its inverse weight is about 1.3e5 and every contact row it is in gets R of about 6,700: the
contact force stays near 0.02 N while the capsule sinks 5 cm into the object, which drifts at a few
cm/s. A rigid contact (rapier's) hands the object the wrist's normal speed instead (about 1 m/s).

Usage: python docs/bench/pusher_contact_regularization.py   (needs gymnasium[mujoco])
"""
import json, os

import gymnasium
import mujoco
import numpy as np

XML = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "pusher_v5.xml")
CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")

m = mujoco.MjModel.from_xml_path(XML)
d = mujoco.MjData(m)
case = json.load(open(CASES))["cases"][3]
d.qpos[:] = case["initial_qpos"]
d.qvel[:] = case["initial_qvel"]
mujoco.mj_forward(m, d)
obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
wrist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "r_wrist_roll_link")
for k, a in enumerate(case["actions"][:15]):
    d.ctrl[:] = a
    for s in range(5):
        mujoco.mj_step(m, d)
        if k < 12:
            continue
        rows = []
        for i in range(d.ncon):
            c = d.contact[i]
            bodies = {m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]}
            if bodies == {obj, wrist}:
                f = np.zeros(6)
                mujoco.mj_contactForce(m, d, i, f)
                rows.append(f"dist {c.dist:+.4f} m, normal force {f[0]:.4f} N")
        print(f"env step {k} physics step {s}: object slide speeds (y, x) {np.round(d.qvel[7:9], 4)} m/s; "
              + ("; ".join(rows) if rows else "no wrist-object contact"))
print("body_invweight0: object", m.body_invweight0[obj], "wrist", m.body_invweight0[wrist])
print("contact rows' R:", sorted({round(r, 1) for r in d.efc_R[: d.nefc]}))
