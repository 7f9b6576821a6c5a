#include "common/ppo.h"

#include <cmath>
#include <vector>

#include "common/fork_join_pool.h"
#include "gtest/gtest.h"
#include "tests/support/finite_difference.h"

namespace shrinkrl {
namespace {

using Matrix = RowMatrix<double>;
using Vec = Vector<double>;

struct Fixture {
  GaussianPolicy<double> policy{5, 2, {8, 8}};
  PpoBatch<double> batch;
};

// A batch recorded under `policy` (so every ratio is 1), then the policy's
// parameters moved by `shift` standard normal steps to open ratios up.
Fixture MakeFixture(int n, double shift, uint64_t seed) {
  Rng rng(seed);
  Fixture f;
  f.policy.Init(rng);
  f.policy.log_std() << -0.3, 0.2;
  f.batch.obs.resize(n, 5);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 5; ++j) f.batch.obs(i, j) = rng.Normal();
  Mlp<double>::Workspace ws;
  f.policy.Mean(f.batch.obs, &ws);
  f.policy.Sample(ws.output(), rng, &f.batch.actions);
  f.batch.old_log_prob = f.policy.LogProb(ws.output(), f.batch.actions);
  std::vector<double> adv(n);
  for (double& a : adv) a = rng.Normal();
  NormalizeAdvantages(adv);
  f.batch.advantages = Eigen::Map<Vec>(adv.data(), n);
  Vec flat = f.policy.FlatParams();
  for (int i = 0; i < flat.size(); ++i) flat(i) += shift * rng.Normal();
  f.policy.SetFlatParams(flat);
  return f;
}

Eigen::VectorXd NumericPolicyGradient(Fixture& f, const PpoOptions& options) {
  Eigen::VectorXd flat = f.policy.FlatParams();
  GaussianPolicy<double> probe = f.policy;
  return testing::NumericGradient(
      [&] {
        probe.SetFlatParams(flat);
        return PpoPolicyLoss(probe, f.batch, options);
      },
      flat);
}

// Sub-batches spread over a pool's workers in any order reduce to
// PpoPolicyGradient's result bit for bit: gradient, variance, null and the
// per-row statistics.
TEST(PpoTest, PolicyGradientTasksOnAPoolEqualOneThreadBitForBit) {
  Fixture f = MakeFixture(3000, 0.05, 9);
  const PpoOptions options;
  const PolicyGradientStats serial =
      PpoPolicyGradient(f.policy, f.batch, options, 16);
  ForkJoinPool pool(3);
  std::vector<PpoWorkspace<double>> workspaces(pool.size());
  for (int repeat = 0; repeat < 3; ++repeat) {
    PolicyGradientTasks<double> tasks(f.policy, f.batch, options, 16,
                                      workspaces);
    ASSERT_EQ(tasks.num_subbatches(), 16);
    pool.Run(16, [&](int j, int worker) { tasks.RunSubBatch(j, worker); });
    const PolicyGradientStats spread = tasks.Finish();
    EXPECT_TRUE((spread.gradient.array() == serial.gradient.array()).all());
    EXPECT_TRUE((spread.variance.array() == serial.variance.array()).all());
    ASSERT_TRUE(spread.null_ell && serial.null_ell);
    EXPECT_EQ(*spread.null_ell, *serial.null_ell);
    EXPECT_EQ(spread.loss, serial.loss);
    EXPECT_EQ(spread.approx_kl, serial.approx_kl);
    EXPECT_EQ(spread.clip_fraction, serial.clip_fraction);
    EXPECT_EQ(spread.max_ratio_deviation, serial.max_ratio_deviation);
  }
}

TEST(PpoTest, ClippedLossGradientMatchesFiniteDifferencesInsideClipRegion) {
  Fixture f = MakeFixture(64, 0.003, 1);
  const PpoOptions options;
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, options, 4);
  ASSERT_EQ(stats.clip_fraction, 0.0);  // Precondition: nothing clipped.
  ASSERT_GT(stats.max_ratio_deviation, 1e-4);
  EXPECT_LT(
      testing::RelativeError(stats.gradient, NumericPolicyGradient(f, options)),
      1e-5);
}

TEST(PpoTest, ClippedLossGradientMatchesFiniteDifferencesOutsideClipRegion) {
  Fixture f = MakeFixture(64, 0.15, 2);
  const PpoOptions options;
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, options, 4);
  ASSERT_GT(stats.clip_fraction, 0.2);  // Precondition: many samples clipped.
  EXPECT_LT(
      testing::RelativeError(stats.gradient, NumericPolicyGradient(f, options)),
      1e-5);
}

