#!/bin/bash
# Alternating A/B of `sacsim bench envs` between two builds on the same machine in one session:
# OLD and NEW are sacsim binaries, ROUNDS rounds (default 5), each round every env on OLD then NEW.
# Usage: OLD=path/to/old/sacsim NEW=target/release/sacsim bash docs/bench/vec_ab.sh > LOG
# Summary: python3 docs/bench/ab_summary.py LOG
set -euo pipefail
ROUNDS=${ROUNDS:-5}
REPEATS=${REPEATS:-7}
date
for r in $(seq 1 "$ROUNDS"); do
  for which in OLD NEW; do
    bin=${!which}
    echo "## run $r $which pendulum"
    "$bin" bench envs --env pendulum --json --repeats "$REPEATS"
    echo "## run $r $which reacher-rapier"
    "$bin" bench envs --env reacher --set env.engine=rapier --json --repeats "$REPEATS"
    echo "## run $r $which reacher-chain"
    "$bin" bench envs --env reacher --set env.engine=chain --json --repeats "$REPEATS"
  done
done
date
