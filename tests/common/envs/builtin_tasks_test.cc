// The built-in task files reproduce the C++ task classes they replaced:
// tests/data/tasks/<id>.csv holds, for every built-in task, three seeded
// episodes with random actions (some outside the action range, so clipping
// is exercised) written by those classes at commit 083d8e1
// (tests/data/README.md). Model states, rewards and the terminated and
// truncated flags must agree to 1e-12.
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "common/random.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// One line of a reference file: seed, step, model state s, then the step's
// reward, terminated and truncated.
struct Row {
  uint64_t seed = 0;
  int step = 0;
  std::vector<double> state;
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

std::vector<Row> ReadReference(const std::string& id, int state_dim) {
  std::ifstream in(std::string(SHRINKRL_TEST_DATA_DIR) + "/tasks/" + id +
                   ".csv");
  std::vector<Row> rows;
  std::string line;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = absl::StrSplit(line, ',');
    EXPECT_EQ(static_cast<int>(cells.size()), 2 + state_dim + 3) << line;
    if (static_cast<int>(cells.size()) != 2 + state_dim + 3) break;
    Row row;
    row.seed = std::stoull(cells[0]);
    row.step = std::stoi(cells[1]);
    for (int i = 0; i < state_dim; ++i) {
      row.state.push_back(std::strtod(cells[2 + i].c_str(), nullptr));
    }
    row.reward = std::strtod(cells[2 + state_dim].c_str(), nullptr);
    row.terminated = cells[3 + state_dim] == "1";
    row.truncated = cells[4 + state_dim] == "1";
    rows.push_back(std::move(row));
  }
  return rows;
}

class BuiltinTaskTest : public ::testing::TestWithParam<std::string> {};

TEST_P(BuiltinTaskTest, ReproducesTheReferenceEpisodesOfTheCppClass) {
  auto loaded = LoadedTask::Load(GetParam());
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const TaskSpec& spec = (*loaded)->spec();
  const std::vector<Row> rows = ReadReference(spec.id, spec.model_state_dim());
  ASSERT_GT(rows.size(), 10u);
  constexpr double kTol = 1e-12;
  size_t next = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Env env(*loaded, seed, 1.0);
    Rng actions(100 + seed);
    std::vector<double> s(spec.model_state_dim());
    std::vector<double> a(spec.act_dim);
    env.Reset(s);
    for (int t = 0;; ++t) {
      ASSERT_LT(next, rows.size()) << "seed " << seed << " step " << t;
      const Row& row = rows[next++];
      ASSERT_EQ(row.seed, seed);
      ASSERT_EQ(row.step, t);
      for (size_t i = 0; i < s.size(); ++i) {
        ASSERT_NEAR(s[i], row.state[i], kTol)
            << "seed " << seed << " step " << t << " s[" << i << "]";
      }
      for (int j = 0; j < spec.act_dim; ++j) {
        const double w = spec.act_high[j] - spec.act_low[j];
        a[j] = actions.Uniform(spec.act_low[j] - 0.1 * w,
                               spec.act_high[j] + 0.1 * w);
      }
      const StepResult r = env.Step(a, s);
      ASSERT_TRUE(r.status.ok()) << r.status;
      ASSERT_NEAR(r.reward, row.reward, kTol)
          << "seed " << seed << " step " << t;
      ASSERT_EQ(r.terminated, row.terminated) << "seed " << seed << " " << t;
      ASSERT_EQ(r.truncated, row.truncated) << "seed " << seed << " " << t;
      if (r.terminated || r.truncated || t == 79) break;
    }
  }
  EXPECT_EQ(next, rows.size());
}

INSTANTIATE_TEST_SUITE_P(All, BuiltinTaskTest,
                         ::testing::Values("hopper", "walker2d", "halfcheetah",
                                           "swimmer", "reacher", "ant",
                                           "humanoid", "pusher",
                                           "inverted_pendulum",
                                           "inverted_double_pendulum"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace shrinkrl
