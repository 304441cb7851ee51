"""Records MuJoCo's contacts of a capsule and a cylinder (the Pusher's wrist capsules and object)
at 400 seeded poses, for sacsim's capsule-cylinder test.

    python docs/bench/capsule_cylinder_mujoco.py > crates/sim/tests/data/capsule_cylinder_mujoco.json
    python docs/bench/capsule_cylinder_mujoco.py 7 > crates/sim/tests/data/capsule_cylinder_mujoco_held_out.json

The first set (seed 20261224) is the one sacsim's rules were read from (MuJoCo's cap polygon);
the second (seed 7) was recorded after, to judge them on poses they were not read from.

The cylinder stands at the origin (radius 0.05, half height 0.05, axis z). Each case places a
capsule of radius 0.02 and half length 0.05 or 0.1 (its axis its local z); the first 250 at
random places and angles about the cylinder, the last 150 within 0.12 rad of lying flat and near
a cap, where MuJoCo gives two points. Each contact is MuJoCo's `data.contact` after `mj_forward`:
dist, the frame's normal (from the capsule to the cylinder) and pos.
"""
import json
import sys

import mujoco
import numpy as np

XML = """<mujoco><option gravity="0 0 0"/><worldbody>
<geom name="cyl" type="cylinder" size="0.05 0.05"/>
<body name="cap"><freejoint/><geom name="cap" type="capsule" size="0.02 {half}"/></body>
</worldbody></mujoco>"""


def main():
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 20261224
    rng = np.random.default_rng(seed)
    models = {h: mujoco.MjModel.from_xml_string(XML.format(half=h)) for h in (0.05, 0.1)}
    cases = []
    for i in range(400):
        half = float(rng.choice([0.05, 0.1]))
        if i < 250:
            centre = rng.uniform(-0.11, 0.11, 3)
            quat = rng.normal(size=4)
            quat /= np.linalg.norm(quat)
        else:
            side = rng.choice([-1.0, 1.0])
            centre = np.array([*rng.uniform(-0.06, 0.06, 2), side * rng.uniform(0.02, 0.065)])
            tilt = rng.uniform(-0.12, 0.12)
            heading = rng.uniform(0, 2 * np.pi)
            # The capsule's axis (local z) laid in the plane (about y by pi/2 - tilt), turned.
            q1 = np.zeros(4)
            mujoco.mju_axisAngle2Quat(q1, np.array([0.0, 1.0, 0.0]), np.pi / 2 - tilt)
            q2 = np.zeros(4)
            mujoco.mju_axisAngle2Quat(q2, np.array([0.0, 0.0, 1.0]), heading)
            quat = np.zeros(4)
            mujoco.mju_mulQuat(quat, q2, q1)
        m = models[half]
        d = mujoco.MjData(m)
        d.qpos[:3] = centre
        d.qpos[3:7] = quat
        mujoco.mj_forward(m, d)
        contacts = []
        for c in d.contact[: d.ncon]:
            assert m.geom_type[c.geom1] == mujoco.mjtGeom.mjGEOM_CAPSULE, "capsule first"
            contacts.append(
                {"dist": float(c.dist), "normal": [float(v) for v in c.frame[:3]],
                 "pos": [float(v) for v in c.pos]}
            )
        cases.append(
            {"half_length": half, "centre": [float(v) for v in centre],
             "quat_wxyz": [float(v) for v in quat], "contacts": contacts}
        )
    json.dump(
        {"source": f"mujoco {mujoco.__version__}, docs/bench/capsule_cylinder_mujoco.py {seed}",
         "capsule_radius": 0.02, "cylinder_radius": 0.05, "cylinder_half_height": 0.05,
         "cases": cases},
        sys.stdout,
    )


if __name__ == "__main__":
    main()
