"""Misuses mypy --strict must catch: the stubs give real types, not Any."""

from __future__ import annotations

import sacsim

dim: str = sacsim.Policy.load("runs/x").obs_dim
ids: int = sacsim.env_ids()
sacsim.train(env="pendulum", steps="many")
sacsim.make_vec("pendulum", num_envs="four")
