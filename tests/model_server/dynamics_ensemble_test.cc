#include "model_server/dynamics_ensemble.h"

#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "common/fork_join_pool.h"
#include "tests/model_server/test_data.h"

namespace shrinkrl {
namespace {

using testing::RandomRows;

// Transitions s' = s + 0.5 sin(s) + a, normalized by `ensemble`'s first
// member after a Reset with `rng`; the first 200 rows train, 100 validate.
struct Data {
  RowMatrix<double> s, a, s_next;
  RowMatrix<double> xt, yt, xv, yv;
};

// `single`, when given, is Reset as the ensemble is, with rng as it was.
Data MakeData(DynamicsEnsemble<double>* ensemble, Rng& rng,
              DynamicsModel<double>* single = nullptr) {
  Data d;
  d.s = RandomRows(300, 3, rng, 1.0);
  d.a = RandomRows(300, 1, rng, 1.0);
  d.s_next = d.s + 0.5 * d.s.array().sin().matrix();
  d.s_next.col(0) += d.a.col(0);
  if (single != nullptr) {
    Rng copy = rng;
    single->Reset(d.s, d.a, d.s_next, copy);
  }
  ensemble->Reset(d.s, d.a, d.s_next, rng);
  RowMatrix<double> x, y;
  ensemble->member(0).MakeInputs(d.s, d.a, &x);
  ensemble->member(0).MakeTargets(d.s, d.s_next, &y);
  d.xt = x.topRows(200);
  d.yt = y.topRows(200);
  d.xv = x.bottomRows(100);
  d.yv = y.bottomRows(100);
  return d;
}

const DynamicsModelOptions kModel{.hidden = {16}, .learning_rate = 3e-3};
const DynamicsTrainingOptions kTraining{.batch_size = 32, .epochs = 4};

// One member is the single model: the same parameters, bit for bit, from
// the same rng.
TEST(DynamicsEnsembleTest, OneMemberTrainsExactlyAsTheSingleModel) {
  Rng rng(3);
  DynamicsEnsemble<double> ensemble(3, 1, {}, kModel, {});
  DynamicsModel<double> single(3, 1, {}, kModel);
  const Data d = MakeData(&ensemble, rng, &single);
  ASSERT_TRUE(ensemble.member(0).SameState(single));
  Rng train_a(11), train_b(11);
  const EnsembleTrainingResult r = TrainDynamicsEnsemble(
      d.xt, d.yt, d.xv, d.yv, kTraining, train_a, nullptr, &ensemble);
  const DynamicsTrainingResult s =
      TrainDynamicsModel(d.xt, d.yt, d.xv, d.yv, kTraining, train_b, &single);
  EXPECT_TRUE(ensemble.member(0).SameState(single));
  EXPECT_EQ(r.summary.val_loss, s.val_loss);
  EXPECT_EQ(r.summary.best_epoch, s.best_epoch);
  EXPECT_EQ(r.elites, std::vector<int>{0});
  EXPECT_EQ(train_a.Next(), train_b.Next());
  // Prediction draws nothing with one elite.
  Rng draw_a(5), draw_b(5);
  RowMatrix<double> p_a, p_b;
  DynamicsModel<double>::Workspace ws;
  ensemble.Predict(d.s, d.a, draw_a, &p_a, &ws);
  single.Predict(d.s, d.a, &p_b, &ws);
  EXPECT_EQ(p_a, p_b);
  EXPECT_EQ(draw_a.Next(), draw_b.Next());
}

TEST(DynamicsEnsembleTest, ElitesAreTheMembersOfTheLowestValidationError) {
  Rng rng(4);
  DynamicsEnsemble<double> ensemble(3, 1, {}, kModel,
                                    {.members = 5, .elites = 2});
  const Data d = MakeData(&ensemble, rng);
  const EnsembleTrainingResult r = TrainDynamicsEnsemble(
      d.xt, d.yt, d.xv, d.yv, kTraining, rng, nullptr, &ensemble);
  ASSERT_EQ(r.members.size(), 5u);
  DynamicsModel<double>::Workspace ws;
  std::vector<double> errors;
  for (int m = 0; m < 5; ++m) {
    errors.push_back(ensemble.member(m).MeanSquaredError(d.xv, d.yv, &ws));
    EXPECT_EQ(errors.back(), r.members[m].val_loss) << "member " << m;
  }
  ASSERT_EQ(r.elites.size(), 2u);
  EXPECT_EQ(r.elites, ensemble.elites());
  for (int m = 0; m < 5; ++m) {
    if (m == r.elites[0] || m == r.elites[1]) continue;
    EXPECT_GE(errors[m], errors[r.elites[0]]) << "member " << m;
    EXPECT_GE(errors[m], errors[r.elites[1]]) << "member " << m;
  }
  EXPECT_DOUBLE_EQ(r.summary.val_loss,
                   (errors[r.elites[0]] + errors[r.elites[1]]) / 2);
}

// Own initializations and own bootstrap resamples: no two members alike.
TEST(DynamicsEnsembleTest, MembersDiffer) {
  Rng rng(5);
  DynamicsEnsemble<double> ensemble(3, 1, {}, kModel,
                                    {.members = 3, .elites = 3});
  const Data d = MakeData(&ensemble, rng);
  TrainDynamicsEnsemble(d.xt, d.yt, d.xv, d.yv, kTraining, rng, nullptr,
                        &ensemble);
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      EXPECT_NE(ensemble.member(a).net().params(),
                ensemble.member(b).net().params());
    }
  }
}

