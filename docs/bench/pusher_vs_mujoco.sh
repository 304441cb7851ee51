#!/bin/bash
# MuJoCo's Pusher-v5 beside sacsim's pusher in one session, alternating: docs/bench/mujoco_steps.py
# (Gymnasium's Reacher-v5 and Pusher-v5; one MjData from Python and in C via mujoco.rollout, and
# mujoco.batch), then `sacsim bench envs --env pusher` (rapier, the env's default: one step of MuJoCo's Euler per 0.01 s physics step,
# 5 physics steps per env step), ROUNDS times.
# Usage: PYTHON=python-with-gymnasium[mujoco] bash docs/bench/pusher_vs_mujoco.sh > LOG
set -euo pipefail
PYTHON=${PYTHON:-python3}
SACSIM=${SACSIM:-target/release/sacsim}
ROUNDS=${ROUNDS:-3}
date
for r in $(seq 1 "$ROUNDS"); do
  echo "## round $r mujoco"
  "$PYTHON" docs/bench/mujoco_steps.py 2 3
  echo "## round $r sacsim pusher"
  "$SACSIM" bench envs --env pusher --json --repeats 5
done
date
