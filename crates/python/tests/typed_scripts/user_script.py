"""A user's script: mypy --strict must accept it against the installed package (the Python suite
checks it; it also runs, training 300 steps)."""

from __future__ import annotations

import sys
import tempfile

import gymnasium
import numpy as np
import numpy.typing as npt

import sacsim
from sacsim import DivergedError, Policy, SacsimEnv, SacsimVectorEnv


def run(folder: str) -> float:
    env: SacsimEnv = sacsim.make("pendulum")
    obs, info = env.reset(seed=0)
    total = 0.0
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += float(reward)
    venv: SacsimVectorEnv = sacsim.make_vec("reacher", 4, threads=1, substeps=6)
    batch, _ = venv.reset(seed=1)
    batch, rewards, term, trunc, infos = venv.step(np.zeros((4, 2)))
    assert batch.shape == (4, 10) and rewards.shape == (4,)
    try:
        run_dir, final = sacsim.train(
            env="pendulum", steps=300, config={"learning_starts": 100, "hidden": [16, 16]}, out=folder + "/run"
        )
    except DivergedError as e:
        raise SystemExit(str(e))
    policy: Policy = Policy.load(run_dir)
    action: npt.NDArray[np.float64] = policy(obs)
    low, high = policy.action_bounds
    policy.export_onnx(folder + "/p.onnx")
    weights: dict[str, npt.NDArray[np.float32]] = policy.weights
    ids: list[str] = sacsim.env_ids()
    made = gymnasium.make("sacsim/pendulum-v0")
    made.reset(seed=0)
    return total + float(final["mean_return"]) + float(action.sum()) + len(weights) + len(ids) + float(low[0] + high[0])


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        print(run(sys.argv[1] if len(sys.argv) > 1 else d))
