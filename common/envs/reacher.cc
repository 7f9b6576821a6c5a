// Reacher (Gym Reacher-v2): move a two-link arm's fingertip onto a random
// target. Model file assets/reacher.xml. Episodes last 50 steps and never
// terminate. The reward is computed from the state BEFORE the step (as Gym
// does), and the observation already holds fingertip - target, so the model
// state is the observation alone.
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

constexpr int kNq = 4;  // joint0, joint1, target_x, target_y.
constexpr int kNv = 4;
constexpr int kObsDim = 11;
constexpr int kDelta = 8;  // fingertip - target (3) in the observation.
// Gym: arm qpos + uniform(-0.1, 0.1); arm qvel uniform(-0.005, 0.005).
constexpr double kQposNoise = 0.1;
constexpr double kQvelNoise = 0.005;
constexpr double kGoalRadius = 0.2;

class ReacherTask final : public Task {
 public:
  ReacherTask() {
    spec_.id = "reacher";
    spec_.gym_id = "Reacher-v2";
    spec_.model_file = "reacher.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 2;
    spec_.extra_dim = 0;
    spec_.frame_skip = 2;
    spec_.max_episode_steps = 50;
    spec_.paper_batch_steps = 500;
    spec_.imagine_from_first_states = true;
    spec_.default_reset_noise = kQposNoise;
    spec_.act_low = {-1.0, -1.0};
    spec_.act_high = {1.0, 1.0};
    spec_.reward_before_step = true;
  }

  const TaskSpec& spec() const override { return spec_; }

  // The goal is drawn uniformly from the disc of radius 0.2 whatever the
  // noise scale: it is the task, not reset noise. noise_scale scales only
  // the arm's perturbation (0 = arm exactly at qpos0, at rest).
  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == 2,
                   "reacher: model does not match the task");
    mj_resetData(model, data);
    const double qa = kQposNoise * noise_scale;
    const double va = kQvelNoise * noise_scale;
    internal::SetQposUniformNoise(model, data, kNq, qa, rng);
    double gx = 0.0;
    double gy = 0.0;
    do {
      gx = rng.Uniform(-kGoalRadius, kGoalRadius);
      gy = rng.Uniform(-kGoalRadius, kGoalRadius);
    } while (!(std::hypot(gx, gy) < kGoalRadius));
    // The target slides' ref equals the target body's offset, so these
    // coordinates are the target's world x, y.
    data->qpos[2] = gx;
    data->qpos[3] = gy;
    internal::SetQvelUniformNoise(data, kNv, va, rng);
    data->qvel[2] = 0.0;
    data->qvel[3] = 0.0;
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kObsDim),
                   "reacher: wrong model-state size");
    state[0] = std::cos(data->qpos[0]);
    state[1] = std::cos(data->qpos[1]);
    state[2] = std::sin(data->qpos[0]);
    state[3] = std::sin(data->qpos[1]);
    state[4] = data->qpos[2];
    state[5] = data->qpos[3];
    state[6] = data->qvel[0];
    state[7] = data->qvel[1];
    // Body frame origins (Gym's get_body_com reads xpos), as mj_step leaves
    // them.
    const int tip = BodyId(model, "fingertip");
    const int target = BodyId(model, "target");
    for (int k = 0; k < 3; ++k) {
      state[kDelta + k] = data->xpos[3 * tip + k] - data->xpos[3 * target + k];
    }
  }

  // -|fingertip - target| - |a|^2, from the state before the step.
  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> /*s_next*/,
                double /*dt*/) const override {
    const double dist =
        std::sqrt(s[kDelta] * s[kDelta] + s[kDelta + 1] * s[kDelta + 1] +
                  s[kDelta + 2] * s[kDelta + 2]);
    return -dist - internal::SquaredNorm(a);
  }

  bool Terminated(std::span<const double> /*s_next*/) const override {
    return false;
  }

 private:
  static int BodyId(const mjModel* model, const char* name) {
    return internal::RequireObjectId(
        model, mjOBJ_BODY, name, "reacher: model lacks a body the task reads");
  }

  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeReacherTask() {
  return std::make_unique<ReacherTask>();
}

}  // namespace shrinkrl
