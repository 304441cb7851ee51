"""How far MuJoCo's own Pusher-v5 moves from its recorded cases when it integrates more finely.

Replays the 24 recorded cases (crates/envs/tests/data/pusher_v5_mujoco.json) in MuJoCo's model of
pusher_v5.xml: at the recording's own integration (Euler, 0.01 s, 5 steps per env step) it gives
them back exactly; at finer steps (Euler 0.001 s, RK4 0.001 s) it converges to the continuous
dynamics, which is what sacsim's engines integrate. Prints, per setting, the worst per-case mean
tips_arm error (mm) against the recording on the 12 contact-free cases and on the 12 pushing ones,
and the worst final object error as a fraction of the distance the recording moved it.

Usage: python docs/bench/pusher_discretization.py   (needs gymnasium[mujoco]: mujoco >= 4.1)
"""
import json, os, sys

import gymnasium
import mujoco
import numpy as np

XML = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "pusher_v5.xml")
CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")


def replay(case, integrator, dt):
    m = mujoco.MjModel.from_xml_path(XML)
    m.opt.integrator, m.opt.timestep = integrator, dt
    d = mujoco.MjData(m)
    d.qpos[:] = case["initial_qpos"]
    d.qvel[:] = case["initial_qvel"]
    mujoco.mj_forward(m, d)
    skip = int(round(0.05 / dt))
    tips, objects = [], []
    tip_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tips_arm")
    obj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    for a in case["actions"]:
        d.ctrl[:] = a
        for _ in range(skip):
            mujoco.mj_step(m, d)
        tips.append(d.xpos[tip_id].copy())
        objects.append(d.xpos[obj_id].copy())
    return np.array(tips), np.array(objects)


def main():
    cases = json.load(open(CASES))["cases"]
    print(f"mujoco {mujoco.__version__}, gymnasium {gymnasium.__version__}, {len(cases)} cases")
    settings = [("Euler 0.01 s (the recording's)", mujoco.mjtIntegrator.mjINT_EULER, 0.01),
                ("Euler 0.002 s", mujoco.mjtIntegrator.mjINT_EULER, 0.002),
                ("Euler 0.001 s", mujoco.mjtIntegrator.mjINT_EULER, 0.001),
                ("RK4 0.001 s", mujoco.mjtIntegrator.mjINT_RK4, 0.001)]
    out = {}
    for name, integrator, dt in settings:
        clear, pushing, frac = [], [], []
        for c in cases:
            tips, objects = replay(c, integrator, dt)
            ref_tips = np.array([s["tips_arm"] for s in c["steps"]])
            err = np.linalg.norm(tips - ref_tips, axis=1).mean()
            if any(s["contact"] for s in c["steps"]):
                pushing.append(err)
                start = np.array([0.45 + c["initial_qpos"][8], -0.05 + c["initial_qpos"][7]])
                end = np.array(c["steps"][-1]["object"][:2])
                moved = max(np.linalg.norm(end - start), 0.01)
                frac.append(np.linalg.norm(objects[-1][:2] - end) / moved)
            else:
                clear.append(err)
        row = {"clear_worst_mean_mm": 1000 * max(clear), "pushing_worst_mean_mm": 1000 * max(pushing),
               "pushing_worst_object_fraction": max(frac)}
        out[name] = row
        print(f"{name:32s} clear cases: worst mean tips_arm error {row['clear_worst_mean_mm']:8.3f} mm; "
              f"pushing cases: {row['pushing_worst_mean_mm']:8.3f} mm, worst object error / moved {row['pushing_worst_object_fraction']:.2f}")
    print(json.dumps(out))


if __name__ == "__main__":
    sys.exit(main())
