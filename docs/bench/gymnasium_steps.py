"""Steps per second of Gymnasium's reference environments, for scale beside `sacsim bench envs`.

Single env stepped directly (as `sacsim bench envs` "single") with random actions, resetting at
episode ends; median of 5 timed repeats of about 1 s each. Run on the same machine in the same
session as the sacsim figures it is compared with:
    python3 -m pip install "gymnasium[mujoco]"
    python3 docs/bench/gymnasium_steps.py > docs/bench/gymnasium_steps.txt
"""

import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np


def steps_per_sec(env_id: str, repeats: int = 5, seconds: float = 1.0) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    actions = rng.uniform(low, high, size=(997, low.shape[0])).astype(env.action_space.dtype)
    rates = []
    k = 0
    for _ in range(repeats + 1):
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            for _ in range(100):
                _, _, terminated, truncated, _ = env.step(actions[k % 997])
                k += 1
                if terminated or truncated:
                    env.reset()
            n += 100
        rates.append(n / (time.perf_counter() - start))
    return statistics.median(rates[1:])


def main() -> None:
    print(f"gymnasium {gym.__version__}, mujoco {mujoco.__version__}, numpy {np.__version__}")
    for env_id in ["Pendulum-v1", "Reacher-v5"]:
        print(f"{env_id:<12} single env  {steps_per_sec(env_id):>12.0f} steps/s")


if __name__ == "__main__":
    main()
