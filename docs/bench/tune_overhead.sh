#!/bin/bash
# The figures of sacsim.tune's overhead and of two workers against one, written to
# docs/bench/tune_overhead.txt: one worker runs 8 trials of 5,000 Pendulum steps (the shipped
# space, random sampler seeded 0, no pruner, threads 1); its wall clock against the sum of the
# trials' own training time (each trial's sacsim.train calls); then two workers (threads 1 each)
# run the same 8 trials (the random sampler draws by trial number, so the values are the same)
# into one study on a journal file. Needs the Python test venv that
# `cargo test --release --test python` builds (target/tmp/python-venv); PYTHON names another.
# Usage: bash docs/bench/tune_overhead.sh   (a few minutes)
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-target/tmp/python-venv/bin/python}
dir=target/tmp/tune-bench
rm -rf "$dir"
mkdir -p "$dir"
args=(--env pendulum --space assets/tune/sac.toml --steps 5000 --seeds-per-trial 1 --sampler random --seed 0
      --pruner none --n-evaluations 5 --eval-episodes 5 --threads 1)
now() { "$PYTHON" -c 'import time; print(time.perf_counter())'; }
t0=$(now)
"$PYTHON" -m sacsim.tune "${args[@]}" --study-name one --trials 8 --out "$dir/one" > "$dir/one.txt"
t1=$(now)
"$PYTHON" -m sacsim.tune "${args[@]}" --study-name two --trials 8 --max-total-trials 8 --storage "$dir/two.log" --out "$dir/two" > "$dir/two-a.txt" &
a=$!
"$PYTHON" -m sacsim.tune "${args[@]}" --study-name two --trials 8 --max-total-trials 8 --storage "$dir/two.log" --out "$dir/two" > "$dir/two-b.txt" &
b=$!
wait $a $b
t2=$(now)
"$PYTHON" - "$dir" "$t0" "$t1" "$t2" <<'PY' | tee docs/bench/tune_overhead.txt
import subprocess, sys
import optuna
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend
d, t0, t1, t2 = sys.argv[1], *map(float, sys.argv[2:])
load = lambda name, f: optuna.load_study(study_name=name, storage=JournalStorage(JournalFileBackend(f)))
one, two = load("one", f"{d}/one/study.log"), load("two", f"{d}/two.log")
rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
print(f"# bash docs/bench/tune_overhead.sh on {rev}: 8 trials of 5,000 Pendulum steps, assets/tune/sac.toml, random sampler seed 0, threads 1")
train = sum(t.user_attrs["train_wall_seconds"] for t in one.trials)
wall1 = t1 - t0
print(f"one worker: {len(one.trials)} trials, command wall clock {wall1:.2f} s, the trials' own training {train:.2f} s: "
      f"overhead {100 * (wall1 - train) / train:.2f}% (process start, imports, Optuna's storage and sampling)")
for t in one.trials:
    print(f"  trial {t.number}: {t.state.name} value {t.value} train {t.user_attrs['train_wall_seconds']:.2f} s params {t.params}")
wall2 = t2 - t1
print(f"two workers on 2 cores: {len(two.trials)} trials in {wall2:.2f} s; against one worker: {wall2 / wall1:.3f}x the wall clock")
by_worker = {}
for t in two.trials:
    by_worker.setdefault(t.user_attrs["worker"], []).append(t.number)
print(f"  trials by worker: {sorted(by_worker.values())}")
same = [a.params == b.params for a, b in zip(one.trials, two.trials)]
print(f"  the same values as the one-worker study, trial by trial: {sum(same)}/{len(same)}")
PY
