#include "model_server/dynamics_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "common/envs/env.h"
#include "model_server/replay_buffer.h"
#include "tests/model_server/test_data.h"

namespace shrinkrl {
namespace {

using testing::RandomRows;

// d Loss / d params (LossAndGradient's) against central differences of
// Loss, parameter by parameter; `floor` is the absolute tolerance.
void ExpectGradientMatchesFiniteDifferences(DynamicsModel<double>& model,
                                            const RowMatrix<double>& x,
                                            const RowMatrix<double>& y,
                                            double floor) {
  DynamicsModel<double>::Workspace ws;
  const double loss = model.LossAndGradient(x, y, &ws);
  EXPECT_NEAR(loss, model.Loss(x, y, &ws), 1e-12 * std::abs(loss));
  const Vector<double> grad = ws.grad;
  ASSERT_EQ(grad.size(), model.num_params());
  const double h = 1e-6;
  for (int i = 0; i < model.num_params(); ++i) {
    const double p = model.net().params()(i);
    model.net().params()(i) = p + h;
    const double up = model.Loss(x, y, &ws);
    model.net().params()(i) = p - h;
    const double down = model.Loss(x, y, &ws);
    model.net().params()(i) = p;
    const double numeric = (up - down) / (2 * h);
    EXPECT_NEAR(grad(i), numeric, floor + 1e-5 * std::abs(numeric))
        << "parameter " << i;
  }
}

TEST(DynamicsModelTest, LossGradientMatchesFiniteDifferences) {
  Rng rng(5);
  const int n = 7, sd = 5, ad = 2;
  const RowMatrix<double> s = RandomRows(n, sd, rng, 2.0);
  const RowMatrix<double> a = RandomRows(n, ad, rng, 1.0);
  const RowMatrix<double> s_next = s + RandomRows(n, sd, rng, 0.3);
  DynamicsModel<double> model(sd, ad, {3}, {.hidden = {8, 6}});
  model.Reset(s, a, s_next, rng);
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  ExpectGradientMatchesFiniteDifferences(model, x, y, 1e-7);
}

TEST(DynamicsModelTest, GaussianNllGradientMatchesFiniteDifferences) {
  Rng rng(6);
  const int n = 7, sd = 4, ad = 2;
  const RowMatrix<double> s = RandomRows(n, sd, rng, 2.0);
  const RowMatrix<double> a = RandomRows(n, ad, rng, 1.0);
  const RowMatrix<double> s_next = s + RandomRows(n, sd, rng, 0.3);
  DynamicsModel<double> model(sd, ad, {}, {.hidden = {8}, .gaussian = true});
  model.Reset(s, a, s_next, rng);
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  ExpectGradientMatchesFiniteDifferences(model, x, y, 1e-6);
}

// The closed form at zero parameters: every mean 0 and every raw
// log-variance 0, so lv = kMin + softplus(kMax - softplus(kMax) - kMin) and
// the loss is the mean of (y^2 exp(-lv) + lv) / 2; the squared error is
// mean(y^2), and the prediction is the mean, s + target_mean.
TEST(DynamicsModelTest, GaussianHeadAtZeroParametersHasTheClosedFormLoss) {
  Rng rng(7);
  const int n = 9, sd = 3, ad = 1;
  const RowMatrix<double> s = RandomRows(n, sd, rng, 1.0);
  const RowMatrix<double> a = RandomRows(n, ad, rng, 1.0);
  const RowMatrix<double> s_next = s + RandomRows(n, sd, rng, 0.5);
  DynamicsModel<double> model(sd, ad, {}, {.hidden = {5}, .gaussian = true});
  model.Reset(s, a, s_next, rng);
  EXPECT_EQ(model.net().sizes().back(), 2 * sd);
  model.net().params().setZero();
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  const auto softplus = [](double v) { return std::log1p(std::exp(v)); };
  const double lv =
      kMinLogVar + softplus(kMaxLogVar - softplus(kMaxLogVar) - kMinLogVar);
  const double nll = (0.5 * (y.array().square() * std::exp(-lv) + lv)).mean();
  DynamicsModel<double>::Workspace ws;
  EXPECT_NEAR(model.Loss(x, y, &ws), nll, 1e-12);
  EXPECT_NEAR(model.MeanSquaredError(x, y, &ws), y.array().square().mean(),
              1e-12);
  // The bounds: a raw log-variance of +-60 (the output biases of the
  // variance head, which are last) gives lv within exp(kMin - kMax) (3e-5)
  // of kMax / kMin.
  Vector<double>& p = model.net().params();
  for (const auto& [raw, bound] :
       {std::pair{60.0, kMaxLogVar}, std::pair{-60.0, kMinLogVar}}) {
    p.tail(sd).setConstant(raw);
    const double at_bound =
        (0.5 * (y.array().square() * std::exp(-bound) + bound)).mean();
    EXPECT_NEAR(model.Loss(x, y, &ws), at_bound, 1e-4 * std::abs(at_bound))
        << raw;
  }
  RowMatrix<double> next;
  model.Predict(s, a, &next, &ws);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < sd; ++j) {
      EXPECT_NEAR(next(i, j), s(i, j) + model.target_mean()(j), 1e-12);
    }
  }
}

