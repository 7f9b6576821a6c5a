// Walker2d (Gym Walker2d-v3). Model state (18) = [obs (17) | extras (1)]:
//   s[0:8]   qpos[1:9]  (rootz, rooty, right thigh/leg/foot, left ...)
//   s[8:17]  clip(qvel, -10, 10)
//   s[17]    qpos[0]    (root x; a translation coordinate)
// The healthy check reads only z and the torso angle, so the clipped
// velocities suffice.
#include <algorithm>
#include <memory>
#include <span>

#include "common/envs/task.h"
#include "common/envs/task_util.h"
#include "common/envs/tasks.h"

namespace shrinkrl {
namespace {

constexpr int kNq = 9;
constexpr int kNv = 9;
constexpr int kObsDim = 17;
constexpr int kRootX = 17;
constexpr double kCtrlCostWeight = 1e-3;
constexpr double kHealthyReward = 1.0;
constexpr double kResetNoise = 5e-3;
constexpr double kVelClip = 10.0;

class Walker2dTask : public Task {
 public:
  Walker2dTask() {
    spec_.id = "walker2d";
    spec_.gym_id = "Walker2d-v3";
    spec_.model_file = "walker2d.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 6;
    spec_.extra_dim = 1;
    spec_.frame_skip = 4;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = 1.0;
    spec_.act_low.assign(6, -1.0);
    spec_.act_high.assign(6, 1.0);
    spec_.translation_indices = {kRootX};
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    const double h = kResetNoise * noise_scale;
    internal::SetQposUniformNoise(model, data, model->nq, h, rng);
    internal::SetQvelUniformNoise(data, model->nv, h, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> s) const override {
    std::copy_n(data->qpos + 1, kNq - 1, s.begin());
    internal::CopyClipped(data->qvel, kVelClip, s.subspan(kNq - 1, kNv));
    s[kRootX] = data->qpos[0];
  }

  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override {
    const double x_velocity = internal::StepVelocity(s, s_next, kRootX, dt);
    const double ctrl = internal::SquaredNorm(a);
    return x_velocity + kHealthyReward - kCtrlCostWeight * ctrl;
  }

  bool Terminated(std::span<const double> s) const override {
    const double z = s[0];
    const double angle = s[1];
    return !(z > 0.8 && z < 2.0 && angle > -1.0 && angle < 1.0);
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeWalker2dTask() {
  return std::make_unique<Walker2dTask>();
}

}  // namespace shrinkrl
