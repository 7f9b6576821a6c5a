#include "common/mlp.h"

#include "gtest/gtest.h"
#include "tests/support/finite_difference.h"

namespace shrinkrl {
namespace {

using Matrix = RowMatrix<double>;
using testing::NumericGradient;
using testing::RelativeError;

Matrix RandomMatrix(int rows, int cols, Rng& rng) {
  Matrix m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = rng.Normal();
  return m;
}

// Loss = sum(output .* weights): its gradient w.r.t. output is `weights`.
double WeightedOutput(const Mlp<double>& net, const Matrix& x,
                      const Matrix& weights) {
  Mlp<double>::Workspace ws;
  net.Forward(x, &ws);
  return (ws.output().array() * weights.array()).sum();
}

void ExpectGradientMatchesFiniteDifferences(Activation activation) {
  Rng rng(1);
  Mlp<double> net({5, 7, 6, 3}, activation);
  net.OrthogonalInit(rng, 1.3, 0.7);
  // Nonzero biases so every parameter matters.
  for (int l = 0; l < net.num_layers(); ++l) {
    for (int j = 0; j < net.sizes()[l + 1]; ++j)
      net.params()(net.bias_offset(l) + j) = 0.1 * rng.Normal();
  }
  const Matrix x = RandomMatrix(9, 5, rng);
  const Matrix weights = RandomMatrix(9, 3, rng);

  Mlp<double>::Workspace ws;
  net.Forward(x, &ws);
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(net.num_params());
  net.Backward(&ws, 0, 9, weights, grad);

  Eigen::VectorXd& params = net.params();
  const Eigen::VectorXd numeric =
      NumericGradient([&] { return WeightedOutput(net, x, weights); }, params);
  EXPECT_LT(RelativeError(grad, numeric), 1e-5);
}

TEST(MlpTest, TanhGradientMatchesFiniteDifferences) {
  ExpectGradientMatchesFiniteDifferences(Activation::kTanh);
}

TEST(MlpTest, ReluGradientMatchesFiniteDifferences) {
  ExpectGradientMatchesFiniteDifferences(Activation::kRelu);
}

TEST(MlpTest, RowBlockBackwardsSumToTheFullBackward) {
  Rng rng(2);
  Mlp<double> net({4, 8, 2}, Activation::kTanh);
  net.OrthogonalInit(rng, 1.0, 1.0);
  const Matrix x = RandomMatrix(10, 4, rng);
  const Matrix w = RandomMatrix(10, 2, rng);
  Mlp<double>::Workspace ws;
  net.Forward(x, &ws);
  Eigen::VectorXd full = Eigen::VectorXd::Zero(net.num_params());
  net.Backward(&ws, 0, 10, w, full);
  Eigen::VectorXd parts = Eigen::VectorXd::Zero(net.num_params());
  net.Backward(&ws, 0, 3, w.topRows(3), parts);
  net.Backward(&ws, 3, 7, w.bottomRows(7), parts);
  EXPECT_LT((full - parts).norm(), 1e-12 * full.norm());
}

TEST(MlpTest, OrthogonalInitGivesScaledOrthonormalColumnsOrRows) {
  Rng rng(3);
  Mlp<double> net({17, 64, 6}, Activation::kTanh);
  net.OrthogonalInit(rng, std::sqrt(2.0), 0.01);
  // 17 x 64: orthonormal rows times the gain.
  const Matrix w0 = net.weight(0);
  EXPECT_LT((w0 * w0.transpose() - 2.0 * Matrix::Identity(17, 17)).norm(),
            1e-9);
  // 64 x 6: orthonormal columns times the gain.
  const Matrix w1 = net.weight(1);
  EXPECT_LT((w1.transpose() * w1 - 1e-4 * Matrix::Identity(6, 6)).norm(),
            1e-12);
  EXPECT_EQ(net.bias(0).norm(), 0.0);
}

TEST(MlpTest, FloatAndDoubleForwardAgree) {
  Rng rng(4);
  Mlp<double> d({3, 16, 2}, Activation::kTanh);
  d.OrthogonalInit(rng, 1.0, 1.0);
  Mlp<float> f({3, 16, 2}, Activation::kTanh);
  f.params() = d.params().cast<float>();
  const Matrix x = RandomMatrix(5, 3, rng);
  Mlp<double>::Workspace wd;
  Mlp<float>::Workspace wf;
  d.Forward(x, &wd);
  f.Forward(x.cast<float>(), &wf);
  EXPECT_LT((wd.output() - wf.output().cast<double>()).norm(), 1e-5);
}

}  // namespace
}  // namespace shrinkrl
