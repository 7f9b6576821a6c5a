// Ant task: reward and termination against Gym v3's formulas evaluated on
// mjData, and the healthy-z termination. What every task states (spec,
// model, model state, time limit, reset, determinism) is in
// task_table_test.cc.
#include <mujoco/mujoco.h>

#include <cmath>
#include <utility>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/task.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

// Any MuJoCo error or warning callback fails the test.
const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 29;

std::vector<double> Action(int t) { return testing::SineAction(t, 8, 1.3); }

bool SimHealthy(const mjModel* m, const mjData* d) {
  for (int i = 0; i < m->nq; ++i) {
    if (!std::isfinite(d->qpos[i])) return false;
  }
  for (int i = 0; i < m->nv; ++i) {
    if (!std::isfinite(d->qvel[i])) return false;
  }
  return 0.2 <= d->qpos[2] && d->qpos[2] <= 1.0;
}

// x_vel (torso xpos before/after, as Gym's get_body_com) + 1 - 0.5|clip a|^2
// and the healthy test, recomputed from mjData.
TEST(AntTest, RewardAndTerminationMatchSimulatorState) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 200; ++t) {
    const double x_before = env.data()->xpos[3 * torso];
    const auto a = Action(t);
    const double ctrl =
        testing::SumOfSquares(testing::ClipToActionRange(task->spec(), a));
    StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    const double x_vel = (d->xpos[3 * torso] - x_before) / 0.05;
    EXPECT_NEAR(r.reward, x_vel + 1.0 - 0.5 * ctrl, 1e-9) << "step " << t;
    EXPECT_EQ(r.terminated, !SimHealthy(m, d)) << "step " << t;
    if (r.terminated) env.Reset(s);
  }
}

// The torso too low (fallen) or too high (jumped) is unhealthy.
TEST(AntTest, TerminatesWhenTorsoLeavesHealthyZRange) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  mjData* d = mj_makeData(m);
  std::vector<double> s(kStateDim);
  for (const auto& [z, done] :
       std::vector<std::pair<double, bool>>{{0.19, true},
                                            {0.2, false},
                                            {0.55, false},
                                            {1.0, false},
                                            {1.01, true}}) {
    mj_resetData(m, d);
    d->qpos[2] = z;
    mj_forward(m, d);
    task->task().EncodeModelState(m, d, s);
    EXPECT_EQ(task->task().Terminated(s), done) << "z = " << z;
  }
  mj_resetData(m, d);
  d->qvel[3] = NAN;
  task->task().EncodeModelState(m, d, s);
  EXPECT_TRUE(task->task().Terminated(s));
  mj_deleteData(d);
}

}  // namespace
}  // namespace shrinkrl
