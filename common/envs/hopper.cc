// Hopper (Gym Hopper-v3). Model state (18) = [obs (11) | extras (7)]:
//   s[0:5]   qpos[1:6]  (rootz, rooty, thigh, leg, foot)
//   s[5:11]  clip(qvel, -10, 10)
//   s[11]    qpos[0]    (root x; a translation coordinate)
//   s[12:18] qvel       (unclipped, for the healthy-state check)
#include <algorithm>
#include <cmath>
#include <memory>
#include <span>

#include "common/envs/task.h"
#include "common/envs/task_util.h"
#include "common/envs/tasks.h"

namespace shrinkrl {
namespace {

constexpr int kNq = 6;
constexpr int kNv = 6;
constexpr int kObsDim = 11;
constexpr int kRootX = 11;
constexpr int kQvel = 12;
constexpr double kCtrlCostWeight = 1e-3;
constexpr double kHealthyReward = 1.0;
constexpr double kResetNoise = 5e-3;
constexpr double kVelClip = 10.0;

class HopperTask : public Task {
 public:
  HopperTask() {
    spec_.id = "hopper";
    spec_.gym_id = "Hopper-v3";
    spec_.model_file = "hopper.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 3;
    spec_.extra_dim = 1 + kNv;
    spec_.frame_skip = 4;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = 1.0;
    spec_.act_low.assign(3, -1.0);
    spec_.act_high.assign(3, 1.0);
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
    std::copy_n(data->qvel, kNv, s.begin() + kQvel);
  }

  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override {
    const double x_velocity = internal::StepVelocity(s, s_next, kRootX, dt);
    const double ctrl = internal::SquaredNorm(a);
    // Gym v3 pays the healthy reward on the terminating step too
    // (terminate_when_unhealthy).
    return x_velocity + kHealthyReward - kCtrlCostWeight * ctrl;
  }

  bool Terminated(std::span<const double> s) const override {
    const double z = s[0];
    const double angle = s[1];
    // (qpos[2:], qvel) all inside (-100, 100); NaN fails every comparison.
    for (int i = 1; i < kNq - 1; ++i) {
      if (!(std::abs(s[i]) < 100.0)) return true;
    }
    for (int i = 0; i < kNv; ++i) {
      if (!(std::abs(s[kQvel + i]) < 100.0)) return true;
    }
    return !(z > 0.7 && angle > -0.2 && angle < 0.2);
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeHopperTask() {
  return std::make_unique<HopperTask>();
}

}  // namespace shrinkrl
