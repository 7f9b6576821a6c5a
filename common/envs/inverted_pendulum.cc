// InvertedPendulum (Gym InvertedPendulum-v2, the same task as v4): keep a
// pole upright on a cart. Model file assets/inverted_pendulum.xml.
// Model state = observation = [qpos (2) | qvel (2)]; no extras, because the
// reward is a constant and termination reads only the pole angle.
#include <algorithm>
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

constexpr int kNq = 2;
constexpr int kNv = 2;
// Gym: uniform(-0.01, 0.01) on every qpos and qvel entry.
constexpr double kResetNoise = 0.01;
// |hinge angle| beyond this ends the episode.
constexpr double kMaxAngle = 0.2;

class InvertedPendulumTask final : public Task {
 public:
  InvertedPendulumTask() {
    spec_.id = "inverted_pendulum";
    spec_.gym_id = "InvertedPendulum-v2";
    spec_.model_file = "inverted_pendulum.xml";
    spec_.obs_dim = kNq + kNv;
    spec_.act_dim = 1;
    spec_.extra_dim = 0;
    spec_.frame_skip = 2;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = kResetNoise;
    spec_.act_low = {-3.0};
    spec_.act_high = {3.0};
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == 1,
                   "inverted_pendulum: model does not match the task");
    mj_resetData(model, data);
    const double a = kResetNoise * noise_scale;
    internal::SetQposUniformNoise(model, data, kNq, a, rng);
    internal::SetQvelUniformNoise(data, kNv, a, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* /*model*/, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kNq + kNv),
                   "inverted_pendulum: wrong model-state size");
    std::copy_n(data->qpos, kNq, state.begin());
    std::copy_n(data->qvel, kNv, state.begin() + kNq);
  }

  // +1 for every step, the terminating one included (as Gym).
  double Reward(std::span<const double> /*s*/, std::span<const double> /*a*/,
                std::span<const double> /*s_next*/,
                double /*dt*/) const override {
    return 1.0;
  }

  bool Terminated(std::span<const double> s_next) const override {
    if (internal::AnyNonFinite(s_next)) return true;
    return !(std::abs(s_next[1]) <= kMaxAngle);
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeInvertedPendulumTask() {
  return std::make_unique<InvertedPendulumTask>();
}

}  // namespace shrinkrl
