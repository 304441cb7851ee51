"""How many contacts MuJoCo makes per geom pair in Pusher-v5's recorded cases.

Replays the 24 recorded cases in Gymnasium's Pusher-v5 (the state set, then the recorded actions)
and counts, after each env step (the contacts of the start of its last physics step), the
contacts of each geom pair: how many steps had one, two or three contacts for that pair. Then it
lists the geoms (type 3 is a capsule, 5 a cylinder, 0 a plane). sacsim gives two contacts for a
capsule on a plane, as MuJoCo does, and one for any other pair.

Usage: python docs/bench/pusher_contact_counts.py   (needs gymnasium[mujoco])
"""
import collections, json, os

import gymnasium as gym
import mujoco
import numpy as np

CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")

def main():
    cases = json.load(open(CASES))["cases"]
    env = gym.make("Pusher-v5").unwrapped
    m = env.model
    name = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}"
    print(f"mujoco {mujoco.__version__}, gymnasium {gym.__version__}")
    steps = collections.Counter()
    for c in cases:
        env.reset(seed=0)
        env.set_state(np.array(c["initial_qpos"]), np.array(c["initial_qvel"]))
        for a in c["actions"]:
            env.step(np.array(a, dtype=np.float64))
            per_pair = collections.Counter()
            for i in range(env.data.ncon):
                k = env.data.contact[i]
                per_pair[(name(k.geom1), name(k.geom2))] += 1
            for pair, n in per_pair.items():
                steps[(pair, n)] += 1
    print("geom pair, contacts, steps")
    for (pair, n), v in sorted(steps.items()):
        print(f"{pair[0]:>6} {pair[1]:>6}  {n}  {v}")
    print("geom, name, type, contype, conaffinity, size")
    for g in range(m.ngeom):
        if m.geom_contype[g] or m.geom_conaffinity[g]:
            print(g, name(g), m.geom_type[g], m.geom_contype[g], m.geom_conaffinity[g], m.geom_size[g])

if __name__ == "__main__":
    main()
