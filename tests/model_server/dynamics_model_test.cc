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

RowMatrix<double> RandomRows(int rows, int cols, Rng& rng, double scale) {
  RowMatrix<double> m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) m(i, j) = scale * rng.Normal();
  }
  return m;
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
  DynamicsModel<double>::Workspace ws;
  model.LossAndGradient(x, y, &ws);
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
    EXPECT_NEAR(grad(i), numeric, 1e-7 + 1e-5 * std::abs(numeric))
        << "parameter " << i;
  }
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
