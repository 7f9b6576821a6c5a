// Pusher (Gym Pusher-v2): push a cylinder onto a fixed goal with a 7-joint
// arm. Model file assets/pusher.xml. Episodes last 100 steps and never
// terminate. The reward is computed from the state BEFORE the step (as Gym
// does); the observation holds the tip, object and goal positions, so the
// model state is the observation alone.
#include <cmath>
#include <memory>
#include <span>

#include "common/check.h"
#include "common/envs/task.h"
#include "common/envs/task_util.h"
#include "common/envs/tasks.h"
#include "common/random.h"

namespace shrinkrl {
namespace {

constexpr int kNq = 11;  // 7 arm hinges, object (y, x), goal (y, x).
constexpr int kNv = 11;
constexpr int kArm = 7;
constexpr int kObsDim = 23;
constexpr int kTip = 14;     // tips_arm xyz in the observation.
constexpr int kObject = 17;  // object xyz.
constexpr int kGoal = 20;    // goal xyz.
// Gym: arm at qpos0 exactly; arm qvel uniform(-0.005, 0.005).
constexpr double kQvelNoise = 0.005;
constexpr double kMinGoalDistance = 0.17;

class PusherTask final : public Task {
 public:
  PusherTask() {
    spec_.id = "pusher";
    spec_.gym_id = "Pusher-v2";
    spec_.model_file = "pusher.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = kArm;
    spec_.extra_dim = 0;
    spec_.frame_skip = 5;
    spec_.max_episode_steps = 100;
    spec_.default_reset_noise = kQvelNoise;
    spec_.act_low.assign(kArm, -2.0);
    spec_.act_high.assign(kArm, 2.0);
    spec_.reward_before_step = true;
  }

  const TaskSpec& spec() const override { return spec_; }

  // The object placement is drawn whatever the noise scale (it is the task,
  // not reset noise); noise_scale scales only the arm's velocity noise.
  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == kArm,
                   "pusher: model does not match the task");
    mj_resetData(model, data);
    for (int i = 0; i < kNq; ++i) data->qpos[i] = model->qpos0[i];
    double c0 = 0.0;
    double c1 = 0.0;
    do {
      c0 = rng.Uniform(-0.3, 0.0);
      c1 = rng.Uniform(-0.2, 0.2);
    } while (!(std::hypot(c0, c1) > kMinGoalDistance));
    // Gym writes the pair into qpos[-4:-2], i.e. (obj_slidey, obj_slidex):
    // the U(-0.3, 0) draw moves the object along y. Kept as is.
    data->qpos[7] = c0;
    data->qpos[8] = c1;
    data->qpos[9] = 0.0;  // The goal stays at its body position.
    data->qpos[10] = 0.0;
    const double va = kQvelNoise * noise_scale;
    internal::SetQvelUniformNoise(data, kNv, va, rng);
    for (int i = kArm; i < kNv; ++i) data->qvel[i] = 0.0;
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kObsDim),
                   "pusher: wrong model-state size");
    for (int i = 0; i < kArm; ++i) {
      state[i] = data->qpos[i];
      state[kArm + i] = data->qvel[i];
    }
    // Body frame origins (Gym's get_body_com reads xpos), as mj_step leaves
    // them.
    CopyBodyPos(model, data, "tips_arm", state.subspan(kTip, 3));
    CopyBodyPos(model, data, "object", state.subspan(kObject, 3));
    CopyBodyPos(model, data, "goal", state.subspan(kGoal, 3));
  }

  // -|obj - goal| - 0.1 |a|^2 - 0.5 |obj - tip|, from the state before the
  // step.
  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> /*s_next*/,
                double /*dt*/) const override {
    double near = 0.0;
    double dist = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double dn = s[kObject + k] - s[kTip + k];
      const double dd = s[kObject + k] - s[kGoal + k];
      near += dn * dn;
      dist += dd * dd;
    }
    const double ctrl = internal::SquaredNorm(a);
    return -std::sqrt(dist) - 0.1 * ctrl - 0.5 * std::sqrt(near);
  }

  bool Terminated(std::span<const double> /*s_next*/) const override {
    return false;
  }

 private:
  static void CopyBodyPos(const mjModel* model, const mjData* data,
                          const char* name, std::span<double> out) {
    const int id = internal::RequireObjectId(
        model, mjOBJ_BODY, name, "pusher: model lacks a body the task reads");
    for (int k = 0; k < 3; ++k) out[k] = data->xpos[3 * id + k];
  }

  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakePusherTask() {
  return std::make_unique<PusherTask>();
}

}  // namespace shrinkrl
