// Swimmer (Gym Swimmer-v3). Model state (9) = [obs (8) | extras (1)]:
//   s[0:3]  qpos[2:5]  (body rotation, two joint angles)
//   s[3:8]  qvel       (unclipped)
//   s[8]    qpos[0]    (x of the front tip; a translation coordinate)
// Never terminates; episodes end at the 1000-step limit.
#include <algorithm>
#include <memory>
#include <span>

#include "common/envs/task.h"
#include "common/envs/task_util.h"
#include "common/envs/tasks.h"

namespace shrinkrl {
namespace {

constexpr int kNq = 5;
constexpr int kNv = 5;
constexpr int kObsDim = 8;
constexpr int kRootX = 8;
constexpr double kCtrlCostWeight = 1e-4;
constexpr double kResetNoise = 0.1;

class SwimmerTask : public Task {
 public:
  SwimmerTask() {
    spec_.id = "swimmer";
    spec_.gym_id = "Swimmer-v3";
    spec_.model_file = "swimmer.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 2;
    spec_.extra_dim = 1;
    spec_.frame_skip = 4;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = 1.0;
    spec_.act_low.assign(2, -1.0);
    spec_.act_high.assign(2, 1.0);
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
    std::copy_n(data->qpos + 2, kNq - 2, s.begin());
    std::copy_n(data->qvel, kNv, s.begin() + (kNq - 2));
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

std::unique_ptr<Task> MakeSwimmerTask() {
  return std::make_unique<SwimmerTask>();
}

}  // namespace shrinkrl
