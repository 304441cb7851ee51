#!/usr/bin/env bash
# Where push-arm7's env step goes, in instructions (valgrind's counts: the shared machine's noise
# does not move them). Instructions per env step of push-arm7 and reach-arm7 are the difference of
# two runs of crates/envs/examples/step_count.rs (N = 500 and 1500 steps) over 1000; the inclusive
# share of rapier's multibody and contact functions comes from the 1500-step push-arm7 run.
# Usage: bash docs/bench/push_arm7_profile.sh > docs/bench/push_arm7_profile.txt
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -q -p sacsim-envs --example step_count
bin=target/release/examples/step_count
out=$(mktemp -d)
echo "# $(date -u), $(git rev-parse --short HEAD)"
count() { # env, env steps[, substeps] -> instructions of step_count's main
    local file="$out/$(IFS=-; echo "$*").out"
    valgrind --tool=callgrind --callgrind-out-file="$file" "$bin" "$@" >/dev/null 2>&1
    callgrind_annotate --inclusive=yes "$file" 2>/dev/null |
        awk '/step_count::main/ && !done {gsub(",", "", $1); print $1; done = 1}'
}
for env in push-arm7 reach-arm7; do
    a=$(count "$env" 500)
    b=$(count "$env" 1500)
    echo "$env: $(( (b - a) / 1000 )) instructions per env step ($a at 500 steps, $b at 1500)"
done
# push-arm7 at 2 substeps, the spec's value before it took 1.
a=$(count push-arm7 500 2)
b=$(count push-arm7 1500 2)
echo "push-arm7, substeps 2: $(( (b - a) / 1000 )) instructions per env step ($a at 500 steps, $b at 1500)"
echo "# push-arm7 (its spec's substeps), 1500 steps: inclusive instructions of rapier's parts (of step_count::main)"
callgrind_annotate --inclusive=yes "$out/push-arm7-1500.out" 2>/dev/null |
    grep -E "step_count::main|PhysicsWorld::step|Multibody::update_mass_matrix|quadform|Multibody::forward_kinematics|Multibody::update_acceleration|LU<T,D,D>::solve_mut|LU<T,R,C>::new|detect_collisions|NarrowPhase>::compute_contacts|JointGenericInternalConstraintBuilder::update|MultibodyJoint::velocity_constraints|solve::solve_pass|check_push" |
    sed -E 's/ \[[^]]*\]$//; s/\?\?\?://' | cut -c1-160
rm -rf "$out"