TEST(DynamicsEnsembleTest, TrainingInParallelGivesTheSameMembers) {
  Rng rng_a(6), rng_b(6);
  DynamicsEnsemble<double> serial(3, 1, {}, kModel,
                                  {.members = 4, .elites = 2});
  DynamicsEnsemble<double> parallel(3, 1, {}, kModel,
                                    {.members = 4, .elites = 2});
  const Data d = MakeData(&serial, rng_a);
  MakeData(&parallel, rng_b);
  ForkJoinPool pool(2);
  TrainDynamicsEnsemble(d.xt, d.yt, d.xv, d.yv, kTraining, rng_a, nullptr,
                        &serial);
  TrainDynamicsEnsemble(d.xt, d.yt, d.xv, d.yv, kTraining, rng_b, &pool,
                        &parallel);
  for (int m = 0; m < 4; ++m) {
    EXPECT_TRUE(serial.member(m).SameState(parallel.member(m))) << m;
  }
  EXPECT_EQ(serial.elites(), parallel.elites());
}

// Each row comes from one elite, drawn per row: every elite serves some of
// 200 rows, no other member serves any.
TEST(DynamicsEnsembleTest, PredictionDrawsAnEliteForEachRow) {
  Rng rng(7);
  DynamicsEnsemble<double> ensemble(3, 1, {}, kModel,
                                    {.members = 4, .elites = 2});
  const Data d = MakeData(&ensemble, rng);
  TrainDynamicsEnsemble(d.xt, d.yt, d.xv, d.yv, kTraining, rng, nullptr,
                        &ensemble);
  const RowMatrix<double> s = d.s.topRows(200), a = d.a.topRows(200);
  DynamicsModel<double>::Workspace ws;
  std::vector<RowMatrix<double>> by_member(4);
  for (int m = 0; m < 4; ++m)
    ensemble.member(m).Predict(s, a, &by_member[m], &ws);
  Rng draw(8);
  RowMatrix<double> next;
  ensemble.Predict(s, a, draw, &next, &ws);
  std::set<int> used;
  for (int i = 0; i < 200; ++i) {
    int from = -1;
    for (int m = 0; m < 4; ++m) {
      if (next.row(i) == by_member[m].row(i)) from = m;
    }
    ASSERT_NE(from, -1) << "row " << i;
    used.insert(from);
  }
  EXPECT_EQ(used,
            std::set<int>(ensemble.elites().begin(), ensemble.elites().end()));
  // The same draw gives the same rows.
  Rng again(8);
  RowMatrix<double> next_again;
  ensemble.Predict(s, a, again, &next_again, &ws);
  EXPECT_EQ(next, next_again);
}

TEST(DynamicsEnsembleTest, SetElitesPutsNanLastAndBreaksTiesByIndex) {
  DynamicsEnsemble<double> ensemble(2, 1, {}, kModel,
                                    {.members = 4, .elites = 2});
  ensemble.SetElites({NAN, 0.5, 0.5, 0.1});
  EXPECT_EQ(ensemble.elites(), (std::vector<int>{1, 3}));
  ensemble.SetElites({NAN, NAN, 2.0, NAN});
  EXPECT_EQ(ensemble.elites(), (std::vector<int>{0, 2}));
}

}  // namespace
}  // namespace shrinkrl
