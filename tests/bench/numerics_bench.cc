// Benchmarks of the learner's numerics (issue 2): MLP forward+backward on a
// 5 000-sample batch (obs 17 -> 64 -> 64 -> 6, tanh), and the PPO policy
// gradient with K = 16 sub-batch statistics on 5 000 samples. The PyTorch
// reference of the same computations is tests/bench/numerics_torch.py;
// tests/bench/run_numerics.sh runs both and prints ratios.
#include <benchmark/benchmark.h>

#include <vector>

#include "common/gaussian_policy.h"
#include "common/mlp.h"
#include "common/ppo.h"

namespace shrinkrl {
namespace {

constexpr int kBatch = 5000, kObs = 17, kAct = 6;

RowMatrix<float> RandomRows(int rows, int cols, Rng& rng) {
  RowMatrix<float> m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = static_cast<float>(rng.Normal());
  return m;
}

// Arg blas: 1 = large products through OpenBLAS, 0 = Eigen only.
void BM_MlpForwardBackward(benchmark::State& state) {
  SetBlasEnabled(state.range(0) != 0);
  Rng rng(0);
  Mlp<float> net({kObs, 64, 64, kAct}, Activation::kTanh);
  net.OrthogonalInit(rng, 1.41421356, 0.01);
  const RowMatrix<float> x = RandomRows(kBatch, kObs, rng);
  const RowMatrix<float> dy = RandomRows(kBatch, kAct, rng);
  Mlp<float>::Workspace ws;
  Vector<float> grad(net.num_params());
  for (auto _ : state) {
    net.Forward(x, &ws);
    grad.setZero();
    net.Backward(&ws, 0, kBatch, dy, grad);
    benchmark::DoNotOptimize(grad.data());
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
  SetBlasEnabled(true);
}
BENCHMARK(BM_MlpForwardBackward)
    ->ArgName("blas")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);

// Args: K, batch rows (25 000: the PPO-MBS target's imaginary batch, K = 1).
void BM_PpoGradientWithSubBatchStats(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const int kBatch = static_cast<int>(state.range(1));
  Rng rng(1);
  GaussianPolicy<float> policy(kObs, kAct);
  policy.Init(rng);
  PpoBatch<float> batch;
  batch.obs = RandomRows(kBatch, kObs, rng);
  Mlp<float>::Workspace ws;
  policy.Mean(batch.obs, &ws);
  policy.Sample(ws.output(), rng, &batch.actions);
  batch.old_log_prob = policy.LogProb(ws.output(), batch.actions);
  batch.advantages = RandomRows(kBatch, 1, rng).col(0);
  PpoWorkspace<float> workspace;
  for (auto _ : state) {
    const PolicyGradientStats stats =
        PpoPolicyGradient(policy, batch, PpoOptions{}, k, &workspace);
    benchmark::DoNotOptimize(stats.variance.data());
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_PpoGradientWithSubBatchStats)
    ->ArgNames({"k", "n"})
    ->Args({1, 5000})
    ->Args({16, 5000})
    ->Args({1, 25000})
    ->Args({1, 1000})
    ->Args({1, 2500})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace shrinkrl

BENCHMARK_MAIN();
