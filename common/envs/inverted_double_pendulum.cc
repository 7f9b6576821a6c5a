// InvertedDoublePendulum (Gym InvertedDoublePendulum-v2): balance two poles
// in a chain on a cart. Model file assets/inverted_double_pendulum.xml.
// Model state = [obs (11) | tip x, tip z, qvel[1], qvel[2]]: the reward and
// termination need the tip site's world position and the unclipped hinge
// velocities, which the (clipped) observation lacks.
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

constexpr int kNq = 3;
constexpr int kNv = 3;
constexpr int kObsDim = 11;
// Extras, as indices into the model state.
constexpr int kTipX = kObsDim;
constexpr int kTipZ = kObsDim + 1;
constexpr int kV1 = kObsDim + 2;
constexpr int kV2 = kObsDim + 3;
constexpr int kExtraDim = 4;
// Gym: qpos + uniform(-0.1, 0.1), qvel = 0.1 * standard normal.
constexpr double kResetNoise = 0.1;
constexpr double kClip = 10.0;

class InvertedDoublePendulumTask final : public Task {
 public:
  InvertedDoublePendulumTask() {
    spec_.id = "inverted_double_pendulum";
    spec_.gym_id = "InvertedDoublePendulum-v2";
    spec_.model_file = "inverted_double_pendulum.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = 1;
    spec_.extra_dim = kExtraDim;
    spec_.frame_skip = 5;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = kResetNoise;
    spec_.act_low = {-1.0};
    spec_.act_high = {1.0};
    // The cart x is observed and the rail is limited, so nothing here is a
    // free translation.
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == 1 &&
                       model->nsite >= 1,
                   "inverted_double_pendulum: model does not match the task");
    mj_resetData(model, data);
    const double a = kResetNoise * noise_scale;
    internal::SetQposUniformNoise(model, data, kNq, a, rng);
    internal::SetQvelNormalNoise(data, kNv, a, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kObsDim + kExtraDim),
                   "inverted_double_pendulum: wrong model-state size");
    const double* qpos = data->qpos;
    state[0] = qpos[0];
    state[1] = std::sin(qpos[1]);
    state[2] = std::sin(qpos[2]);
    state[3] = std::cos(qpos[1]);
    state[4] = std::cos(qpos[2]);
    internal::CopyClipped(data->qvel, kClip, state.subspan(5, kNv));
    internal::CopyClipped(data->qfrc_constraint, kClip, state.subspan(8, kNv));
    // Gym reads site_xpos as mj_step leaves it (from the last forward pass
    // inside the step), so do we.
    const int tip = TipSite(model);
    state[kTipX] = data->site_xpos[3 * tip + 0];
    state[kTipZ] = data->site_xpos[3 * tip + 2];
    state[kV1] = data->qvel[1];
    state[kV2] = data->qvel[2];
  }

  // 10 - (0.01 x^2 + (y - 2)^2) - (1e-3 v1^2 + 5e-3 v2^2), all after the step.
  double Reward(std::span<const double> /*s*/, std::span<const double> /*a*/,
                std::span<const double> s_next, double /*dt*/) const override {
    const double x = s_next[kTipX];
    const double y = s_next[kTipZ];
    const double v1 = s_next[kV1];
    const double v2 = s_next[kV2];
    const double dist_penalty = 0.01 * x * x + (y - 2.0) * (y - 2.0);
    const double vel_penalty = 1e-3 * v1 * v1 + 5e-3 * v2 * v2;
    return 10.0 - dist_penalty - vel_penalty;
  }

  // Gym: y <= 1. Written as !(y > 1) so that a NaN tip also terminates.
  bool Terminated(std::span<const double> s_next) const override {
    return !(s_next[kTipZ] > 1.0);
  }

 private:
  static int TipSite(const mjModel* model) {
    return internal::RequireObjectId(
        model, mjOBJ_SITE, "tip",
        "inverted_double_pendulum: model has no site tip");
  }

  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeInvertedDoublePendulumTask() {
  return std::make_unique<InvertedDoublePendulumTask>();
}

}  // namespace shrinkrl
