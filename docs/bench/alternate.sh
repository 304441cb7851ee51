#!/usr/bin/env bash
# Alternates update-loop binaries N times with the same arguments and prints, per binary, the
# minimum and median of their "ms per update" figures:
#   docs/bench/alternate.sh N "UPDATES THREADS HIDDEN OBS ACT" BINARY...
# (BINARY: the update_loop example of this build, or first_release_update_loop.rs built in a
# worktree of c99681d, the code before the update-speed work.)
N=$1; ARGS=$2; shift 2
declare -A R
for i in $(seq "$N"); do for b in "$@"; do R[$b]+="$($b $ARGS | grep "ms per update" | sed "s/.*: \([0-9.]*\) ms per update.*/\1/") "; done; done
for b in "$@"; do echo "$b $ARGS: $(echo ${R[$b]} | tr ' ' '\n' | sort -n | awk '{a[NR]=$1} END {printf "min %.3f median %.3f (n=%d)", a[1], a[int((NR+1)/2)], NR}')"; done
