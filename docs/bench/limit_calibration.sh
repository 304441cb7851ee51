#!/usr/bin/env bash
# Calibrates the Reacher elbow's soft limit (solref of <sacsim:soft_limit> in reacher.urdf) on the
# 15 recorded MuJoCo cases that press the limit: worst mean fingertip error and worst return
# error of those cases at the default 6 substeps, over a grid of time constants and damping
# ratios (solimp stays MuJoCo's default 0.9 0.95 0.001 0.5 2).
# Usage: bash docs/bench/limit_calibration.sh > docs/bench/limit_calibration.txt
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
bin=target/release/sacsim
echo "MuJoCo's own values (solref 0.02 1), integrated by sacsim:"
"$bin" bench fidelity --substeps 6 --repeats 1 --solref 0.02,1 | tail -1
echo
echo "worst mean error (mm) / worst return error (%) of the 15 limit cases, 6 substeps"
dampratios="0.6 0.65 0.7 0.75 0.8 0.85 0.9 1.0"
printf '%-8s' "tc\\dr"
for dr in $dampratios; do printf '%13s' "$dr"; done
echo
for tc in 0.02 0.021 0.0215 0.022 0.0225 0.023 0.024 0.025; do
  printf '%-8s' "$tc"
  for dr in $dampratios; do
    "$bin" bench fidelity --substeps 6 --repeats 1 --solref "$tc,$dr" --json | tail -1 |
      python3 -c 'import json,sys; j=json.load(sys.stdin); print("%6.1f/%5.2f" % (j["limit_worst_mean_mm"], j["limit_worst_return_pct"]), end="")' |
      xargs -0 printf '%13s'
  done
  echo
done
echo
echo "the shipped value, reacher.urdf (solref 0.0225 0.8), at every substep setting:"
for n in 2 4 6 8 12 16; do "$bin" bench fidelity --substeps "$n" --repeats 1 | tail -1; done
