"""What of MuJoCo's Euler rapier does not do, measured in MuJoCo: the Pusher's recorded cases
replayed with one integration choice at a time changed to rapier's.

rapier's multibody differs from the recording's integration (MuJoCo's Euler at 0.01 s) in two
ways that exist at any substep count: it makes the Coriolis term implicit (the velocity
derivative of the bias force is in its mass matrix; MuJoCo's `implicit` integrator does the
same), and its joint limits are hard where MuJoCo's are soft (solref 0.02 1, solimp 0.9 0.95
0.001: every case starts on the elbow's and the wrist's upper limits, which are 0). Each
setting replays the 24 cases (crates/envs/tests/data/pusher_v5_mujoco.json) at 5 steps of 0.01 s
per env step and prints the worst per-case mean tips_arm error against the recording (mm, at the
recording's instant: MuJoCo's xpos after mj_step) on the 12 contact-free cases, and the per-case
means.

Usage: python docs/bench/pusher_rapier_gap.py   (needs gymnasium[mujoco]: mujoco >= 4.1)
"""
import json, os

import gymnasium
import mujoco
import numpy as np

XML = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "pusher_v5.xml")
CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")


def model(implicit, limits):
    m = mujoco.MjModel.from_xml_path(XML)
    if implicit:
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    if limits == "stiff":
        # Nearer a hard limit, as stiff as MuJoCo stays stable at 0.01 s: impedance 0.99 at any
        # depth (the default 0.9-0.95 lets 5-10% of the violation's reference acceleration
        # through), the default time constant 0.02 s (2 dt, the least refsafe allows).
        arm = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in (
            "r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint",
            "r_elbow_flex_joint", "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint")]
        for j in arm:
            m.jnt_solimp[j] = [0.99, 0.99, 0.001, 0.5, 2.0]
    elif limits == "off":
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_LIMIT
    return m


def replay(m, case):
    d = mujoco.MjData(m)
    d.qpos[:] = case["initial_qpos"]
    d.qvel[:] = case["initial_qvel"]
    mujoco.mj_forward(m, d)
    tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tips_arm")
    tips = []
    for a in case["actions"]:
        d.ctrl[:] = a
        mujoco.mj_step(m, d, 5)
        tips.append(d.xpos[tip].copy())
    return np.array(tips)


def main():
    cases = json.load(open(CASES))["cases"]
    print(f"mujoco {mujoco.__version__}, gymnasium {gymnasium.__version__}, {len(cases)} cases")
    settings = [
        ("Euler, soft limits (the recording's)", False, "soft"),
        ("implicit (Coriolis implicit, as rapier), soft limits", True, "soft"),
        ("Euler, stiff limits (nearer rapier's hard ones)", False, "stiff"),
        ("implicit, stiff limits (both of rapier's differences)", True, "stiff"),
        ("Euler, no limits", False, "off"),
    ]
    for name, implicit, limits in settings:
        m = model(implicit, limits)
        per_case, worst = [], 0.0
        for c in cases:
            ref = np.array([s["tips_arm"] for s in c["steps"]])
            e = np.linalg.norm(replay(m, c) - ref, axis=1).mean()
            per_case.append(e)
            if not any(s["contact"] for s in c["steps"]):
                worst = max(worst, e)
        print(f"{name}: contact-free cases: worst mean tips_arm error {worst * 1e3:.2f} mm")
        print("  per case (mm): " + " ".join(f"{e * 1e3:.1f}" for e in per_case))


if __name__ == "__main__":
    main()