// Trained on targets with a known noise, the head's variance finds it: the
// mean over targets of exp(lv) in normalized units approaches the noise's
// share of the target variance.
TEST(DynamicsModelTest, GaussianHeadLearnsTheNoiseVariance) {
  Rng rng(9);
  const int n = 4000, sd = 1, ad = 1;
  const RowMatrix<double> s = RandomRows(n, sd, rng, 1.0);
  const RowMatrix<double> a = RandomRows(n, ad, rng, 1.0);
  // Δs = a + noise of std 0.5: the noise is 0.25 / 1.25 = 0.2 of the
  // target variance.
  const RowMatrix<double> s_next = s + a + RandomRows(n, sd, rng, 0.5);
  DynamicsModel<double> model(
      sd, ad, {}, {.hidden = {16}, .learning_rate = 3e-3, .gaussian = true});
  model.Reset(s, a, s_next, rng);
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  TrainDynamicsModel<double>(x, y, x.topRows(500), y.topRows(500),
                             {.batch_size = 64, .epochs = 20}, rng, &model);
  DynamicsModel<double>::Workspace ws;
  model.net().Forward(x, &ws.mlp);
  // The head's own bound, from its raw output, as the loss applies it.
  double variance = 0.0;
  for (int i = 0; i < n; ++i) {
    const double raw = ws.mlp.output()(i, 1);
    const auto softplus = [](double v) {
      return v > 0 ? v + std::log1p(std::exp(-v)) : std::log1p(std::exp(v));
    };
    const double upper = kMaxLogVar - softplus(kMaxLogVar - raw);
    variance += std::exp(kMinLogVar + softplus(upper - kMinLogVar));
  }
  variance /= n;
  EXPECT_NEAR(variance, 0.2, 0.04);
}

TEST(DynamicsModelTest, TranslationCoordinatesAreNotInputs) {
  Rng rng(3);
  const int n = 6, sd = 5, ad = 2, x_index = 3;
  const RowMatrix<double> s = RandomRows(n, sd, rng, 1.0);
  const RowMatrix<double> a = RandomRows(n, ad, rng, 1.0);
  const RowMatrix<double> s_next = s + RandomRows(n, sd, rng, 0.2);
  DynamicsModel<float> model(sd, ad, {x_index}, {.hidden = {16, 16}});
  model.Reset(s, a, s_next, rng);
  EXPECT_EQ(model.input_dim(), sd - 1 + ad);

  RowMatrix<double> shifted = s;
  shifted.col(x_index).array() += 123.25;
  DynamicsModel<float>::Workspace ws;
  RowMatrix<double> d1, d2, next1, next2;
  model.PredictDeltas(s, a, &d1, &ws);
  model.PredictDeltas(shifted, a, &d2, &ws);
  EXPECT_EQ(d1, d2);
  model.Predict(s, a, &next1, &ws);
  model.Predict(shifted, a, &next2, &ws);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < sd; ++j) {
      if (j == x_index) {
        EXPECT_NEAR(next2(i, j) - next1(i, j), 123.25, 1e-12);
      } else {
        EXPECT_EQ(next2(i, j), next1(i, j));
      }
    }
  }
}

