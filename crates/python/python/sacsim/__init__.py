"""sacsim from Python: its environments as Gymnasium environments, vectorised stepping on the Rust
``VecEnv``, and the Soft Actor-Critic trainer and its policies.

>>> import sacsim, gymnasium
>>> env = sacsim.make("reach-arm7")                    # a gymnasium.Env
>>> env = gymnasium.make("sacsim/reach-arm7-v0")       # the same, through Gymnasium's registry
>>> venv = sacsim.make_vec("reacher", 64, threads=2)   # a gymnasium.vector.VectorEnv
>>> run_dir, final = sacsim.train(env="pendulum", steps=20_000, out="runs/p")
>>> policy = sacsim.Policy.load(run_dir)
>>> action = policy(env.reset(seed=0)[0])
"""

from __future__ import annotations

import json
import os
from typing import Any, Callable, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _sacsim
from ._sacsim import DivergedError, InternalError

__all__ = [
    "DivergedError",
    "InternalError",
    "Policy",
    "SacsimEnv",
    "SacsimVectorEnv",
    "env_ids",
    "make",
    "make_from_file",
    "make_vec",
    "train",
]

__version__ = "0.1.0"


def env_ids() -> list[str]:
    """The ids of every registered environment (``sacsim envs`` lists them too)."""
    return list(_sacsim.env_ids())


def _params(params: dict[str, Any]) -> str:
    return json.dumps(params)


def _box(low: np.ndarray, high: np.ndarray) -> spaces.Box:
    return spaces.Box(low=np.asarray(low), high=np.asarray(high), dtype=np.float64)


class SacsimEnv(gymnasium.Env):
    """One copy of a sacsim environment (time limit included) as a ``gymnasium.Env``.

    ``step`` returns ``obs, reward, terminated, truncated, info`` with the named reward terms in
    ``info`` and ``info["is_success"]`` for tasks with a success criterion.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        env_id: Optional[str] = None,
        file: Optional[str] = None,
        render_mode: Optional[str] = None,
        **params: Any,
    ):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: sacsim envs render with `sacsim replay`; expected None")
        self.render_mode = None
        file = os.fspath(file) if file is not None else None
        self._raw = _sacsim.RawEnv(env_id, file, _params(params))
        info = _sacsim.spec_info(env_id, file, _params(params))
        self.spec_info = dict(info)
        self.observation_space = _box(info["obs_low"], info["obs_high"])
        self.action_space = _box(info["act_low"], info["act_high"])
        self._terms = list(info["reward_terms"])
        self.env_id = info["id"]

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs = self._raw.reset(None if seed is None else int(seed))
        return obs, {}

    def step(self, action):
        if not (isinstance(action, np.ndarray) and action.dtype == np.float64):
            action = np.asarray(action, dtype=np.float64)
        return self._raw.step(action)


def make(env_id: str, render_mode: Optional[str] = None, **params: Any) -> SacsimEnv:
    """A registered environment by id, e.g. ``make("reacher", substeps=12)``."""
    return SacsimEnv(env_id=env_id, render_mode=render_mode, **params)


def make_from_file(path: "os.PathLike[str] | str", render_mode: Optional[str] = None, **params: Any) -> SacsimEnv:
    """The environment of an env spec file (``sacsim train --env-file``)."""
    return SacsimEnv(file=path, render_mode=render_mode, **params)


class SacsimVectorEnv(VectorEnv):
    """``num_envs`` copies stepped by the Rust ``VecEnv`` on ``threads`` threads, with batched
    numpy arrays and the GIL released while stepping.

    Autoreset is Gymnasium's ``SAME_STEP`` (declared in ``metadata["autoreset_mode"]``): when a
    copy's episode ends, the returned observation is the next episode's first,
    ``info["final_obs"][i]`` the true last one and ``info["final_info"]`` that step's info, each
    with its ``_``-prefixed mask. Copy ``i`` is seeded with ``derive_seed(seed, i)`` as in the
    Rust crate, so arrays are bit-identical to ``sacsim rollout``/the Rust ``VecEnv`` and for
    every thread count.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        env_id: Optional[str] = None,
        num_envs: int = 1,
        threads: int = 1,
        file: Optional[str] = None,
        **params: Any,
    ):
        file = os.fspath(file) if file is not None else None
        self._raw = _sacsim.RawVecEnv(int(num_envs), int(threads), env_id, file, _params(params))
        info = _sacsim.spec_info(env_id, file, _params(params))
        self.spec_info = dict(info)
        self.num_envs = int(num_envs)
        self.single_observation_space = _box(info["obs_low"], info["obs_high"])
        self.single_action_space = _box(info["act_low"], info["act_high"])
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._terms = list(info["reward_terms"])
        self._has_success = info["success_threshold"] is not None
        self.render_mode = None
        self.env_id = info["id"]

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError(
                f"seed {seed!r}: expected one int (copy i is seeded with derive_seed(seed, i)) or None"
            )
        obs = self._raw.reset(None if seed is None else int(seed))
        return obs, {}

    def _infos(self, terms: np.ndarray, success: np.ndarray, rows: np.ndarray) -> dict[str, Any]:
        """The step infos of the copies in ``rows`` (a bool mask), batched as Gymnasium does."""
        info: dict[str, Any] = {}
        for k, name in enumerate(self._terms):
            info[name] = np.where(rows, terms[:, k], 0.0)
            info["_" + name] = rows.copy()
        if self._has_success:
            info["is_success"] = np.where(rows, success == 1, False)
            info["_is_success"] = rows.copy()
        return info

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        want = (self.num_envs,) + self.single_action_space.shape
        if a.shape != want:
            # As Gymnasium's vector envs: a flat or transposed array would scramble the copies.
            raise ValueError(f"actions have shape {a.shape}: expected {want} (num_envs, act_dim)")
        a = np.ascontiguousarray(a)
        obs, rewards, terminated, truncated, final_obs, success, terms = self._raw.step(a)
        ended = terminated | truncated
        infos = self._infos(terms, success, ~ended)
        if ended.any():
            fo = np.full(self.num_envs, fill_value=None, dtype=object)
            for i in np.flatnonzero(ended):
                fo[i] = final_obs[i]
            infos["final_obs"] = fo
            infos["_final_obs"] = ended.copy()
            infos["final_info"] = self._infos(terms, success, ended)
            infos["_final_info"] = ended.copy()
        return obs, rewards, terminated, truncated, infos


