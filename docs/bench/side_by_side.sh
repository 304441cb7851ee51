#!/usr/bin/env bash
# SAC update times of sacsim beside Stable-Baselines3 (PyTorch) and SBX (JAX), on this machine in
# one session: `sacsim bench sac`, then the peers' script, then `sacsim bench sac` again (so a
# change of the machine's load between them shows).
#
#   python3 -m venv peers-venv && peers-venv/bin/pip install "gymnasium[mujoco]" torch \
#       stable-baselines3 sbx-rl "jax[cpu]"
#   docs/bench/side_by_side.sh PEERS_SCRIPT [PYTHON] [SACSIM] > docs/bench/side_by_side.txt
#
# PEERS_SCRIPT is `peers_sac_update.py` (it fills a 5,000-transition buffer, then alternates per
# repeat: SB3 `train(gradient_steps=K)` on 2 threads and on 1, SBX K calls of one update, SBX one
# call of K updates; it prints medians and a JSON line). Compare as ratios within this output.
set -euo pipefail
peers=${1:?usage: side_by_side.sh PEERS_SCRIPT [PYTHON] [SACSIM]}
python=${2:-python3}
sacsim=${3:-target/release/sacsim}
reps=${REPS:-7}
k=${K:-100}
echo "== $(date -u +%FT%TZ) $(uname -srm); $(grep -m1 'model name' /proc/cpuinfo); $(nproc) cores"
echo "== sacsim $("$sacsim" --version), bench sac (before)"
"$sacsim" bench sac
echo "== peers: $python $peers $reps $k Pendulum-v1 Reacher-v5"
"$python" "$peers" "$reps" "$k" Pendulum-v1 Reacher-v5
echo "== sacsim bench sac (after)"
"$sacsim" bench sac
echo "== $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)"
