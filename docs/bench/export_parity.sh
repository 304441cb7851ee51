#!/bin/bash
# The figures of the README's "Use the policy elsewhere", written to docs/bench/export_parity.txt:
# how far onnxruntime on the exported ONNX model and examples/safetensors-policy are from
# sacsim's own Policy. Needs the Python test venv that `cargo test --release --test python`
# builds (target/tmp/python-venv, with the package, onnx and onnxruntime); PYTHON names another.
# Usage: bash docs/bench/export_parity.sh   (about 2 minutes)
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-target/tmp/python-venv/bin/python}
cargo build --release --quiet
{
    echo "# bash docs/bench/export_parity.sh on $(git rev-parse --short HEAD), $(date -u +%F)"
    echo "## onnxruntime $("$PYTHON" -c 'import onnxruntime; print(onnxruntime.__version__)') vs sacsim.Policy (every registered env, sac and sac-v, 3 checkpoints, 2,000 observations)"
    SACSIM_BIN=target/release/sacsim "$PYTHON" -m pytest -q -s -p no:cacheprovider \
        crates/python/tests/test_export.py -k same_actions 2>&1 | grep -E "worst|passed|failed"
    echo "## examples/safetensors-policy vs Policy::act (pendulum, reacher, reach-arm7, sac and sac-v, 3 checkpoints, 1,000 observations)"
    cargo test --release --quiet -p safetensors-policy -- --nocapture 2>&1 | grep -E "worst|test result: .* 2 passed"
} | tee docs/bench/export_parity.txt