// Sub-batches longer than a row block go through the networks in pieces
// (kPpoRowBlock); the gradient and the loss are still those of the whole
// batch (PpoPolicyLoss takes one pass over every row).
TEST(PpoTest, SubBatchesOfSeveralRowBlocksGiveTheWholeBatchGradient) {
  const int n = 2 * kPpoRowBlock + 500;  // K = 2: each half spans 2 blocks.
  Fixture f = MakeFixture(n, 0.15, 10);
  const PpoOptions options;
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, options, 2);
  ASSERT_GT(stats.clip_fraction, 0.2);
  EXPECT_NEAR(stats.loss, PpoPolicyLoss(f.policy, f.batch, options), 1e-12);
  EXPECT_LT(
      testing::RelativeError(stats.gradient, NumericPolicyGradient(f, options)),
      1e-5);
}

TEST(PpoTest, AtTheBehaviourPolicyEveryRatioIsOneAndNothingIsClipped) {
  Fixture f = MakeFixture(100, 0.0, 3);
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, PpoOptions{}, 16);
  EXPECT_LT(stats.max_ratio_deviation, 1e-12);
  EXPECT_EQ(stats.clip_fraction, 0.0);
  EXPECT_NEAR(stats.approx_kl, 0.0, 1e-15);
  // With advantages normalized to mean 0, the loss -mean(r A) is 0.
  EXPECT_NEAR(stats.loss, 0.0, 1e-12);
}

TEST(PpoTest, SubBatchGradientsAverageExactlyToTheFullBatchGradient) {
  Fixture f = MakeFixture(103, 0.05, 4);  // 103 rows: unequal sub-batches.
  const PolicyGradientStats full =
      PpoPolicyGradient(f.policy, f.batch, PpoOptions{}, 1);
  const PolicyGradientStats split =
      PpoPolicyGradient(f.policy, f.batch, PpoOptions{}, 16);
  EXPECT_EQ(split.num_subbatches, 16);
  EXPECT_LT((full.gradient - split.gradient).norm(),
            1e-12 * full.gradient.norm());
}

TEST(PpoTest, VarianceIsTheSampleVarianceOfWeightedSubBatchGradientsOverK) {
  const int n = 50, k = 4;
  Fixture f = MakeFixture(n, 0.05, 5);
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, PpoOptions{}, k);
  // Recompute each piece's gradient on its own and weight it by K n_k / N.
  const std::vector<int> bounds = SubBatchBounds(n, k);
  std::vector<Eigen::VectorXd> pieces;
  for (int j = 0; j < k; ++j) {
    const int begin = bounds[j], rows = bounds[j + 1] - begin;
    PpoBatch<double> sub;
    sub.obs = f.batch.obs.middleRows(begin, rows);
    sub.actions = f.batch.actions.middleRows(begin, rows);
    sub.old_log_prob = f.batch.old_log_prob.segment(begin, rows);
    sub.advantages = f.batch.advantages.segment(begin, rows);
    pieces.push_back(
        PpoPolicyGradient(f.policy, sub, PpoOptions{}, 1).gradient *
        (static_cast<double>(k) * rows / n));
  }
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(stats.gradient.size());
  for (const auto& g : pieces) mean += g / k;
  Eigen::VectorXd var = Eigen::VectorXd::Zero(mean.size());
  for (const auto& g : pieces) var += (g - mean).cwiseAbs2() / (k - 1);
  var /= k;
  EXPECT_LT((stats.gradient - mean).norm(), 1e-12 * mean.norm());
  EXPECT_LT((stats.variance - var).norm(), 1e-9 * var.norm());
}

TEST(PpoTest, SubBatchBoundsUseFewerPiecesForTinyBatches) {
  EXPECT_EQ(SubBatchBounds(3, 16), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(SubBatchBounds(10, 4), (std::vector<int>{0, 2, 5, 7, 10}));
}

TEST(PpoTest, ValueLossGradientMatchesFiniteDifferences) {
  Rng rng(6);
  Mlp<double> value({5, 8, 8, 1}, Activation::kTanh);
  value.OrthogonalInit(rng, std::sqrt(2.0), 1.0);
  Matrix obs(20, 5);
  Vec returns(20);
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 5; ++j) obs(i, j) = rng.Normal();
    returns(i) = 2.0 * rng.Normal();
  }
  const ValueLoss result = ValueLossAndGradient(value, obs, returns);
  Eigen::VectorXd& params = value.params();
  const Eigen::VectorXd numeric = testing::NumericGradient(
      [&] { return ValueLossAndGradient(value, obs, returns).loss; }, params);
  EXPECT_LT(testing::RelativeError(result.gradient, numeric), 1e-5);
}

