#!/usr/bin/env bash
# A Stage-2 forward + backward at the paper preset's shapes on a CUDA GPU (random weights, bf16 autocast, batch 4):
# seconds per step, peak torch.cuda.max_memory_allocated and the card's name, as a markdown table.
#
#   experiments/benchmarks/gpu.sh                                   # from anywhere; arguments go to gpu_step.py
#   experiments/benchmarks/gpu.sh --write docs/benchmarks.md --repeats 10
#
# Exits 1 with a message when no CUDA device is available. PY picks the interpreter (default: the repo's venv).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
if ! "$PY" -c "import sys, torch; sys.exit(not torch.cuda.is_available())"; then
    echo "gpu.sh: no CUDA device available to $PY (torch.cuda.is_available() is False); run it on a machine with" \
        "an NVIDIA GPU. Without one, 'experiments/benchmarks/gpu_step.py --device meta' checks that the model builds." >&2
    exit 1
fi
exec "$PY" experiments/benchmarks/gpu_step.py "$@"
