// HalfCheetah (Gym HalfCheetah-v3). Model state (18) = [obs (17) | extras]:
//   s[0:8]   qpos[1:9]  (rootz, rooty, bthigh, bshin, bfoot, fthigh, ...)
//   s[8:17]  qvel       (unclipped)
//   s[17]    qpos[0]    (root x; a translation coordinate)
// Never terminates; episodes end at the 1000-step limit.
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
constexpr double kCtrlCostWeight = 0.1;
constexpr double kResetNoise = 0.1;

class HalfCheetahTask : public Task {
 public:
  HalfCheetahTask() {
    spec_.id = "halfcheetah";
    spec_.gym_id = "HalfCheetah-v3";
    spec_.model_file = "half_cheetah.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 6;
    spec_.extra_dim = 1;
    spec_.frame_skip = 5;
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
    internal::SetQvelNormalNoise(data, model->nv, h, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> s) const override {
    std::copy_n(data->qpos + 1, kNq - 1, s.begin());
    std::copy_n(data->qvel, kNv, s.begin() + (kNq - 1));
    s[kRootX] = data->qpos[0];
  }

  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override {
    const double x_velocity = internal::StepVelocity(s, s_next, kRootX, dt);
    const double ctrl = internal::SquaredNorm(a);
    return x_velocity - kCtrlCostWeight * ctrl;
  }

  bool Terminated(std::span<const double> s_next) const override {
    return false;
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeHalfCheetahTask() {
  return std::make_unique<HalfCheetahTask>();
}

}  // namespace shrinkrl
