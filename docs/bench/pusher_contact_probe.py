"""MuJoCo's arm-object contacts after each env step of one recorded Pusher-v5 case.

Replays the case in Gymnasium's Pusher-v5 (the state set, then the recorded actions) and prints,
after each env step (the contacts of the start of its last physics step), every contact of the
object (geom 18, a cylinder) with a wrist capsule (geoms 13-15): its distance (negative inside),
normal, position (midway between the surfaces) and normal force. `cargo run --release -p
sacsim-envs --example pusher_contact_probe -- CASE` prints sacsim's for the same steps.

Usage: python docs/bench/pusher_contact_probe.py CASE   (needs gymnasium[mujoco])
"""
import json, os, sys

import gymnasium as gym
import mujoco
import numpy as np

CASES = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "envs", "tests", "data", "pusher_v5_mujoco.json")


def main():
    case = int(sys.argv[1])
    c = json.load(open(CASES))["cases"][case]
    env = gym.make("Pusher-v5").unwrapped
    d = env.data
    print(f"mujoco {mujoco.__version__}, gymnasium {gym.__version__}, case {case}")
    env.reset(seed=0)
    env.set_state(np.array(c["initial_qpos"]), np.array(c["initial_qvel"]))
    for k, a in enumerate(c["actions"]):
        env.step(np.array(a, dtype=np.float64))
        rows = []
        for i in range(d.ncon):
            con = d.contact[i]
            if 18 in (con.geom1, con.geom2) and 0 not in (con.geom1, con.geom2):
                f = d.efc_force[con.efc_address] if con.efc_address >= 0 else float("nan")
                n, p = con.frame[:3], con.pos
                rows.append(
                    f"g{con.geom1}-{con.geom2} d={con.dist * 1e3:.4f}mm n=({n[0]:.4f},{n[1]:.4f},{n[2]:.4f}) "
                    f"p=({p[0]:.4f},{p[1]:.4f},{p[2]:.4f}) f={f:.5f}"
                )
        if rows:
            print(k, " | ".join(rows))


if __name__ == "__main__":
    main()