TEST(PpoTest, EntropyBonusGradientMatchesFiniteDifferences) {
  Fixture f = MakeFixture(4, 0.0, 7);
  const double coef = 0.01;
  Eigen::VectorXd flat = f.policy.FlatParams();
  GaussianPolicy<double> probe = f.policy;
  const Eigen::VectorXd numeric = testing::NumericGradient(
      [&] {
        probe.SetFlatParams(flat);
        return -coef * probe.Entropy();
      },
      flat);
  EXPECT_LT((EntropyBonusGradient(f.policy, coef) - numeric).norm(), 1e-9);
}

TEST(PpoTest, UnclippedSurrogateGradientMatchesFiniteDifferences) {
  Fixture f = MakeFixture(64, 0.15, 8);  // Far outside the clip range.
  const PpoOptions options{.clipped = false};
  const PolicyGradientStats stats =
      PpoPolicyGradient(f.policy, f.batch, options, 4);
  EXPECT_LT(
      testing::RelativeError(stats.gradient, NumericPolicyGradient(f, options)),
      1e-5);
}

TEST(PpoTest, KlPenaltyIsZeroAtTheBehaviourPolicyAndItsGradientMatchesFd) {
  Fixture f = MakeFixture(30, 0.0, 9);
  Mlp<double>::Workspace ws;
  f.policy.Mean(f.batch.obs, &ws);
  const Matrix old_mean = ws.output();
  const Vec old_log_std = f.policy.log_std();
  EXPECT_NEAR(KlPenaltyLossAndGradient(f.policy, f.batch.obs, old_mean,
                                       old_log_std, 2.0)
                  .kl,
              0.0, 1e-15);
  Eigen::VectorXd flat = f.policy.FlatParams();
  Rng rng(10);
  for (int i = 0; i < flat.size(); ++i) flat(i) += 0.1 * rng.Normal();
  f.policy.SetFlatParams(flat);
  const KlPenalty penalty = KlPenaltyLossAndGradient(
      f.policy, f.batch.obs, old_mean, old_log_std, 2.0);
  GaussianPolicy<double> probe = f.policy;
  const Eigen::VectorXd numeric = testing::NumericGradient(
      [&] {
        probe.SetFlatParams(flat);
        return 2.0 * KlPenaltyLossAndGradient(probe, f.batch.obs, old_mean,
                                              old_log_std, 2.0)
                         .kl;
      },
      flat);
  EXPECT_GT(penalty.kl, 0.0);
  EXPECT_LT(testing::RelativeError(penalty.gradient, numeric), 1e-5);
}

TEST(PpoTest, ClippedValueLossGradientMatchesFiniteDifferencesInBothBranches) {
  Rng rng(11);
  Mlp<double> value({5, 8, 1}, Activation::kTanh);
  value.OrthogonalInit(rng, std::sqrt(2.0), 1.0);
  const int n = 40;
  Matrix obs(n, 5);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 5; ++j) obs(i, j) = rng.Normal();
  Mlp<double>::Workspace ws;
  value.Forward(obs, &ws);
  // Old values off by up to +-0.5 against a clip of 0.2: some samples are
  // clipped, some not.
  Vec old_values(n), returns(n);
  for (int i = 0; i < n; ++i) {
    old_values(i) = ws.output()(i, 0) + 0.5 * rng.Uniform(-1, 1);
    returns(i) = rng.Normal();
  }
  const ValueLoss clipped =
      ValueLossAndGradient(value, obs, returns, &old_values, 0.2);
  const ValueLoss plain = ValueLossAndGradient(value, obs, returns);
  EXPECT_GT(clipped.loss, plain.loss);  // Some clipped terms won the max.
  Eigen::VectorXd& params = value.params();
  const Eigen::VectorXd numeric = testing::NumericGradient(
      [&] {
        return ValueLossAndGradient(value, obs, returns, &old_values, 0.2).loss;
      },
      params);
  EXPECT_LT(testing::RelativeError(clipped.gradient, numeric), 1e-5);
}

TEST(PpoTest, NormalizedAdvantagesHaveZeroMeanAndUnitStd) {
  std::vector<double> a{1.0, 2.0, 4.0, 8.0};
  NormalizeAdvantages(a);
  double mean = 0, sq = 0;
  for (double x : a) mean += x / 4;
  for (double x : a) sq += (x - mean) * (x - mean) / 3;
  EXPECT_NEAR(mean, 0.0, 1e-12);
  EXPECT_NEAR(sq, 1.0, 1e-6);
}

}  // namespace
}  // namespace shrinkrl
