#include "tests/support/task_test_util.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>

#include "gtest/gtest.h"

namespace shrinkrl::testing {

std::shared_ptr<const LoadedTask> LoadTaskOrFail(std::string_view id) {
  auto loaded = LoadedTask::Load(id);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return loaded.ok() ? *loaded : nullptr;
}

std::vector<double> SineAction(int t, int act_dim, double amplitude) {
  std::vector<double> a(act_dim);
  for (int j = 0; j < act_dim; ++j) {
    a[j] = amplitude * std::sin(0.3 * t * (j + 1) + j);
  }
  return a;
}

std::vector<double> ClipToActionRange(const TaskSpec& spec,
                                      std::span<const double> action) {
  std::vector<double> clipped(action.size());
  for (std::size_t j = 0; j < action.size(); ++j) {
    clipped[j] = std::clamp(action[j], spec.act_low[j], spec.act_high[j]);
  }
  return clipped;
}

double SumOfSquares(std::span<const double> a) {
  double sum = 0.0;
  for (double v : a) sum += v * v;
  return sum;
}

std::vector<RecordedStep> RecordSteps(std::shared_ptr<const LoadedTask> task,
                                      uint64_t seed, double noise, int steps,
                                      const ActionFn& action) {
  std::vector<RecordedStep> recorded;
  Env env(std::move(task), seed, noise);
  std::vector<double> s(env.spec().model_state_dim());
  env.Reset(s);
  for (int t = 0; t < steps; ++t) {
    const StepResult r = env.Step(action(t), s);
    if (!r.status.ok()) {
      ADD_FAILURE() << "step " << t << ": " << r.status;
      break;
    }
    recorded.push_back({r, s});
    if (r.terminated || r.truncated) env.Reset(s);
  }
  return recorded;
}

void ExpectBitIdenticalTrajectories(std::shared_ptr<const LoadedTask> task,
                                    uint64_t seed, int steps,
                                    const ActionFn& action) {
  Env a(task, seed, 1.0);
  Env b(task, seed, 1.0);
  std::vector<double> sa(a.spec().model_state_dim());
  std::vector<double> sb(b.spec().model_state_dim());
  a.Reset(sa);
  b.Reset(sb);
  ASSERT_EQ(sa, sb);
  for (int t = 0; t < steps; ++t) {
    const StepResult ra = a.Step(action(t), sa);
    const StepResult rb = b.Step(action(t), sb);
    ASSERT_EQ(sa, sb) << "step " << t;
    ASSERT_EQ(ra.reward, rb.reward) << "step " << t;
    ASSERT_EQ(ra.terminated, rb.terminated) << "step " << t;
    ASSERT_EQ(ra.truncated, rb.truncated) << "step " << t;
    if (ra.terminated || ra.truncated) {
      a.Reset(sa);
      b.Reset(sb);
      ASSERT_EQ(sa, sb) << "reset after step " << t;
    }
  }
}

std::vector<double> ReferenceCfrcExt(const mjModel* m, const mjData* d) {
  mjData* copy = mj_makeData(m);
  mj_copyData(copy, m, d);
  mj_rnePostConstraint(m, copy);
  std::vector<double> out(copy->cfrc_ext, copy->cfrc_ext + 6 * m->nbody);
  mj_deleteData(copy);
  return out;
}

}  // namespace shrinkrl::testing
