#!/usr/bin/env bash
# The GPU checks, as one prepared script for a lent device machine (at most ~8 minutes):
#   1. the CUDA tests (tests/test_cuda.py: a member is its single run; auto is bf16 there);
#   2. the group rate on CUDA, K = 10 and 60, fp32 and bf16 (benchmarks/train_speed.py);
#   3. the paper scale's estimated time at the measured rate (workflow/tools/study_cost.py).
# The device image has torch but neither mujoco nor gymnasium, and no network: carry their wheels,
# fetched here beforehand for its Python (3.12):
#   pip download --no-deps --python-version 3.12 --only-binary=:all: -d .gpu_wheels \
#       mujoco gymnasium farama-notifications cloudpickle glfw absl-py etils
# and run with carry [".gpu_wheels"] and command `bash benchmarks/gpu_check.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/gpu_check}
mkdir -p "$OUT"
PY=${PY:-python3}
if [ -d .gpu_wheels ]; then
  $PY -m pip install -q --no-index --no-deps .gpu_wheels/*.whl
fi
$PY -c "import torch, mujoco, gymnasium; print('torch', torch.__version__, torch.cuda.get_device_name())"
$PY -m pytest -q tests/test_cuda.py 2>&1 | tee "$OUT/cuda_tests.txt"
timeout 300 $PY benchmarks/train_speed.py --impls ours --members 10,60 --precisions fp32,bf16 \
  --steps 500 --reps 1 --json "$OUT/train_speed.json" 2>&1 | tee "$OUT/train_speed.txt"
RATE=$($PY -c "import json,sys; r=json.load(open('$OUT/train_speed.json')); print(max(v[0]['steps_per_second'] for v in r.values()))")
$PY workflow/tools/study_cost.py --scale paper --steps-per-second "$RATE" 2>&1 | tee "$OUT/study_cost.txt"
