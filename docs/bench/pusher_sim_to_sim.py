"""Sim-to-sim: sacsim-trained Pusher policies run in Gymnasium's MuJoCo Pusher-v5.

Reads each run folder's newest checkpoint (`model.safetensors` and `state.json`) with numpy only,
computes the deterministic action as sacsim does (the actor's MLP with ReLU, the first half of
the last layer's outputs as the mean, `low + (tanh(mean) + 1) / 2 * (high - low)`), and runs
`--episodes` episodes of `gymnasium.make("Pusher-v5")`, seeded 0, 1, ... Prints one line per
run and a JSON summary. Where the `sacsim` package is importable, the same actor also runs in
sacsim's own `pusher` from Python on the same seeds, for the figure beside it.

    python docs/bench/pusher_sim_to_sim.py --episodes 100 runs/pusher-learn/seed-0 ...

Needs: pip install "gymnasium[mujoco]==1.4.0" (MuJoCo 4.1.0), and the sacsim wheel for the sacsim column.
"""

import argparse
import glob
import json
import os
import struct
import sys

import gymnasium
import numpy as np


def read_safetensors(path):
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    body = data[8 + n :]
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        if t["dtype"] != "F32":
            raise SystemExit(f"{path}: {name}: expected F32, found {t['dtype']}")
        a, b = t["data_offsets"]
        out[name] = np.frombuffer(body[a:b], dtype="<f4").reshape(t["shape"])
    return out


def newest_checkpoint(run):
    steps = sorted(glob.glob(os.path.join(run, "checkpoints", "step-*")))
    steps = [s for s in steps if os.path.isfile(os.path.join(s, "model.safetensors"))]
    if not steps:
        raise SystemExit(f"{run}: no checkpoint with a model.safetensors")
    return steps[-1]


class Actor:
    def __init__(self, ckpt):
        t = read_safetensors(os.path.join(ckpt, "model.safetensors"))
        self.layers = []
        i = 1
        while f"actor.fc{i}.weight" in t:
            self.layers.append(
                (t[f"actor.fc{i}.weight"].astype(np.float64), t[f"actor.fc{i}.bias"].astype(np.float64))
            )
            i += 1
        with open(os.path.join(ckpt, "state.json")) as f:
            state = json.load(f)
        self.low = np.array(state["action_low"])
        self.high = np.array(state["action_high"])
        self.act_dim = self.layers[-1][0].shape[0] // 2

    def __call__(self, obs):
        x = np.asarray(obs, dtype=np.float32).astype(np.float64)
        for k, (w, b) in enumerate(self.layers):
            x = (w @ x + b).astype(np.float32).astype(np.float64)
            if k + 1 < len(self.layers):
                x = np.maximum(x, 0.0)
        mean = x[: self.act_dim]
        return self.low + (np.tanh(mean) + 1.0) * 0.5 * (self.high - self.low)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("runs", nargs="+")
    p.add_argument("--episodes", type=int, default=100)
    a = p.parse_args()
    env = gymnasium.make("Pusher-v5")
    summary = []
    # For scale: the policy that does nothing (zero torques), on the same episodes.
    returns, final_dist, first_dist = [], [], []
    for ep in range(a.episodes):
        obs, _ = env.reset(seed=ep)
        first_dist.append(float(np.linalg.norm(obs[17:20] - obs[20:23])))
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(np.zeros(7))
            total += r
            done = term or trunc
        returns.append(total)
        final_dist.append(-info["reward_dist"])
    print(
        f"zero torques: MuJoCo Pusher-v5 mean return {np.mean(returns):.2f} over {a.episodes} episodes, "
        f"mean object-goal distance at the start {np.mean(first_dist):.4f} m, at the end {np.mean(final_dist):.4f} m",
        flush=True,
    )
    try:
        import sacsim  # the same actor in sacsim's own pusher, from Python, on the same seeds

        ours = sacsim.make("pusher")
    except ImportError:
        ours = None
    for run in a.runs:
        ckpt = newest_checkpoint(run)
        actor = Actor(ckpt)
        row = {"run": run, "checkpoint": ckpt}
        for name, e in [("mujoco", env), ("sacsim", ours)]:
            if e is None:
                continue
            returns, final_dist = [], []
            for ep in range(a.episodes):
                obs, _ = e.reset(seed=ep)
                total, done = 0.0, False
                while not done:
                    obs, r, term, trunc, info = e.step(actor(obs))
                    total += r
                    done = term or trunc
                returns.append(total)
                final_dist.append(-info["reward_dist"])
            m = float(np.mean(returns))
            d = float(np.mean(final_dist))
            print(
                f"{run}: {os.path.basename(ckpt)}: {name} mean return {m:.2f} "
                f"(std {np.std(returns):.2f}) over {a.episodes} episodes, "
                f"mean final object-goal distance {d:.4f} m",
                flush=True,
            )
            row[f"{name}_mean_return"] = m
            row[f"{name}_final_distance"] = d
        summary.append(row)
    print(json.dumps({"gymnasium": gymnasium.__version__, "runs": summary}))


if __name__ == "__main__":
    sys.exit(main())
