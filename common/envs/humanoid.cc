// Humanoid (Gym Humanoid-v3, contact cost included): walk forward in +x.
// Model file assets/humanoid.xml. Model state = [obs (376) | com x, com y]:
// the forward reward differences the whole-body centre of mass, which the
// observation omits; both are translations. The contact cost reads cfrc_ext
// from the observation of the next state.
//
// cfrc_ext: MuJoCo 2.2's mj_step leaves it stale (only mj_rnePostConstraint
// fills it), and EncodeModelState gets a const mjData, so the task computes
// the external forces itself from the contacts, the same way
// mj_rnePostConstraint does (tested against it). This is correct whether or
// not Env calls mj_rnePostConstraint after stepping.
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

constexpr int kNq = 24;
constexpr int kNv = 23;
constexpr int kNu = 17;
constexpr int kNbody = 14;
constexpr int kCinert = (kNq - 2) + kNv;        // 45
constexpr int kCvel = kCinert + 10 * kNbody;    // 185
constexpr int kQfrcAct = kCvel + 6 * kNbody;    // 269
constexpr int kCfrcExt = kQfrcAct + kNv;        // 292
constexpr int kObsDim = kCfrcExt + 6 * kNbody;  // 376
constexpr int kComX = kObsDim;
constexpr int kComY = kObsDim + 1;
constexpr int kExtraDim = 2;
// Gym: uniform(-0.01, 0.01) on every qpos and qvel entry.
constexpr double kResetNoise = 0.01;
constexpr double kForwardWeight = 1.25;
constexpr double kHealthyReward = 5.0;
constexpr double kCtrlCostWeight = 0.1;
constexpr double kContactCostWeight = 5e-7;
constexpr double kMaxContactCost = 10.0;
constexpr double kMinZ = 1.0;
constexpr double kMaxZ = 2.0;

// The com-based external force (torque:force, about the subtree com of each
// body's root, world orientation) on every body: applied perturbations plus
// contact forces, as mj_rnePostConstraint computes cfrc_ext. The model has no
// equality constraints, whose forces mj_rnePostConstraint would also add.
void ExternalForces(const mjModel* m, const mjData* d, std::span<double> out) {
  std::fill(out.begin(), out.end(), 0.0);
  mjtNum f[6];
  mjtNum g[6];
  for (int b = 1; b < m->nbody; ++b) {
    const mjtNum* xfrc = d->xfrc_applied + 6 * b;
    bool zero = true;
    for (int k = 0; k < 6; ++k) zero = zero && xfrc[k] == 0;
    if (zero) continue;
    for (int k = 0; k < 3; ++k) {
      f[k] = xfrc[3 + k];
      f[3 + k] = xfrc[k];
    }
    mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[b],
                         d->xipos + 3 * b, nullptr);
    for (int k = 0; k < 6; ++k) out[6 * b + k] += g[k];
  }
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.efc_address < 0) continue;
    mjtNum local[6];
    mj_contactForce(m, d, i, local);  // force:torque in the contact frame.
    bool zero = true;
    for (int k = 0; k < 6; ++k) zero = zero && local[k] == 0;
    if (zero) continue;
    // To torque:force in world orientation (the frame's rows are its axes).
    mju_rotVecMatT(f, local + 3, con.frame);
    mju_rotVecMatT(f + 3, local, con.frame);
    const int body1 = m->geom_bodyid[con.geom1];
    const int body2 = m->geom_bodyid[con.geom2];
    if (body1 > 0) {
      mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[body1],
                           con.pos, nullptr);
      for (int k = 0; k < 6; ++k) out[6 * body1 + k] -= g[k];
    }
    if (body2 > 0) {
      mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[body2],
                           con.pos, nullptr);
      for (int k = 0; k < 6; ++k) out[6 * body2 + k] += g[k];
    }
  }
}

class HumanoidTask final : public Task {
 public:
  HumanoidTask() {
    spec_.id = "humanoid";
    spec_.gym_id = "Humanoid-v3";
    spec_.model_file = "humanoid.xml";
    spec_.obs_dim = kObsDim;
    spec_.act_dim = kNu;
    spec_.extra_dim = kExtraDim;
    spec_.frame_skip = 5;
    spec_.max_episode_steps = 1000;
    spec_.default_reset_noise = kResetNoise;
    spec_.act_low.assign(kNu, -0.4);
    spec_.act_high.assign(kNu, 0.4);
    spec_.translation_indices = {kComX, kComY};
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override {
    SHRINKRL_CHECK(model->nq == kNq && model->nv == kNv && model->nu == kNu &&
                       model->nbody == kNbody,
                   "humanoid: model does not match the task");
    mj_resetData(model, data);
    const double a = kResetNoise * noise_scale;
    internal::SetQposUniformNoise(model, data, kNq, a, rng);
    internal::SetQvelUniformNoise(data, kNv, a, rng);
    mj_forward(model, data);
  }

  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override {
    SHRINKRL_CHECK(state.size() == static_cast<size_t>(kObsDim + kExtraDim),
                   "humanoid: wrong model-state size");
    std::copy_n(data->qpos + 2, kNq - 2, state.begin());
    std::copy_n(data->qvel, kNv, state.begin() + (kNq - 2));
    std::copy_n(data->cinert, 10 * kNbody, state.begin() + kCinert);
    std::copy_n(data->cvel, 6 * kNbody, state.begin() + kCvel);
    std::copy_n(data->qfrc_actuator, kNv, state.begin() + kQfrcAct);
    ExternalForces(model, data, state.subspan(kCfrcExt, 6 * kNbody));
    // Gym's mass_center: body masses times xipos, as mj_step leaves them.
    double mass = 0.0;
    double cx = 0.0;
    double cy = 0.0;
    for (int b = 0; b < kNbody; ++b) {
      mass += model->body_mass[b];
      cx += model->body_mass[b] * data->xipos[3 * b + 0];
      cy += model->body_mass[b] * data->xipos[3 * b + 1];
    }
    state[kComX] = cx / mass;
    state[kComY] = cy / mass;
  }

  // 1.25 com_x_vel + 5 - 0.1 |a|^2 - min(5e-7 |cfrc_ext'|^2, 10). Gym's
  // control cost reads data.ctrl, which is the clipped action.
  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override {
    const double x_vel = internal::StepVelocity(s, s_next, kComX, dt);
    const double ctrl = internal::SquaredNorm(a);
    double contact = 0.0;
    for (int i = kCfrcExt; i < kObsDim; ++i) contact += s_next[i] * s_next[i];
    const double contact_cost =
        std::min(kContactCostWeight * contact, kMaxContactCost);
    return kForwardWeight * x_vel + kHealthyReward - kCtrlCostWeight * ctrl -
           contact_cost;
  }

  // Healthy: 1 < torso z < 2 (a NaN z is unhealthy too).
  bool Terminated(std::span<const double> s_next) const override {
    const double z = s_next[0];
    return !(kMinZ < z && z < kMaxZ);
  }

 private:
  TaskSpec spec_;
};

}  // namespace

std::unique_ptr<Task> MakeHumanoidTask() {
  return std::make_unique<HumanoidTask>();
}

}  // namespace shrinkrl
