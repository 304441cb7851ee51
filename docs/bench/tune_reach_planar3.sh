#!/bin/bash
# A tuned reach-planar3 study and its best config against the shipped preset, written to
# docs/bench/tune_reach_planar3.txt and docs/bench/tune_reach_planar3/ (report.csv, seeds.csv and
# the plots). The study: TRIALS trials of SEEDS seeds and STEPS steps each (assets/tune/reach.toml,
# TPE seeded 0, median pruner, 10 evaluations of 5 episodes, 2 threads shared by the seeds);
# then the best trial's config and the preset train 3 fresh seeds (10, 11, 12) for the same
# steps, and each final policy is evaluated over 100 episodes.
# Needs the Python test venv that `cargo test --release --test python` builds; PYTHON names another.
# Usage: TRIALS=20 SEEDS=2 STEPS=50000 bash docs/bench/tune_reach_planar3.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-target/tmp/python-venv/bin/python}
SACSIM=${SACSIM:-target/release/sacsim}
TRIALS=${TRIALS:-20}
SEEDS=${SEEDS:-2}
STEPS=${STEPS:-50000}
dir=target/tmp/tune-reach
rm -rf "$dir"
mkdir -p "$dir" docs/bench/tune_reach_planar3
out=docs/bench/tune_reach_planar3.txt
start=$(date +%s)
{
echo "# TRIALS=$TRIALS SEEDS=$SEEDS STEPS=$STEPS bash docs/bench/tune_reach_planar3.sh on $(git rev-parse --short HEAD), $(date -u '+%F %H:%M')"
"$PYTHON" -m sacsim.tune --env reach-planar3 --space assets/tune/reach.toml --study-name planar3 \
    --trials "$TRIALS" --steps "$STEPS" --seeds-per-trial "$SEEDS" --seed 0 --pruner median \
    --n-evaluations 10 --eval-episodes 5 --threads 2 --out "$dir/study"
echo "study: $(( $(date +%s) - start )) s"
"$PYTHON" -m sacsim.tune best --study-name planar3 --storage "$dir/study/study.log" --out "$dir/best.toml"
"$PYTHON" -m sacsim.tune report --study-name planar3 --storage "$dir/study/study.log" --out docs/bench/tune_reach_planar3
cp "$dir/best.toml" docs/bench/tune_reach_planar3/best.toml
for seed in 10 11 12; do
    "$SACSIM" train --config "$dir/best.toml" --seed $seed --out "$dir/best-$seed" --threads 1 --quiet > /dev/null &
    "$SACSIM" train --env reach-planar3 --steps "$STEPS" --seed $seed --out "$dir/preset-$seed" --threads 1 --quiet > /dev/null &
    wait
    for which in best preset; do
        "$SACSIM" eval "$dir/$which-$seed" --episodes 100 --json | "$PYTHON" -c \
            "import json,sys; r=json.load(sys.stdin); print(f'$which config, seed $seed, $STEPS steps: success {100*r[\"success_rate\"]:.0f}% over 100 episodes, mean return {r[\"mean_return\"]:.3f}')"
    done
done
echo "total: $(( $(date +%s) - start )) s"
} 2>&1 | tee "$out"
