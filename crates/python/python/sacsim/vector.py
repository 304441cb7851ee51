"""``num_envs`` copies of a sacsim environment on the Rust ``VecEnv``, as a Gymnasium
``VectorEnv``: :func:`make_vec` and :class:`SacsimVectorEnv`."""

from __future__ import annotations

from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _sacsim
from ._types import AnyArray, FloatArray, PathLike
from .envs import _box, _path

__all__ = ["SacsimVectorEnv", "make_vec"]


class SacsimVectorEnv(VectorEnv[FloatArray, FloatArray, AnyArray]):
    """``num_envs`` copies stepped by the Rust ``VecEnv`` on ``threads`` threads, with batched
    numpy arrays and the GIL released while stepping.

    Autoreset is Gymnasium's ``SAME_STEP`` (declared in ``metadata["autoreset_mode"]``): when a
    copy's episode ends, the returned observation is the next episode's first,
    ``info["final_obs"][i]`` the true last one and ``info["final_info"]`` that step's info, each
    with its ``_``-prefixed mask. Copy ``i`` is seeded with ``derive_seed(seed, i)`` as in the
    Rust crate, so arrays are bit-identical to ``sacsim rollout``/the Rust ``VecEnv`` and for
    every thread count.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        env_id: Optional[str] = None,
        num_envs: int = 1,
        threads: int = 1,
        file: Optional[PathLike] = None,
        **params: Any,
    ) -> None:
        path = _path(file)
        self._raw = _sacsim.RawVecEnv(int(num_envs), int(threads), env_id, path, params)
        info = _sacsim.spec_info(env_id, path, params)
        self.spec_info: dict[str, Any] = dict(info)
        self.num_envs = int(num_envs)
        self.single_observation_space = _box(info["obs_low"], info["obs_high"])
        self.single_action_space = _box(info["act_low"], info["act_high"])
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._terms: list[str] = list(info["reward_terms"])
        self._has_success = info["success_threshold"] is not None
        self.render_mode = None
        self.env_id: str = info["id"]

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict[str, Any]] = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError(
                f"seed {seed!r}: expected one int (copy i is seeded with derive_seed(seed, i)) or None"
            )
        obs = self._raw.reset(None if seed is None else int(seed))
        return obs, {}

    def _infos(self, terms: FloatArray, success: AnyArray, rows: AnyArray) -> dict[str, Any]:
        """The step infos of the copies in ``rows`` (a bool mask), batched as Gymnasium does."""
        info: dict[str, Any] = {}
        for k, name in enumerate(self._terms):
            info[name] = np.where(rows, terms[:, k], 0.0)
            info["_" + name] = rows.copy()
        if self._has_success:
            info["is_success"] = np.where(rows, success == 1, False)
            info["_is_success"] = rows.copy()
        return info

    def step(self, actions: FloatArray) -> tuple[FloatArray, AnyArray, AnyArray, AnyArray, dict[str, Any]]:
        a = np.asarray(actions, dtype=np.float64)
        want = (self.num_envs, int(self.spec_info["act_dim"]))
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


def make_vec(
    env_id: Optional[str] = None,
    num_envs: int = 1,
    threads: int = 1,
    *,
    file: Optional[PathLike] = None,
    **params: Any,
) -> SacsimVectorEnv:
    """``num_envs`` copies of a registered env (or of an env spec file) on the Rust ``VecEnv``."""
    return SacsimVectorEnv(env_id=env_id, num_envs=num_envs, threads=threads, file=file, **params)
