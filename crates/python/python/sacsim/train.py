"""The Rust trainer from Python: :func:`train` writes the same run folder as ``sacsim train``."""

from __future__ import annotations

import os
from typing import Any, Callable, Optional

from . import _sacsim
from ._types import PathLike

__all__ = ["train"]


def train(
    env: Optional[str] = None,
    config: Optional[dict[str, Any]] = None,
    out: Optional[PathLike] = None,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    *,
    env_file: Optional[PathLike] = None,
    env_params: Optional[dict[str, Any]] = None,
    threads: int = 1,
    callback: Optional[Callable[[dict[str, Any]], None]] = None,
    force: bool = False,
    resume: bool = False,
    allow_env_change: bool = False,
    eval_callback: Optional[Callable[[dict[str, Any]], None]] = None,
) -> tuple[str, dict[str, Any]]:
    """Trains with the Rust trainer into a run folder, the same as ``sacsim train`` writes (the
    command line resumes it, and ``train(out=..., resume=True)`` resumes a CLI run).

    ``config`` holds ``[sac]`` keys over the env's preset (``{"batch_size": 512}``);
    ``env_params`` the env's parameters (``{"substeps": 12}``); ``callback`` gets each metrics
    row as a dict, ``eval_callback`` each evaluation's result (``step``, ``mean_return``,
    ``returns``, ``success_rate``, ...); an exception raised by either stops training after a
    checkpoint and is raised again here. Ctrl-C stops training after saving a checkpoint and raises
    ``KeyboardInterrupt``. Returns the run folder and the final deterministic evaluation
    (``mean_return``, ``success_rate``, ...). A resume is refused (``ValueError``, saying what
    changed) when the env's parameters, spec file or robot file changed since the run started,
    unless ``allow_env_change=True``.
    """
    if env is None and env_file is None and not resume:
        env = "pendulum"
    run_dir, final = _sacsim.train(
        env,
        os.fspath(env_file) if env_file is not None else None,
        env_params,
        config,
        os.fspath(out) if out is not None else None,
        steps,
        seed,
        threads,
        callback,
        force,
        resume,
        allow_env_change,
        eval_callback,
    )
    return run_dir, dict(final)
