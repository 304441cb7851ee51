"""What Pusher-v5's recorded `contact` flags are: MuJoCo's contacts within the pair margin.

Replays the 24 recorded cases in Gymnasium's Pusher-v5 (the state set, then the recorded actions)
and, after each env step, tests whether `data.contact` (the contacts of the start of the last
physics step, within `includemargin`, the sum of the two geoms' 2 mm `margin`: 4 mm) holds a pair
of an arm geom and the object, against the recorded flag. It prints the steps where that test and
the flag differ, and the same for a 2 mm test (one geom's margin). The 4 mm test reproduces every
flag; sacsim's Pusher counts touching within 4 mm so.

Usage: python docs/bench/pusher_contact_flags.py   (needs gymnasium[mujoco])
"""
import json, os

import gymnasium as gym
import mujoco
import numpy as np

CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")

def main():
    cases = json.load(open(CASES))["cases"]
    env = gym.make("Pusher-v5").unwrapped
    m = env.model
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    print(f"mujoco {mujoco.__version__}, gymnasium {gym.__version__}; geom margins {sorted(set(m.geom_margin.round(6)))}")
    total = {"4 mm (includemargin)": 0, "2 mm (one geom's margin)": 0}
    margins = set()
    steps = 0
    for ci, c in enumerate(cases):
        env.reset(seed=0)
        env.set_state(np.array(c["initial_qpos"]), np.array(c["initial_qvel"]))
        wrong = {k: 0 for k in total}
        for t, a in enumerate(c["actions"]):
            env.step(np.array(a, dtype=np.float64))
            d = env.data
            near = {k: False for k in total}
            for i in range(d.ncon):
                k = d.contact[i]
                b1, b2 = m.geom_bodyid[k.geom1], m.geom_bodyid[k.geom2]
                if (b1 == obj) != (b2 == obj) and 0 not in (b1, b2):
                    margins.add(round(float(k.includemargin), 6))
                    near["4 mm (includemargin)"] = True
                    if k.dist < 0.002:
                        near["2 mm (one geom's margin)"] = True
            flag = c["steps"][t]["contact"]
            for key in total:
                wrong[key] += near[key] != flag
            steps += 1
        for key in total:
            total[key] += wrong[key]
        print(f"case {ci:2d}: recorded touching steps {sum(s['contact'] for s in c['steps']):3d}; "
              + ", ".join(f"{k}: {v} differ" for k, v in wrong.items()))
    print(f"arm-object includemargin seen: {sorted(margins)}")
    print(f"all {len(cases)} cases, {steps} steps: " + ", ".join(f"{k}: {v} differ" for k, v in total.items()))

if __name__ == "__main__":
    main()
