#!/usr/bin/env bash
# Runs the numerics benchmarks (learner and dynamics model) and their PyTorch
# reference in the same run, on one core each, and prints ms/iteration side
# by side with the ratio (PyTorch time / shrinkrl time: > 1 means shrinkrl is
# faster). Cases with large products run twice, with OpenBLAS (blas:1, the
# build's default) and with Eigen only (blas:0); the dynamics step is also
# given as a share of the machine's sgemm rate (512^3 through OpenBLAS, one
# thread, checked against a double-precision product). The OpenBLAS kernel
# that ran is printed. Both sides run with OPENBLAS_CORETYPE and
# OPENBLAS_L2_SIZE unset, so OpenBLAS picks its kernel for this CPU (some
# machines set them globally, e.g. to Haswell, which keeps both off
# AVX-512); the library itself never sets or unsets them.
#
#   tests/bench/run_numerics.sh [BUILD_DIR]   (needs deploy/install-deps.sh bench)
set -euo pipefail
build=${1:-build}
bench="$build/tests/bench_numerics_bench"
[ -x "$bench" ] || { echo "missing $bench: build first" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
unset OPENBLAS_CORETYPE OPENBLAS_L2_SIZE
taskset -c 0 "$bench" --benchmark_format=json --benchmark_min_time=2 \
  > "$work/numerics.json" 2>/dev/null
taskset -c 0 "$build/tests/bench_model_server_bench" \
  --benchmark_filter='BM_DynamicsTrainStep|BM_Sgemm512|BM_Imagine/steps:25000/remote:0' \
  --benchmark_format=json --benchmark_min_time=2 > "$work/model.json" 2>/dev/null
taskset -c 0 /usr/bin/python3 \
  "$(dirname "$0")/numerics_torch.py" > "$work/torch.txt"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
ours, blas = {}, None
for f in ("numerics.json", "model.json"):
    data = json.load(open(f"{work}/{f}"))
    blas = data["context"].get("blas", blas)
    for b in data["benchmarks"]:
        ours[b["name"]] = b
torch_lines = open(f"{work}/torch.txt").read().split("\n")
print(torch_lines[0])
print(f"shrinkrl blas: {blas or 'none reported'}")
ref = dict(l.split()[:2] for l in torch_lines[1:] if len(l.split()) >= 2)
print(f"{'case':<44} {'shrinkrl_ms':>12} {'torch_ms':>10} {'ratio':>7}")
def row(name, case):
    if name not in ours:
        return
    ms, theirs = ours[name]["real_time"], float(ref[case])
    print(f"{case + ' (' + name.split('/', 1)[-1] + ')':<44} {ms:12.3f} {theirs:10.3f} {theirs / ms:7.2f}")
for blas_arg in ("blas:1", "blas:0"):
    row(f"BM_MlpForwardBackward/{blas_arg}", "mlp_forward_backward")
row("BM_PpoGradientWithSubBatchStats/k:1/n:5000", "ppo_gradient_k1")
row("BM_PpoGradientWithSubBatchStats/k:16/n:5000", "ppo_gradient_k16")
row("BM_PpoGradientWithSubBatchStats/k:1/n:25000", "ppo_gradient_k1_n25000")
for blas_arg in ("blas:1", "blas:0"):
    row(f"BM_DynamicsTrainStep/{blas_arg}", "dynamics_train_step")
# Imagine ends rollouts that fall, so it returns fewer steps than the
# PyTorch loop (which never terminates): compare steps per second.
imagine = "BM_Imagine/steps:25000/remote:0/real_time"
if imagine in ours:
    mine = ours[imagine]["items_per_second"]
    theirs = 25000 / float(ref["imagine_25000_h30"]) * 1e3
    print(f"imagine, horizon 30 (steps/s)                 {mine:12.0f} {theirs:10.0f} {mine / theirs:7.2f}")
peak = ours.get("BM_Sgemm512/blas:1", {}).get("GFLOPs")
eigen = ours.get("BM_Sgemm512/blas:0", {}).get("GFLOPs")
if peak:
    print(f"sgemm 512^3: OpenBLAS {peak:.1f} GFLOP/s, Eigen {eigen:.1f} GFLOP/s")
    for blas_arg in ("blas:1", "blas:0"):
        g = ours[f"BM_DynamicsTrainStep/{blas_arg}"]["GFLOPs"]
        print(f"dynamics train step ({blas_arg}): {g:.1f} GFLOP/s = {100 * g / peak:.0f} % of the OpenBLAS sgemm rate")
PY
