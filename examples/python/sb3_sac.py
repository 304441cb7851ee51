"""Stable-Baselines3's SAC on sacsim environments, stepped by the Rust vector env.

    pip install ./crates/python stable-baselines3
    python examples/python/sb3_sac.py --env pendulum --steps 20000 --num-envs 1

SB3 has its own vector-env interface; `SacsimSB3VecEnv` adapts `sacsim.make_vec` to it. Both
auto-reset in the same step: SB3's `infos[i]["terminal_observation"]` is Gymnasium's
`info["final_obs"][i]`, and `TimeLimit.truncated` marks time-limit ends.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import sacsim


class SacsimSB3VecEnv(VecEnv):
    """`sacsim.make_vec` behind Stable-Baselines3's `VecEnv` interface."""

    def __init__(self, env_id: str, num_envs: int, threads: int = 1, seed: int = 0, **params):
        self.venv = sacsim.make_vec(env_id, num_envs, threads=threads, **params)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._seed = seed
        self._actions = None

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed += 1
        return obs

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError("sacsim vector envs have no settable attributes")

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError(f"sacsim vector envs have no method {method_name}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def seed(self, seed=None):
        self._seed = 0 if seed is None else seed
        return [self._seed] * self.num_envs

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices


def evaluate(model: SAC, env_id: str, episodes: int = 10, seed: int = 1_000_003) -> float:
    venv = sacsim.make_vec(env_id, episodes)
    obs, _ = venv.reset(seed=seed)
    returns, done = np.zeros(episodes), np.zeros(episodes, dtype=bool)
    while not done.all():
        action, _ = model.predict(obs, deterministic=True)
        obs, r, te, tr, _ = venv.step(action)
        returns += np.where(done, 0.0, r)
        done |= te | tr
    return float(returns.mean())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="pendulum")
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--num-envs", type=int, default=1)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    env = SacsimSB3VecEnv(args.env, args.num_envs, threads=args.threads, seed=args.seed)
    # rl-zoo3's Pendulum settings: 256x256, lr 1e-3.
    model = SAC("MlpPolicy", env, learning_rate=1e-3, seed=args.seed, verbose=0)
    t = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    took = time.perf_counter() - t
    print(f"SB3 SAC on sacsim {args.env}: {args.steps} steps in {took:.1f} s; "
          f"deterministic eval over 10 episodes {evaluate(model, args.env):.1f}")


if __name__ == "__main__":
    main()
