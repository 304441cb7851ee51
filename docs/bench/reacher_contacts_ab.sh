#!/usr/bin/env bash
# The Reacher's speed with contacts in the engine: `sacsim bench envs --env reacher --json`,
# alternating OLD (a build of b96a3ab, the commit before contacts) and NEW (this build), ROUNDS
# rounds, same machine, same session. Summary: python3 docs/bench/ab_summary.py LOG
#   git worktree add /tmp/old b96a3ab && (cd /tmp/old && CARGO_TARGET_DIR=$PWD/../target-old cargo build --release)
#   OLD=/tmp/target-old/release/sacsim bash docs/bench/reacher_contacts_ab.sh > docs/bench/reacher_contacts_ab.txt
set -euo pipefail
OLD=${OLD:?a build of b96a3ab}
NEW=${NEW:-target/release/sacsim}
ROUNDS=${ROUNDS:-5}
echo "# OLD $("$OLD" --version 2>/dev/null || echo b96a3ab), NEW $(git rev-parse --short HEAD); $(nproc) cores; $(date)"
for r in $(seq 1 "$ROUNDS"); do
  for which in OLD NEW; do
    echo "## run $r $which reacher"
    bin=${!which}
    "$bin" bench envs --env reacher --json --repeats 5
  done
done
