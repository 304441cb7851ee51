#!/usr/bin/env bash
# Wall clock of the default `sacsim train` (Pendulum, 20,000 steps, 2 threads) for each binary
# given, alternating N rounds: docs/bench/train_default.sh N BINARY...
N=$1; shift
for i in $(seq "$N"); do
  for b in "$@"; do
    out=$(mktemp -d)/run
    s=$(date +%s.%N)
    "$b" train --out "$out" > "$out.log" 2>&1 || { echo "$b failed: $(tail -1 "$out.log")"; exit 1; }
    e=$(date +%s.%N)
    printf '%s train: %.1f s; %s\n' "$b" "$(echo "$e - $s" | bc)" "$(grep -o 'final deterministic eval .*' "$out.log")"
    rm -rf "$(dirname "$out")"
  done
done
