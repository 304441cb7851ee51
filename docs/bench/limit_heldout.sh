#!/bin/bash
# Judges the rapier Reacher's elbow soft limit on recorded cases it was not fitted to, and writes
# docs/bench/limit_calibration_heldout.txt. Needs a release build (cargo build --release) and a
# Python with gymnasium[mujoco] (pip install "gymnasium[mujoco]==1.4.0"); PYTHON names it.
# Usage: bash docs/bench/limit_heldout.sh   (about 10 minutes on two cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-python3}
SACSIM=${SACSIM:-target/release/sacsim}
out=target/tmp/cases
mkdir -p "$out"
"$PYTHON" docs/bench/record_reacher_cases.py "$out/seed7_200.json" 200 7
"$PYTHON" docs/bench/record_reacher_cases.py "$out/seed2026_40.json" 40 2026
"$PYTHON" - "$out" <<'PY'
import json, sys
out = sys.argv[1]
shared = json.load(open("crates/envs/tests/data/reacher_v5_mujoco.json"))
a = json.load(open(f"{out}/seed7_200.json"))
b = json.load(open(f"{out}/seed2026_40.json"))
json.dump({"source": a["source"], "note": "fit set", "cases": shared["cases"] + a["cases"][:100]}, open(f"{out}/fit.json", "w"))
json.dump({"source": a["source"], "note": "judge set", "cases": a["cases"][100:] + b["cases"]}, open(f"{out}/judge.json", "w"))
PY
: > "$out/grid.txt"
for tc in 0.015 0.0175 0.02 0.0225 0.025 0.0275 0.03; do
  for dr in 0.6 0.7 0.8 0.9 1.0 1.1; do
    for set in fit judge; do
      echo "$set $tc $dr $("$SACSIM" bench fidelity --cases "$out/$set.json" --engine rapier --substeps 6 --repeats 1 --solref "$tc,$dr" --json | tail -1)" >> "$out/grid.txt"
    done
  done
done
"$PYTHON" - "$out/grid.txt" > docs/bench/limit_calibration_heldout.txt <<'PY'
import json, sys
print("""# The rapier Reacher's elbow soft limit (solref) judged on cases it was not fitted to.
# Cases: the 24 shared MuJoCo Reacher-v5 cases, and 240 new ones recorded from Gymnasium 1.4.0
# Reacher-v5 on MuJoCo by docs/bench/record_reacher_cases.py (seeds 7 and 2026).
# fit set   = the 24 shared cases + seed-7 cases 0-99        (124 cases)
# judge set = seed-7 cases 100-199 + the 40 seed-2026 cases  (140 cases)
# Each row: sacsim bench fidelity --cases SET.json --engine rapier --substeps 6 --solref TC,DR --json
# (last line): worst per-case mean fingertip error (mm) and worst return error (%) of the cases that
# press the elbow limit, and the worst mean error of the clear cases. Sorted by the fit set.
# Produced by: bash docs/bench/limit_heldout.sh
#
# solref        fit: limit mm  return %  clear mm | judge: limit mm  return %  clear mm""")
rows = {}
for line in open(sys.argv[1]):
    s, tc, dr, j = line.split(" ", 3)
    rows.setdefault((tc, dr), {})[s] = json.loads(j)
for (tc, dr), v in sorted(rows.items(), key=lambda kv: kv[1]["fit"]["limit_worst_mean_mm"]):
    f, g = v["fit"], v["judge"]
    print(f"{tc:>7} {dr:<4}  {f['limit_worst_mean_mm']:13.2f} {f['limit_worst_return_pct']:9.3f} {f['clear_worst_mean_mm']:9.2f} | "
          f"{g['limit_worst_mean_mm']:15.2f} {g['limit_worst_return_pct']:9.3f} {g['clear_worst_mean_mm']:9.2f}")
PY
echo "wrote docs/bench/limit_calibration_heldout.txt"
