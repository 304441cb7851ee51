"""Records Reacher-v5 trajectories from Gymnasium on MuJoCo in sacsim's golden-case format.

Each case: a start state drawn as Reacher-v5's reset draws it (q ~ U(-0.1, 0.1), goal in the disc
of radius 0.2, qd ~ U(-0.005, 0.005)), set directly, then 50 actions ~ U(-1, 1) (float32, as a
Gymnasium action space samples), and everything the environment reports after each step. The
generator is seeded, so the file is reproducible; seeds other than those of the shared golden cases
give cases no sacsim parameter was fitted to (`sacsim bench fidelity --cases FILE`).

Usage: python record_reacher_cases.py OUT.json [CASES=40] [SEED=2026]
Needs: pip install "gymnasium[mujoco]==1.4.0"
"""
import json, sys

import gymnasium as gym
import mujoco
import numpy as np

out_path = sys.argv[1]
count = int(sys.argv[2]) if len(sys.argv) > 2 else 40
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 2026
rng = np.random.default_rng(seed)
env = gym.make("Reacher-v5")
env.reset(seed=seed)
u = env.unwrapped
cases = []
for _ in range(count):
    q = rng.uniform(-0.1, 0.1, size=2)
    while True:
        goal = rng.uniform(-0.2, 0.2, size=2)
        if np.linalg.norm(goal) < 0.2:
            break
    qd = rng.uniform(-0.005, 0.005, size=2)
    qpos = np.concatenate([q, goal])
    qvel = np.concatenate([qd, [0.0, 0.0]])
    env.reset()
    u.set_state(qpos, qvel)
    actions = rng.uniform(-1.0, 1.0, size=(50, 2)).astype(np.float32)
    steps = []
    for a in actions:
        obs, reward, _, _, info = env.step(a)
        steps.append({
            "obs": [float(x) for x in obs],
            "reward": float(reward),
            "reward_dist": float(info["reward_dist"]),
            "reward_ctrl": float(info["reward_ctrl"]),
            "qpos": [float(x) for x in u.data.qpos[:2]],
            "qvel": [float(x) for x in u.data.qvel[:2]],
            "fingertip": [float(x) for x in u.get_body_com("fingertip")],
        })
    cases.append({
        "initial_qpos": [float(x) for x in qpos],
        "initial_qvel": [float(x) for x in qvel],
        "actions": [[float(x) for x in a] for a in actions],
        "steps": steps,
    })
json.dump({
    "source": f"gymnasium {gym.__version__} Reacher-v5, mujoco {mujoco.__version__}",
    "note": f"recorded by docs/bench/record_reacher_cases.py with seed {seed}: " +
            "initial_qpos = [joint0, joint1, target_x, target_y]; the state is set directly, then the " +
            "50 actions are applied; every entry of steps is what the environment reported after that step",
    "cases": cases,
}, open(out_path, "w"), indent=1)
print(f"{out_path}: {count} cases")