TEST(DynamicsModelTest, NormalizedTrainingTargetsHaveZeroMeanUnitStd) {
  Rng rng(4);
  const RowMatrix<double> s = RandomRows(200, 4, rng, 3.0);
  const RowMatrix<double> a = RandomRows(200, 2, rng, 1.0);
  RowMatrix<double> s_next = s + RandomRows(200, 4, rng, 0.5);
  s_next.col(1).array() += 7.0;
  DynamicsModel<double> model(4, 2, {0}, {.hidden = {8}});
  model.Reset(s, a, s_next, rng);
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  for (const RowMatrix<double>* m : {&x, &y}) {
    const Eigen::RowVectorXd mean = m->colwise().mean();
    const Eigen::RowVectorXd var =
        (m->rowwise() - mean).array().square().colwise().mean();
    EXPECT_LT(mean.cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((var.array() - 1.0).abs().maxCoeff(), 1e-9);
  }
}

// The behaviour the method relies on: with the paper's architecture and
// schedule (512x512, batch 512, 10 passes) on a few thousand random-action
// Hopper steps, the model predicts held-out transitions far better than
// "nothing changes".
TEST(DynamicsModelTest, LearnsHopperDynamicsBeyondZeroPrediction) {
  auto task = LoadedTask::Load("hopper");
  ASSERT_TRUE(task.ok()) << task.status();
  const TaskSpec& spec = (*task)->spec();
  ReplayBuffer buffer(spec.model_state_dim(), spec.act_dim, 50'000, 0.25, 1);
  for (const TrajectoryChunk& c :
       testing::RandomActionChunks(*task, 4000, 21)) {
    ASSERT_TRUE(buffer.Add(c, spec).ok());
  }
  RowMatrix<double> s, a, s_next;
  buffer.Gather(buffer.TrainSlots(), &s, &a, &s_next);
  Rng rng(2);
  DynamicsModel<float> model(spec.model_state_dim(), spec.act_dim,
                             spec.translation_indices);
  model.Reset(s, a, s_next, rng);
  RowMatrix<float> xt, yt, xv, yv;
  model.MakeInputs(s, a, &xt);
  model.MakeTargets(s, s_next, &yt);
  buffer.Gather(buffer.ValidationSlots(), &s, &a, &s_next);
  model.MakeInputs(s, a, &xv);
  model.MakeTargets(s, s_next, &yv);
  const DynamicsTrainingResult r = TrainDynamicsModel(
      xt, yt, xv, yv, DynamicsTrainingOptions{}, rng, &model);
  std::printf(
      "hopper, %d train / %d val transitions: val loss %.4f (start %.4f), "
      "zero-delta loss %.4f, ratio %.3f, best epoch %d, train loss %.4f\n",
      static_cast<int>(xt.rows()), static_cast<int>(xv.rows()), r.val_loss,
      r.start_val_loss, r.zero_delta_val_loss,
      r.val_loss / r.zero_delta_val_loss, r.best_epoch, r.train_loss);
  EXPECT_LT(r.val_loss, 0.3 * r.zero_delta_val_loss);
  EXPECT_LE(r.val_loss, r.start_val_loss);
}

TEST(DynamicsModelTest, TrainingKeepsTheParametersOfTheBestValidationLoss) {
  Rng rng(8);
  const RowMatrix<double> s = RandomRows(300, 3, rng, 1.0);
  const RowMatrix<double> a = RandomRows(300, 1, rng, 1.0);
  const RowMatrix<double> s_next = s + 0.5 * s.array().sin().matrix();
  DynamicsModel<double> model(3, 1, {},
                              {.hidden = {16}, .learning_rate = 3e-3});
  model.Reset(s, a, s_next, rng);
  RowMatrix<double> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  const RowMatrix<double> xt = x.topRows(200), yt = y.topRows(200);
  const RowMatrix<double> xv = x.bottomRows(100), yv = y.bottomRows(100);
  const DynamicsTrainingResult r = TrainDynamicsModel(
      xt, yt, xv, yv, {.batch_size = 32, .epochs = 8}, rng, &model);
  DynamicsModel<double>::Workspace ws;
  EXPECT_EQ(model.Loss(xv, yv, &ws), r.val_loss);
  EXPECT_EQ(model.Loss(xt, yt, &ws), r.train_loss);
  ASSERT_EQ(r.val_losses.size(), 9u);
  EXPECT_EQ(r.val_loss,
            *std::min_element(r.val_losses.begin(), r.val_losses.end()));
  EXPECT_EQ(r.val_losses[r.best_epoch], r.val_loss);
  EXPECT_EQ(r.epochs, 8);
  EXPECT_EQ(r.steps, 8 * 7);  // ceil(200 / 32) = 7 minibatches per pass.
  EXPECT_LT(r.val_loss, r.start_val_loss);
}

}  // namespace
}  // namespace shrinkrl
