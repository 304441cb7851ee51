#!/usr/bin/env bash
# Instructions (valgrind callgrind: a count, repeatable whatever else the machine does) of the
# same fixed work, the 24 recorded Reacher cases through `sacsim rollout`, on OLD (a build of
# b96a3ab, before contacts) and NEW (this build), both engines; and whether their outputs are
# the same bytes.
#   OLD=/tmp/sacsim-old NEW=target/release/sacsim bash docs/bench/reacher_contacts_instructions.sh
set -euo pipefail
OLD=${OLD:?a build of b96a3ab}
NEW=${NEW:-target/release/sacsim}
CASES=crates/envs/tests/data/reacher_v5_mujoco.json
for e in rapier chain; do
  for which in OLD NEW; do
    bin=${!which}
    n=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" rollout --env reacher --engine "$e" --cases "$CASES" 2>&1 >"/tmp/rollout_${which}_$e.json" | sed -n 's/.*Collected : //p')
    echo "$e $which instructions $n md5 $(md5sum < "/tmp/rollout_${which}_$e.json" | cut -c1-32)"
  done
done
