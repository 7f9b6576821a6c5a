// Helpers the task tests (tests/common/envs/task_table_test.cc and
// <task>_test.cc) share: loading a task, a fixed action sequence, stepping
// under it, and the determinism check every task states. Owned with those
// tests; functions only, each used from one test thread.
#ifndef SHRINKRL_TESTS_SUPPORT_TASK_TEST_UTIL_H_
#define SHRINKRL_TESTS_SUPPORT_TASK_TEST_UTIL_H_

#include <mujoco/mujoco.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "common/envs/env.h"

namespace shrinkrl::testing {

// The loaded task, or nullptr after a non-fatal failure naming the status.
std::shared_ptr<const LoadedTask> LoadTaskOrFail(std::string_view id);

// The action of step t: a[j] = amplitude * sin(0.3 t (j + 1) + j). With an
// amplitude beyond the action range it exercises clipping.
std::vector<double> SineAction(int t, int act_dim, double amplitude);

// The action of step t, for the helpers that step an Env.
using ActionFn = std::function<std::vector<double>(int t)>;

// `action` clipped to the task's action range (what Task::Reward sees).
std::vector<double> ClipToActionRange(const TaskSpec& spec,
                                      std::span<const double> action);

// sum of a[i]^2, computed here independently of the task layer.
double SumOfSquares(std::span<const double> a);

// One step of RecordSteps: its result and the model state after it.
struct RecordedStep {
  StepResult result;
  std::vector<double> state;
};

// Resets an Env(task, seed, noise) and steps it `steps` times under
// action(t), resetting after a terminated or truncated step. A non-OK step
// is a test failure and ends the recording.
std::vector<RecordedStep> RecordSteps(std::shared_ptr<const LoadedTask> task,
                                      uint64_t seed, double noise, int steps,
                                      const ActionFn& action);

// Two Envs with the same seed and actions agree bit for bit: initial state,
// every next state, reward, terminated and truncated, and the state after
// each reset (after terminated or truncated).
void ExpectBitIdenticalTrajectories(std::shared_ptr<const LoadedTask> task,
                                    uint64_t seed, int steps,
                                    const ActionFn& action);

// cfrc_ext as MuJoCo itself computes it (mj_rnePostConstraint), on a copy
// of the simulator state.
std::vector<double> ReferenceCfrcExt(const mjModel* m, const mjData* d);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_TASK_TEST_UTIL_H_
