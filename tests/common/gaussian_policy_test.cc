#include "common/gaussian_policy.h"

#include <cmath>
#include <numbers>

#include "gtest/gtest.h"
#include "tests/support/finite_difference.h"

namespace shrinkrl {
namespace {

using Matrix = RowMatrix<double>;
using Vec = Vector<double>;

GaussianPolicy<double> MakePolicy(Rng& rng) {
  GaussianPolicy<double> policy(4, 3, {8, 8});
  policy.Init(rng);
  for (int j = 0; j < 3; ++j) policy.log_std()(j) = 0.3 * rng.Normal();
  return policy;
}

Matrix RandomMatrix(int rows, int cols, Rng& rng, double scale = 1.0) {
  Matrix m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = scale * rng.Normal();
  return m;
}

TEST(GaussianPolicyTest, LogProbMatchesTheClosedFormDensity) {
  Rng rng(1);
  GaussianPolicy<double> policy(2, 2, {4});
  policy.log_std() << std::log(0.5), std::log(2.0);
  Matrix mean(1, 2), action(1, 2);
  mean << 0.1, -0.2;
  action << 0.6, 1.8;
  // N(0.6; 0.1, 0.5^2) * N(1.8; -0.2, 2^2).
  const double z0 = (0.6 - 0.1) / 0.5, z1 = (1.8 + 0.2) / 2.0;
  const double expected = -0.5 * (z0 * z0 + z1 * z1) - std::log(0.5) -
                          std::log(2.0) - std::log(2 * std::numbers::pi);
  EXPECT_NEAR(policy.LogProb(mean, action)(0), expected, 1e-12);
}

TEST(GaussianPolicyTest, LogProbGradientMatchesFiniteDifferences) {
  Rng rng(2);
  GaussianPolicy<double> policy = MakePolicy(rng);
  const Matrix obs = RandomMatrix(6, 4, rng);
  const Matrix actions = RandomMatrix(6, 3, rng);
  const Vec weights = RandomMatrix(6, 1, rng).col(0);
  auto objective = [&](const GaussianPolicy<double>& p) {
    Mlp<double>::Workspace ws;
    p.Mean(obs, &ws);
    return p.LogProb(ws.output(), actions).dot(weights);
  };
  Mlp<double>::Workspace ws;
  policy.Mean(obs, &ws);
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(policy.num_params());
  Matrix grad_mean;
  policy.LogProbBackward(ws.output(), actions, weights, &grad_mean,
                         grad.tail(3));
  policy.mean_net().Backward(&ws, 0, 6, grad_mean,
                             grad.head(policy.mean_net().num_params()));

  Eigen::VectorXd flat = policy.FlatParams();
  const Eigen::VectorXd numeric = testing::NumericGradient(
      [&] {
        GaussianPolicy<double> p = policy;
        p.SetFlatParams(flat);
        return objective(p);
      },
      flat);
  EXPECT_LT(testing::RelativeError(grad, numeric), 1e-5);
}

TEST(GaussianPolicyTest, EntropyMatchesTheClosedForm) {
  GaussianPolicy<double> policy(1, 2, {4});
  policy.log_std() << 0.2, -0.7;
  const double expected =
      0.2 - 0.7 + 2 * 0.5 * (1 + std::log(2 * std::numbers::pi));
  EXPECT_NEAR(policy.Entropy(), expected, 1e-12);
}

TEST(GaussianPolicyTest, KlIsZeroForTheSamePolicyAndMatchesTheClosedForm) {
  GaussianPolicy<double> policy(1, 1, {4});
  policy.log_std() << std::log(2.0);
  Matrix mean(2, 1);
  mean << 0.0, 1.0;
  Vec old_log_std(1);
  old_log_std << std::log(2.0);
  EXPECT_NEAR(policy.KlFrom(mean, old_log_std, mean)(0), 0.0, 1e-15);
  // KL(N(0, 1) || N(1, 4)) = log 2 + (1 + 1) / 8 - 1/2.
  Matrix old_mean(1, 1), new_mean(1, 1);
  old_mean << 0.0;
  new_mean << 1.0;
  old_log_std << 0.0;
  EXPECT_NEAR(policy.KlFrom(old_mean, old_log_std, new_mean)(0),
              std::log(2.0) + 2.0 / 8.0 - 0.5, 1e-12);
}

TEST(GaussianPolicyTest, SamplesHaveTheRequestedMeanAndStd) {
  Rng rng(3);
  GaussianPolicy<double> policy(1, 2, {4});
  policy.log_std() << std::log(0.5), std::log(3.0);
  const int n = 40000;
  Matrix mean(n, 2);
  mean.col(0).setConstant(1.0);
  mean.col(1).setConstant(-2.0);
  Matrix actions;
  policy.Sample(mean, rng, &actions);
  const Eigen::RowVectorXd m = actions.colwise().mean();
  const Eigen::RowVectorXd sd =
      ((actions.rowwise() - m).array().square().colwise().sum() / (n - 1))
          .sqrt();
  EXPECT_NEAR(m(0), 1.0, 5 * 0.5 / std::sqrt(n));
  EXPECT_NEAR(m(1), -2.0, 5 * 3.0 / std::sqrt(n));
  EXPECT_NEAR(sd(0), 0.5, 0.02);
  EXPECT_NEAR(sd(1), 3.0, 0.1);
}

TEST(GaussianPolicyTest, SameSeedGivesTheSameSamples) {
  GaussianPolicy<float> policy(3, 2);
  Rng init(4);
  policy.Init(init);
  RowMatrix<float> mean = RowMatrix<float>::Zero(5, 2);
  RowMatrix<float> a, b;
  Rng r1(9), r2(9);
  policy.Sample(mean, r1, &a);
  policy.Sample(mean, r2, &b);
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace shrinkrl
