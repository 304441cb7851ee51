"""sacsim from Python: its environments as Gymnasium environments, vectorised stepping on the Rust
``VecEnv``, and the Soft Actor-Critic trainer and its policies.

>>> import sacsim, gymnasium
>>> env = sacsim.make("reach-arm7")                    # a gymnasium.Env
>>> env = gymnasium.make("sacsim/reach-arm7-v0")       # the same, through Gymnasium's registry
>>> venv = sacsim.make_vec("reacher", 64, threads=2)   # a gymnasium.vector.VectorEnv
>>> run_dir, final = sacsim.train(env="pendulum", steps=20_000, out="runs/p")
>>> policy = sacsim.Policy.load(run_dir)
>>> action = policy(env.reset(seed=0)[0])
>>> policy.export_onnx("pendulum.onnx")                # for onnxruntime, C++, ...

The modules: :mod:`sacsim.envs` (one env), :mod:`sacsim.vector` (the vectorised env),
:mod:`sacsim.train` (the trainer), :mod:`sacsim.policy` (trained policies, ONNX).
``python -m sacsim.bench`` is the benchmark, kept out of this import.
"""

from __future__ import annotations

import gymnasium

from ._sacsim import DivergedError, InternalError, derive_seed
from .envs import SacsimEnv, env_ids, make, make_from_file
from .policy import Policy
from .train import train
from .vector import SacsimVectorEnv, make_vec

__all__ = [
    "DivergedError",
    "InternalError",
    "Policy",
    "SacsimEnv",
    "SacsimVectorEnv",
    "derive_seed",
    "env_ids",
    "make",
    "make_from_file",
    "make_vec",
    "train",
]

__version__ = "0.1.0"


def _register_with_gymnasium() -> None:
    for env_id in env_ids():
        gym_id = f"sacsim/{env_id}-v0"
        if gym_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=gym_id,
            entry_point="sacsim.envs:SacsimEnv",
            kwargs={"env_id": env_id},
            vector_entry_point="sacsim.vector:SacsimVectorEnv",
            disable_env_checker=False,
        )


_register_with_gymnasium()
