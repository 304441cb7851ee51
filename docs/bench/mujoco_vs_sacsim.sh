#!/bin/bash
# MuJoCo beside sacsim's Reacher in one session, alternating: docs/bench/mujoco_steps.py (Gymnasium's
# Reacher-v5, one MjData from Python and in C via mujoco.rollout, and mujoco.batch), then
# `sacsim bench envs --env reacher` on rapier (the default) and on the chain engine, ROUNDS times.
# Usage: PYTHON=python-with-gymnasium[mujoco] bash docs/bench/mujoco_vs_sacsim.sh > LOG
set -euo pipefail
PYTHON=${PYTHON:-python3}
SACSIM=${SACSIM:-target/release/sacsim}
ROUNDS=${ROUNDS:-3}
date
for r in $(seq 1 "$ROUNDS"); do
  echo "## round $r mujoco"
  "$PYTHON" docs/bench/mujoco_steps.py 2 3
  echo "## round $r sacsim reacher rapier"
  "$SACSIM" bench envs --env reacher --json --repeats 5
  echo "## round $r sacsim reacher chain"
  "$SACSIM" bench envs --env reacher --set env.engine=chain --json --repeats 5
done
date
