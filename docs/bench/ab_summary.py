"""Medians per figure of an alternating OLD/NEW `sacsim bench envs --json` log, and the
per-round NEW/OLD ratios: python3 docs/bench/ab_summary.py LOG."""

import collections
import json
import re
import statistics
import sys

d = collections.defaultdict(list)
cur = None
for line in open(sys.argv[1]):
    m = re.match(r"## run (\d+) (\w+) (\S+)", line)
    if m:
        cur = (m.group(2), m.group(3))
        continue
    line = line.strip()
    if line.startswith("{"):
        j = json.loads(line)
        key = (cur[1], j.get("mode"), j.get("num_envs"), j.get("threads"))
        d[(cur[0],) + key].append(j["steps_per_sec"])
rows = sorted({k[1:] for k in d}, key=lambda r: (r[0], r[1] != "single", r[2] or 0, r[3]))
print(f"{'env':10} {'mode':6} {'copies':>6} {'thr':>3} {'OLD med':>11} {'NEW med':>11} {'ratio':>6}  per-round NEW/OLD")
for r in rows:
    o, n = d[("OLD",) + r], d[("NEW",) + r]
    per = " ".join(f"{b / a:.2f}" for a, b in zip(o, n))
    ratio = statistics.median(n) / statistics.median(o)
    print(f"{r[0]:10} {r[1]:6} {str(r[2]):>6} {r[3]:>3} {statistics.median(o):11.0f} {statistics.median(n):11.0f} {ratio:6.3f}  {per}")
