#!/usr/bin/env bash
# The Pusher's cost per env step on its two contact models, alternated in one session:
# `sacsim bench envs --env pusher` with MuJoCo's soft contacts (the default) and with
# `--set env.contacts=rigid` (rapier's own), ROUNDS times.
#   bash docs/bench/pusher_contacts_ab.sh > docs/bench/pusher_contacts_ab.txt
set -euo pipefail
SACSIM=${SACSIM:-target/release/sacsim}
ROUNDS=${ROUNDS:-3}
echo "# bash docs/bench/pusher_contacts_ab.sh on $(git rev-parse --short HEAD), $(date -u)"
for r in $(seq 1 "$ROUNDS"); do
  for contacts in mujoco rigid; do
    echo "## round $r contacts=$contacts"
    "$SACSIM" bench envs --env pusher --json --repeats 5 --set "env.contacts=$contacts"
  done
done
date -u
