#include "common/adam.h"

#include <cmath>

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

// Two steps by hand, lr 0.1, betas (0.9, 0.999), eps 1e-8, one parameter
// starting at 1 with gradients 2 then -1:
//   t=1: m = 0.2, v = 0.004; m_hat = 2, v_hat = 4; x = 1 - 0.1 * 2/(2+eps).
//   t=2: m = 0.18 - 0.1 = 0.08, v = 0.003996 + 0.001 = 0.004996;
//        m_hat = 0.08/0.19, v_hat = 0.004996/0.001999.
TEST(AdamTest, TwoStepsMatchTheHandComputedUpdate) {
  Adam adam(1, {.learning_rate = 0.1, .epsilon = 1e-8});
  Eigen::VectorXd x(1);
  x << 1.0;
  adam.Step<double>(x, Eigen::VectorXd::Constant(1, 2.0));
  const double x1 = 1.0 - 0.1 * 2.0 / (2.0 + 1e-8);
  EXPECT_NEAR(x(0), x1, 1e-15);
  adam.Step<double>(x, Eigen::VectorXd::Constant(1, -1.0));
  const double m_hat = 0.08 / 0.19, v_hat = 0.004996 / 0.001999;
  EXPECT_NEAR(x(0), x1 - 0.1 * m_hat / (std::sqrt(v_hat) + 1e-8), 1e-12);
  EXPECT_EQ(adam.steps(), 2);
}

TEST(AdamTest, GlobalNormClippingScalesTheGradient) {
  // A gradient of norm 5 clipped to 1 gives the same first step as the
  // gradient divided by 5 (Adam's first step is sign-like, so compare
  // moments through a second, unclipped optimizer).
  Adam clipped(2, {.learning_rate = 0.1, .max_grad_norm = 1.0});
  Adam plain(2, {.learning_rate = 0.1});
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2), b = Eigen::VectorXd::Zero(2);
  Eigen::VectorXd g(2);
  g << 3.0, 4.0;
  clipped.Step<double>(a, g);
  plain.Step<double>(b, g / 5.0);
  EXPECT_EQ(a, b);
  EXPECT_DOUBLE_EQ(clipped.ToProto("p").m().values(0), 0.1 * 3.0 / 5.0);
}

TEST(AdamTest, StateRoundTripContinuesIdentically) {
  Adam a(3, {}), b(3, {});
  Eigen::VectorXf x = Eigen::VectorXf::Ones(3), y;
  const Eigen::VectorXd g = Eigen::VectorXd::LinSpaced(3, -1.0, 2.0);
  a.Step<float>(x, g);
  ASSERT_TRUE(b.FromProto(a.ToProto("w")).ok());
  y = x;
  a.Step<float>(x, g);
  b.Step<float>(y, g);
  EXPECT_EQ(x, y);
}

TEST(AdamTest, StateOfAnotherSizeIsRejected) {
  Adam a(3, {}), b(4, {});
  EXPECT_EQ(b.FromProto(a.ToProto("w")).code(),
            absl::StatusCode::kInvalidArgument);
}

// The dynamics model's Adam keeps its moments in float: over many steps it
// follows the double-precision one to float rounding.
TEST(AdamTest, FloatMomentsFollowDoubleMoments) {
  constexpr int kDim = 3000;  // Several of the step's blocks and a tail.
  BasicAdam<float> single(kDim, {.learning_rate = 1e-2});
  Adam twice(kDim, {.learning_rate = 1e-2});
  Eigen::VectorXf x = Eigen::VectorXf::LinSpaced(kDim, -1.0f, 1.0f);
  Eigen::VectorXd y = x.cast<double>();
  for (int t = 0; t < 50; ++t) {
    // The gradient of sum(0.5 x^2 + sin(7 x)) at each one's parameters.
    const Eigen::VectorXf g =
        (x.array() + 7.0f * (7.0f * x.array()).cos()).matrix();
    single.Step(x, g);
    twice.Step<double>(y, g.cast<double>());
  }
  EXPECT_LT((x.cast<double>() - y).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT((x.cast<double>() - y).cwiseAbs().maxCoeff(), 0.0);
}

TEST(AdamTest, FloatMomentsRoundTripThroughTheirCheckpoint) {
  BasicAdam<float> a(1500, {}), b(1500, {});
  Eigen::VectorXf x = Eigen::VectorXf::Ones(1500), y;
  const Eigen::VectorXf g = Eigen::VectorXf::LinSpaced(1500, -1.0f, 2.0f);
  a.Step(x, g);
  ASSERT_TRUE(b.FromProto(a.ToProto("w")).ok());
  y = x;
  a.Step(x, g);
  b.Step(y, g);
  EXPECT_EQ(x, y);
  EXPECT_EQ(b.steps(), 2);
}

TEST(AdamTest, SameStateMeansTheSameStepsAndMoments) {
  BasicAdam<float> a(8, {}), b(8, {}), c(8, {}), other_size(9, {});
  Eigen::VectorXf x = Eigen::VectorXf::Ones(8), y = x;
  const Eigen::VectorXf g = Eigen::VectorXf::LinSpaced(8, -1.0f, 2.0f);
  EXPECT_TRUE(a.SameState(b));
  EXPECT_FALSE(a.SameState(other_size));
  a.Step(x, g);
  EXPECT_FALSE(a.SameState(b));  // One step taken, one not.
  b.Step(y, g);
  EXPECT_TRUE(a.SameState(b));
  c.Step(y, Eigen::VectorXf(2.0f * g));  // The same step count, other moments.
  EXPECT_FALSE(a.SameState(c));
}

}  // namespace
}  // namespace shrinkrl