def make_vec(env_id: Optional[str] = None, num_envs: int = 1, threads: int = 1, *, file: Optional[str] = None, **params: Any) -> SacsimVectorEnv:
    """``num_envs`` copies of a registered env (or of an env spec file) on the Rust ``VecEnv``."""
    return SacsimVectorEnv(env_id=env_id, num_envs=num_envs, threads=threads, file=file, **params)


def train(
    env: Optional[str] = None,
    config: Optional[dict[str, Any]] = None,
    out: "os.PathLike[str] | str | None" = None,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    *,
    env_file: "os.PathLike[str] | str | None" = None,
    env_params: Optional[dict[str, Any]] = None,
    threads: int = 1,
    callback: Optional[Callable[[dict[str, Any]], None]] = None,
    force: bool = False,
    resume: bool = False,
    allow_env_change: bool = False,
) -> tuple[str, dict[str, Any]]:
    """Trains with the Rust trainer into a run folder, the same as ``sacsim train`` writes (the
    command line resumes it, and ``train(out=..., resume=True)`` resumes a CLI run).

    ``config`` holds ``[sac]`` keys over the env's preset (``{"batch_size": 512}``);
    ``callback`` gets each metrics row as a dict. Ctrl-C stops training after saving a
    checkpoint and raises ``KeyboardInterrupt``. Returns the run folder and the final
    deterministic evaluation (``mean_return``, ``success_rate``, ...). A resume is refused
    (``ValueError``, saying what changed) when the env's parameters, spec file or robot file
    changed since the run started, unless ``allow_env_change=True``.
    """
    if env is None and env_file is None and not resume:
        env = "pendulum"
    run_dir, final = _sacsim.train(
        env,
        os.fspath(env_file) if env_file is not None else None,
        _params(env_params or {}),
        json.dumps(config or {}),
        os.fspath(out) if out is not None else None,
        steps,
        seed,
        threads,
        callback,
        force,
        resume,
        allow_env_change,
    )
    return run_dir, dict(final)


class Policy:
    """A trained policy on its own: ``policy(obs)`` gives deterministic actions in the env's
    bounds for one observation or a batch; ``weights`` the actor's arrays by their safetensors
    names (``actor.fc1.weight``, ...)."""

    def __init__(self, raw: "_sacsim.RawPolicy"):
        self._raw = raw

    @classmethod
    def load(cls, run_dir: "os.PathLike[str] | str", checkpoint: Optional[int] = None) -> "Policy":
        """The policy of ``run_dir``'s checkpoint at step ``checkpoint`` (default: the newest)."""
        return cls(_sacsim.RawPolicy(os.fspath(run_dir), checkpoint))

    def __call__(self, obs) -> np.ndarray:
        return self._raw.act(np.ascontiguousarray(obs, dtype=np.float64))

    @property
    def weights(self) -> dict[str, np.ndarray]:
        return dict(self._raw.tensors())

    @property
    def obs_dim(self) -> int:
        return self._raw.obs_dim

    @property
    def act_dim(self) -> int:
        return self._raw.act_dim

    @property
    def step(self) -> int:
        """Environment steps of the run when the checkpoint was saved."""
        return self._raw.step

    @property
    def env_id(self) -> Optional[str]:
        return self._raw.env_id


def _register_with_gymnasium() -> None:
    for env_id in env_ids():
        gym_id = f"sacsim/{env_id}-v0"
        if gym_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=gym_id,
            entry_point="sacsim:SacsimEnv",
            kwargs={"env_id": env_id},
            vector_entry_point="sacsim:SacsimVectorEnv",
            disable_env_checker=False,
        )


_register_with_gymnasium()
