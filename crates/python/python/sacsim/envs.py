"""sacsim's environments as Gymnasium environments: :func:`make`, :func:`make_from_file` and
:class:`SacsimEnv`, one copy each (time limit included)."""

from __future__ import annotations

import os
from typing import Any, Optional, SupportsFloat, cast

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _sacsim
from ._types import FloatArray, PathLike

__all__ = ["SacsimEnv", "env_ids", "make", "make_from_file"]


def env_ids() -> list[str]:
    """The ids of every registered environment (``sacsim envs`` lists them too)."""
    return list(_sacsim.env_ids())


def _box(low: FloatArray, high: FloatArray) -> spaces.Space[FloatArray]:
    """The float64 box of the bounds."""
    box = spaces.Box(low=np.asarray(low), high=np.asarray(high), dtype=np.float64)
    return cast("spaces.Space[FloatArray]", box)


def _path(file: Optional[PathLike]) -> Optional[str]:
    return os.fspath(file) if file is not None else None


class SacsimEnv(gymnasium.Env[FloatArray, FloatArray]):
    """One copy of a sacsim environment (time limit included) as a ``gymnasium.Env``.

    ``step`` returns ``obs, reward, terminated, truncated, info`` with the named reward terms in
    ``info`` and ``info["is_success"]`` for tasks with a success criterion. ``spec_info`` holds
    the env's dimensions, bounds, episode length, thresholds and reward terms.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        env_id: Optional[str] = None,
        file: Optional[PathLike] = None,
        render_mode: Optional[str] = None,
        **params: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: sacsim envs render with `sacsim replay`; expected None")
        self.render_mode = None
        path = _path(file)
        self._raw = _sacsim.RawEnv(env_id, path, params)
        info = _sacsim.spec_info(env_id, path, params)
        self.spec_info: dict[str, Any] = dict(info)
        self.observation_space = _box(info["obs_low"], info["obs_high"])
        self.action_space = _box(info["act_low"], info["act_high"])
        self._terms: list[str] = list(info["reward_terms"])
        self.env_id: str = info["id"]

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict[str, Any]] = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._raw.reset(None if seed is None else int(seed))
        return obs, {}

    def step(self, action: FloatArray) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        if not (isinstance(action, np.ndarray) and action.dtype == np.float64):
            action = np.asarray(action, dtype=np.float64)
        return self._raw.step(action)


def make(env_id: str, render_mode: Optional[str] = None, **params: Any) -> SacsimEnv:
    """A registered environment by id, e.g. ``make("reacher", substeps=12)``."""
    return SacsimEnv(env_id=env_id, render_mode=render_mode, **params)


def make_from_file(path: PathLike, render_mode: Optional[str] = None, **params: Any) -> SacsimEnv:
    """The environment of an env spec file (``sacsim train --env-file``)."""
    return SacsimEnv(file=path, render_mode=render_mode, **params)
