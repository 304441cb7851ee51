"""Records MuJoCo's trajectory of mjcf_pendulum.xml for crates/sim/tests/mjcf.rs.

Two cases from rest: released at 1.0 rad, and pushed by a motor control of 0.4 for the first
0.5 s from 0 rad. MuJoCo integrates with RK4 at 0.0005 s (the file's option), close to the
continuous dynamics; the angle and velocity are kept every 0.01 s for 2 s.

    python record_mjcf_pendulum.py > mjcf_pendulum_mujoco.json   (mujoco==4.1.0)
"""

import json
import os

import mujoco

here = os.path.dirname(os.path.abspath(__file__))
m = mujoco.MjModel.from_xml_path(os.path.join(here, "mjcf_pendulum.xml"))
d = mujoco.MjData(m)
cases = []
for q0, ctrl, ctrl_until in [(1.0, 0.0, 0.0), (0.0, 0.4, 0.5)]:
    mujoco.mj_resetData(m, d)
    d.qpos[0] = q0
    mujoco.mj_forward(m, d)
    per = round(0.01 / m.opt.timestep)
    qs, qds = [], []
    for k in range(200):
        d.ctrl[0] = ctrl if k * 0.01 < ctrl_until - 1e-9 else 0.0
        for _ in range(per):
            mujoco.mj_step(m, d)
        qs.append(float(d.qpos[0]))
        qds.append(float(d.qvel[0]))
    cases.append({"q0": q0, "ctrl": ctrl, "ctrl_until": ctrl_until, "q": qs, "qd": qds})
print(json.dumps({"mujoco": mujoco.__version__, "dt": 0.01, "nv": int(m.nv), "body_mass": [float(x) for x in m.body_mass], "cases": cases}))
