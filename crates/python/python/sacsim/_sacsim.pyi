"""Type stubs of ``sacsim._sacsim``, the Rust extension under the ``sacsim`` package.

Parameters cross as Python values: env parameters and ``[sac]`` config as dicts of ``bool``,
``int``, ``float``, ``str``, lists and dicts (numpy scalars and arrays are read through
``tolist()``); arrays as float64 numpy arrays.
"""

from typing import Any, Callable, Optional

import numpy as np
import numpy.typing as npt

_F64 = npt.NDArray[np.float64]

class DivergedError(RuntimeError):
    """Training diverged: a loss, a parameter or an action became NaN or infinite."""

class InternalError(RuntimeError):
    """A bug in sacsim: Rust code panicked. The message says where; please report it."""

def env_ids() -> list[str]:
    """The registered env ids."""

def spec_info(
    id: Optional[str] = None, file: Optional[str] = None, params: Optional[dict[str, Any]] = None
) -> dict[str, Any]:
    """The spec of an env: ``id``, ``summary``, ``source``, ``obs_dim``, ``act_dim``,
    ``max_episode_steps``, ``reward_threshold``, ``success_threshold``, ``reward_terms``,
    ``obs_low``/``obs_high``/``act_low``/``act_high`` (float64 arrays)."""

def derive_seed(seed: int, i: int) -> int:
    """The seed of copy ``i`` of a vectorised env reset with ``seed``."""

def time_rust_vec_step(
    num_envs: int,
    threads: int,
    actions: _F64,
    steps: int,
    seed: int = 0,
    id: Optional[str] = None,
    file: Optional[str] = None,
    params: Optional[dict[str, Any]] = None,
) -> float:
    """Seconds per step of the Rust ``VecEnv`` alone (for ``python -m sacsim.bench``)."""

def train(
    env_id: Optional[str] = None,
    env_file: Optional[str] = None,
    env_params: Optional[dict[str, Any]] = None,
    config: Optional[dict[str, Any]] = None,
    out: Optional[str] = None,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    threads: int = 1,
    callback: Optional[Callable[[dict[str, Any]], None]] = None,
    force: bool = False,
    resume: bool = False,
    allow_env_change: bool = False,
    eval_callback: Optional[Callable[[dict[str, Any]], None]] = None,
) -> tuple[str, dict[str, Any]]:
    """Trains into a run folder; returns it and the final deterministic evaluation."""

def resolve_run_config(
    env_id: Optional[str] = None,
    env_file: Optional[str] = None,
    env_params: Optional[dict[str, Any]] = None,
    config: Optional[dict[str, Any]] = None,
    seed: Optional[int] = None,
    steps: Optional[int] = None,
) -> str:
    """The complete run config (``config.toml``'s text) ``train`` would start with."""

def sac_keys() -> list[str]:
    """The keys of the ``[sac]`` table, sorted."""

class RawEnv:
    """One environment copy (time-limited)."""

    def __init__(
        self, id: Optional[str] = None, file: Optional[str] = None, params: Optional[dict[str, Any]] = None
    ) -> None: ...
    def reset(self, seed: Optional[int] = None) -> _F64: ...
    def step(self, action: _F64) -> tuple[_F64, float, bool, bool, dict[str, Any]]: ...

class RawVecEnv:
    """``num_envs`` copies stepped together (same-step autoreset)."""

    def __init__(
        self,
        num_envs: int,
        threads: int = 1,
        id: Optional[str] = None,
        file: Optional[str] = None,
        params: Optional[dict[str, Any]] = None,
    ) -> None: ...
    def reset(self, seed: Optional[int] = None) -> _F64: ...
    def step(
        self, actions: _F64
    ) -> tuple[
        _F64,
        _F64,
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        _F64,
        npt.NDArray[np.int8],
        _F64,
    ]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def threads(self) -> int: ...

class RawPolicy:
    """A trained policy loaded from a run folder."""

    def __init__(self, run_dir: str, checkpoint: Optional[int] = None) -> None: ...
    def act(self, obs: _F64) -> _F64: ...
    def tensors(self) -> dict[str, npt.NDArray[np.float32]]: ...
    def action_bounds(self) -> tuple[_F64, _F64]: ...
    def export_onnx(self, path: str) -> None: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def step(self) -> int: ...
    @property
    def env_id(self) -> Optional[str]: ...
    @property
    def variant(self) -> str: ...
