// Ant (Gym Ant-v3 dynamics and reward, v4's default 27-dimensional
// observation without contact forces): run forward in +x. Model file
// assets/ant.xml. Model state = [qpos[2:] (13) | qvel (14) | torso x, y]:
// the forward reward needs the absolute torso position, which the
// observation omits; both are translations.
#include <algorithm>
#include <memory>
#include <span>

#include "common/check.h"
#include "common/envs/task.h"
#include "common/envs/task_util.h"
#include "common/envs/tasks.h"
#include "common/random.h"

namespace shrinkrl {
namespace {

constexpr int kNq = 15;
constexpr int kNv = 14;
constexpr int kNu = 8;
constexpr int kObsDim = (kNq - 2) + kNv;  // 27
constexpr int kTorsoX = kObsDim;
constexpr int kTorsoY = kObsDim + 1;
constexpr int kExtraDim = 2;
// Gym: qpos + uniform(-0.1, 0.1), qvel = 0.1 * standard normal.
constexpr double kResetNoise = 0.1;
constexpr double kHealthyReward = 1.0;
constexpr double kCtrlCostWeight = 0.5;
constexpr double kMinZ = 0.2;
constexpr double kMaxZ = 1.0;

class AntTask final : public Task {
 public:
  AntTask() {
    spec_.id = "ant";
    spec_.gym_id = "Ant-v3";
    spec_.model_file = "ant.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = kNu;
    spec_.extra_dim = kExtraDim;
    spec_.frame_skip = 5;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = kResetNoise;
    spec_.act_low.assign(kNu, -1.0);
    spec_.act_high.assign(kNu, 1.0);
    spec_.translation_indices = {kTorsoX, kTorsoY};
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == kNu,
                   "ant: model does not match the task");
    mj_resetData(model, data);
    const double a = kResetNoise * noise_scale;
    // As Gym: the noise goes on the quaternion too (MuJoCo normalises it
    // where it is used).
    internal::SetQposUniformNoise(model, data, kNq, a, rng);
    internal::SetQvelNormalNoise(data, kNv, a, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kObsDim + kExtraDim),
                   "ant: wrong model-state size");
    std::copy_n(data->qpos + 2, kNq - 2, state.begin());
    std::copy_n(data->qvel, kNv, state.begin() + (kNq - 2));
    // Gym's forward velocity differences get_body_com("torso") = xpos, as
    // mj_step leaves it (from the last forward pass inside the step).
    const int torso = internal::RequireObjectId(model, mjOBJ_BODY, "torso",
                                                "ant: model has no body torso");
    state[kTorsoX] = data->xpos[3 * torso + 0];
    state[kTorsoY] = data->xpos[3 * torso + 1];
  }

  // x_vel + 1 - 0.5 |a|^2. With termination on, the healthy reward is paid
  // on every step, the terminating one included (as Gym).
  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override {
    const double x_vel = internal::StepVelocity(s, s_next, kTorsoX, dt);
    const double ctrl = internal::SquaredNorm(a);
    return x_vel + kHealthyReward - kCtrlCostWeight * ctrl;
  }

  // Unhealthy: any non-finite entry, or torso z outside [0.2, 1.0].
  bool Terminated(std::span<const double> s_next) const override {
    if (internal::AnyNonFinite(s_next)) return true;
    const double z = s_next[0];
    return !(kMinZ <= z && z <= kMaxZ);
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeAntTask() { return std::make_unique<AntTask>(); }

}  // namespace shrinkrl
