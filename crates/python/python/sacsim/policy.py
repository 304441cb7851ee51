"""Trained policies on their own: :class:`Policy` loads a run folder's checkpoint (the Rust
actor) or an exported ONNX model (through onnxruntime), and exports ONNX."""

from __future__ import annotations

import json
import os
import shutil
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from . import _sacsim
from ._types import FloatArray, PathLike

__all__ = ["Policy"]


class _OnnxBackend:
    """An exported model run by onnxruntime."""

    def __init__(self, path: str) -> None:
        try:
            import onnxruntime  # type: ignore[import-untyped,import-not-found,unused-ignore]
        except ImportError as e:
            raise ImportError(
                "Policy.load_onnx needs the onnxruntime package: pip install onnxruntime"
            ) from e
        self.path = path
        try:
            self.session = onnxruntime.InferenceSession(path, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own types for a file it cannot read
            raise ValueError(f"{path}: not a readable ONNX model: {e}") from e
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if [i.name for i in inputs] != ["obs"] or [o.name for o in outputs] != ["action"]:
            raise ValueError(
                f"{path}: not a sacsim policy: expected one input 'obs' and one output 'action', "
                f"found inputs {[i.name for i in inputs]} and outputs {[o.name for o in outputs]}"
            )
        self.obs_dim = int(inputs[0].shape[1])
        self.act_dim = int(outputs[0].shape[1])
        self.metadata: dict[str, str] = dict(self.session.get_modelmeta().custom_metadata_map)

    def act(self, obs: npt.NDArray[Any]) -> FloatArray:
        rows = obs.reshape(-1, self.obs_dim).astype(np.float32)
        (action,) = self.session.run(["action"], {"obs": rows})
        out = np.asarray(action, dtype=np.float64)
        return out.reshape(self.act_dim) if obs.ndim == 1 else out


class Policy:
    """A trained policy on its own: ``policy(obs)`` gives deterministic actions in the env's
    bounds for one observation (``(obs_dim,)``) or a batch (``(rows, obs_dim)``).

    ``Policy.load(run_dir)`` runs the checkpoint's actor in Rust; ``Policy.load_onnx(path)``
    runs an exported model in onnxruntime, for users who ship only that file.
    ``export_onnx(path)`` writes the model ``sacsim export`` writes.
    """

    def __init__(self, raw: Optional[_sacsim.RawPolicy] = None, *, _onnx: Optional[_OnnxBackend] = None) -> None:
        if (raw is None) == (_onnx is None):
            raise ValueError("Policy: use Policy.load(run_dir) or Policy.load_onnx(path)")
        self._raw = raw
        self._onnx = _onnx

    @classmethod
    def load(cls, run_dir: PathLike, checkpoint: Optional[int] = None) -> Policy:
        """The policy of ``run_dir``'s checkpoint at step ``checkpoint`` (default: the newest)."""
        return cls(_sacsim.RawPolicy(os.fspath(run_dir), checkpoint))

    @classmethod
    def load_onnx(cls, path: PathLike) -> Policy:
        """The policy of an ONNX file written by ``export_onnx`` or ``sacsim export`` (needs
        ``onnxruntime``)."""
        p = os.fspath(path)
        if not os.path.isfile(p):
            raise FileNotFoundError(f"{p}: no such ONNX file")
        return cls(_onnx=_OnnxBackend(p))

    def __call__(self, obs: npt.ArrayLike) -> FloatArray:
        if self._onnx is not None:
            o = np.asarray(obs, dtype=np.float64)
            if o.ndim not in (1, 2) or o.shape[-1] != self._onnx.obs_dim:
                raise ValueError(
                    f"observations have shape {o.shape}: expected ({self._onnx.obs_dim},) or (rows, {self._onnx.obs_dim})"
                )
            return self._onnx.act(o)
        assert self._raw is not None
        return self._raw.act(np.ascontiguousarray(obs, dtype=np.float64))

    def export_onnx(self, path: PathLike) -> None:
        """Writes the deterministic policy as one ONNX graph: input ``obs`` (float32,
        ``[batch, obs_dim]``), output ``action`` (float32, ``[batch, act_dim]``, in the env's
        bounds), with the env id, the action bounds, the observation's names and the sacsim
        version in the model's metadata."""
        if self._onnx is not None:
            shutil.copyfile(self._onnx.path, os.fspath(path))
            return
        assert self._raw is not None
        self._raw.export_onnx(os.fspath(path))

    @property
    def weights(self) -> dict[str, npt.NDArray[np.float32]]:
        """The actor's arrays by their safetensors names (``actor.fc1.weight``, ...)."""
        if self._raw is None:
            raise ValueError(
                "weights: a policy loaded from ONNX keeps its weights in the graph; "
                "load the run folder with Policy.load for the checkpoint's tensors"
            )
        return dict(self._raw.tensors())

    @property
    def obs_dim(self) -> int:
        return self._onnx.obs_dim if self._onnx is not None else self._checked_raw().obs_dim

    @property
    def act_dim(self) -> int:
        return self._onnx.act_dim if self._onnx is not None else self._checked_raw().act_dim

    @property
    def action_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``(low, high)`` of the env's actions."""
        if self._onnx is not None:
            m = self._onnx.metadata
            return (
                np.asarray(json.loads(m["action_low"]), dtype=np.float64),
                np.asarray(json.loads(m["action_high"]), dtype=np.float64),
            )
        return self._checked_raw().action_bounds()

    @property
    def step(self) -> int:
        """Environment steps of the run when the checkpoint was saved."""
        if self._onnx is not None:
            return int(self._onnx.metadata.get("env_steps", "0"))
        return self._checked_raw().step

    @property
    def env_id(self) -> Optional[str]:
        if self._onnx is not None:
            return self._onnx.metadata.get("env_id")
        return self._checked_raw().env_id

    @property
    def variant(self) -> str:
        """The SAC variant it was trained with: ``sac`` or ``sac-v``."""
        if self._onnx is not None:
            return self._onnx.metadata["variant"]
        return self._checked_raw().variant

    def _checked_raw(self) -> _sacsim.RawPolicy:
        assert self._raw is not None
        return self._raw
