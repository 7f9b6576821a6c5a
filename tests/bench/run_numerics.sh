#!/usr/bin/env bash
# Runs the numerics benchmarks (learner and dynamics model) and their PyTorch
# reference in the same run, on
# one core each, and prints ms/iteration side by side with the ratio
# (PyTorch time / shrinkrl time: > 1 means shrinkrl is faster).
#
#   tests/bench/run_numerics.sh [BUILD_DIR]   (needs deploy/install-deps.sh bench)
set -euo pipefail
build=${1:-build}
bench="$build/tests/bench_numerics_bench"
[ -x "$bench" ] || { echo "missing $bench: build first" >&2; exit 1; }
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
ours=$(taskset -c 0 "$bench" --benchmark_format=csv --benchmark_min_time=2 2>/dev/null
  taskset -c 0 "$build/tests/bench_model_server_bench" --benchmark_filter=BM_DynamicsTrainStep \
    --benchmark_format=csv --benchmark_min_time=2 2>/dev/null | tail -n +2)
# The CSV columns: name,iterations,real_time,cpu_time,time_unit,...
ms() { echo "$ours" | awk -F, -v n="\"$1\"" '$1 == n {print $3}'; }
# OpenBLAS variables set on some machines slow current PyTorch; unset here only.
theirs=$(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE taskset -c 0 /usr/bin/python3 \
  "$(dirname "$0")/numerics_torch.py")
echo "$theirs" | head -1
ref() { echo "$theirs" | awk -v n="$1" '$1 == n {print $2}'; }
printf '%-34s %12s %12s %8s\n' case shrinkrl_ms torch_ms ratio
row() {
  local a b
  a=$(ms "$1"); b=$(ref "$2")
  printf '%-34s %12.3f %12.3f %8.2f\n' "$2" "$a" "$b" "$(echo "$b / $a" | bc -l)"
}
row BM_MlpForwardBackward mlp_forward_backward
row BM_PpoGradientWithSubBatchStats/1 ppo_gradient_k1
row BM_PpoGradientWithSubBatchStats/16 ppo_gradient_k16
row BM_DynamicsTrainStep dynamics_train_step
