// What every built-in task states, as one suite over a table with a row per
// task: the spec and the model Gym declares, the model state as the declared
// layout of mjData, the step's reward and termination as r(s, a, s') and
// done(s') of those states, the time limit, the reset distribution and
// determinism. A new task is a new row. What only one task has (its reward
// and termination formulas against mjData, its own termination conditions,
// its placements) is in tests/common/envs/<task>_test.cc.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <memory>
#include <ostream>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "common/envs/env.h"
#include "common/envs/task.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

// Any MuJoCo error or warning callback fails the test.
const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// A reset noise as the task file declares it (proto::Noise), or none.
struct Noise {
  enum Kind { kNone, kUniform, kNormal };
  Kind kind = kNone;
  double scale = 0.0;
};
constexpr Noise Uniform(double scale) { return {Noise::kUniform, scale}; }
constexpr Noise Normal(double scale) { return {Noise::kNormal, scale}; }

// A model state computed here from mjData, independently of the task layer:
// each entry with the relative tolerance it is compared to (0: bit for bit).
struct ExpectedState {
  std::vector<double> value;
  std::vector<double> tolerance;

  // v[0, n), each clamped to [-clip, clip] when clip > 0.
  ExpectedState& Add(const double* v, int n, double clip = 0.0) {
    for (int i = 0; i < n; ++i) {
      Add(clip > 0.0 ? std::clamp(v[i], -clip, clip) : v[i]);
    }
    return *this;
  }
  ExpectedState& Add(double v) { return Near(v, 0.0); }
  ExpectedState& Near(double v, double relative_tolerance) {
    value.push_back(v);
    tolerance.push_back(relative_tolerance);
    return *this;
  }
  ExpectedState& Cos(const double* v, int n) {
    for (int i = 0; i < n; ++i) Add(std::cos(v[i]));
    return *this;
  }
  ExpectedState& Sin(const double* v, int n) {
    for (int i = 0; i < n; ++i) Add(std::sin(v[i]));
    return *this;
  }
};

using StateFn = std::function<ExpectedState(const mjModel* m, const mjData* d)>;

// The action of step t from model state s.
using PolicyFn =
    std::function<std::vector<double>(int t, std::span<const double> s)>;

PolicyFn Zero(int act_dim) {
  return [act_dim](int, std::span<const double>) {
    return std::vector<double>(act_dim, 0.0);
  };
}

PolicyFn Sine(int act_dim, double amplitude) {
  return [act_dim, amplitude](int t, std::span<const double>) {
    return testing::SineAction(t, act_dim, amplitude);
  };
}

// qpos0: `head`, then `zeros` zeros.
std::vector<double> Qpos0(std::initializer_list<double> head, int zeros) {
  std::vector<double> q(head);
  q.resize(q.size() + zeros, 0.0);
  return q;
}

int Id(const mjModel* m, mjtObj type, const char* name) {
  return mj_name2id(m, type, name);
}

// Gym's mass_center: body masses times xipos.
double MassCenter(const mjModel* m, const mjData* d, int axis) {
  double mass = 0.0;
  double sum = 0.0;
  for (int b = 0; b < m->nbody; ++b) {
    mass += m->body_mass[b];
    sum += m->body_mass[b] * d->xipos[3 * b + axis];
  }
  return sum / mass;
}

struct TaskRow {
  // The spec: Gym's.
  std::string id = "";
  std::string gym_id = "";
  int obs_dim = 0;
  int act_dim = 0;
  int model_state_dim = 0;
  int frame_skip = 0;
  int max_episode_steps = 0;
  double act_limit = 0.0;  // The action range is [-act_limit, act_limit].
  std::vector<int> translation_indices = {};

  // The model: Gym's XML.
  int nq = 0;
  int nv = 0;
  double timestep = 0.0;
  double dt = 0.0;  // The control step Gym's reward formulas divide by.
  mjtIntegrator integrator = mjINT_EULER;
  std::vector<double> qpos0 = {};
  // The other options and parameters the XML sets that Gym's task depends
  // on (EXPECTs on the model).
  std::function<void(const mjModel* m)> expect_physics = nullptr;

  // The model state the task file declares, from mjData.
  StateFn state = nullptr;
  // The trajectories step under SineAction(t, act_dim, action_amplitude):
  // beyond the action range, so that clipping is exercised.
  double action_amplitude = 0.0;
  bool terminates = true;

  // The reset distribution. Quaternion entries (MuJoCo normalises them) and
  // placed entries (the task's own test checks them) carry no noise check.
  Noise qpos_noise = {};
  Noise qvel_noise = {};
  int quaternion = -1;  // qpos index of a free joint's quaternion, or -1.
  std::vector<int> placed_qpos = {};
  std::vector<int> zero_qvel = {};  // qvel entries reset to exactly 0.

  // An episode that lasts max_episode_steps without terminating:
  // Env(task, hold_seed, hold_noise) under `hold`, on the model without
  // gravity when hold_without_gravity.
  PolicyFn hold = nullptr;
  uint64_t hold_seed = 0;
  double hold_noise = 0.0;
  bool hold_without_gravity = false;
};

void PrintTo(const TaskRow& row, std::ostream* os) { *os << row.id; }

const std::vector<TaskRow>& Tasks() {
  static const auto* const kTasks = new std::vector<TaskRow>{
      {
          .id = "hopper",
          .gym_id = "Hopper-v3",
          .obs_dim = 11,
          .act_dim = 3,
          .model_state_dim = 18,
          .frame_skip = 4,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .translation_indices = {11},
          .nq = 6,
          .nv = 6,
          .timestep = 0.002,
          .dt = 0.008,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({0.0, 1.25}, 4),  // rootz ref: the torso height.
          .expect_physics =
              [](const mjModel* m) {
                for (int i = 0; i < 3; ++i) {
                  EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 200.0);
                }
                EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.0);  // The root.
                EXPECT_DOUBLE_EQ(m->dof_armature[3], 1.0);
                EXPECT_DOUBLE_EQ(m->dof_damping[3], 1.0);
              },
          .state =
              [](const mjModel*, const mjData* d) {
                return ExpectedState()
                    .Add(d->qpos + 1, 5)
                    .Add(d->qvel, 6, 10.0)
                    .Add(d->qpos[0])
                    .Add(d->qvel, 6);
              },
          .action_amplitude = 1.2,
          .qpos_noise = Uniform(5e-3),
          .qvel_noise = Uniform(5e-3),
          // A PD hold of the joints at 0 keeps the hopper on its foot.
          .hold =
              [](int, std::span<const double> s) {
                std::vector<double> a(3);
                for (int j = 0; j < 3; ++j) {
                  a[j] = -2.0 * s[2 + j] - 0.2 * s[8 + j];
                }
                return a;
              },
      },
      {
          .id = "walker2d",
          .gym_id = "Walker2d-v3",
          .obs_dim = 17,
          .act_dim = 6,
          .model_state_dim = 18,
          .frame_skip = 4,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .translation_indices = {17},
          .nq = 9,
          .nv = 9,
          .timestep = 0.002,
          .dt = 0.008,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({0.0, 1.25}, 7),
          .expect_physics =
              [](const mjModel* m) {
                for (int i = 0; i < 6; ++i) {
                  EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 100.0);
                }
                EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.0);  // The root.
                EXPECT_DOUBLE_EQ(m->dof_armature[3], 0.01);
                EXPECT_DOUBLE_EQ(m->dof_damping[3], 0.1);
              },
          .state =
              [](const mjModel*, const mjData* d) {
                return ExpectedState()
                    .Add(d->qpos + 1, 8)
                    .Add(d->qvel, 9, 10.0)
                    .Add(d->qpos[0]);
              },
          .action_amplitude = 1.2,
          .qpos_noise = Uniform(5e-3),
          .qvel_noise = Uniform(5e-3),
          // Balancing the walker takes a controller; without gravity it
          // simply stays upright.
          .hold = Zero(6),
          .hold_without_gravity = true,
      },
      {
          .id = "halfcheetah",
          .gym_id = "HalfCheetah-v3",
          .obs_dim = 17,
          .act_dim = 6,
          .model_state_dim = 18,
          .frame_skip = 5,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .translation_indices = {17},
          .nq = 9,
          .nv = 9,
          .timestep = 0.01,
          .dt = 0.05,
          .integrator = mjINT_EULER,
          .qpos0 = Qpos0({}, 9),
          .expect_physics =
              [](const mjModel* m) {
                double mass = 0;
                for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
                EXPECT_NEAR(mass, 14.0, 1e-9);  // settotalmass.
              },
          .state =
              [](const mjModel*, const mjData* d) {
                return ExpectedState()
                    .Add(d->qpos + 1, 8)
                    .Add(d->qvel, 9)
                    .Add(d->qpos[0]);
              },
          .action_amplitude = 1.2,
          .terminates = false,
          .qpos_noise = Uniform(0.1),
          .qvel_noise = Normal(0.1),
          .hold = Sine(6, 1.2),
          .hold_seed = 11,
          .hold_noise = 1.0,
      },
      {
          .id = "swimmer",
          .gym_id = "Swimmer-v3",
          .obs_dim = 8,
          .act_dim = 2,
          .model_state_dim = 9,
          .frame_skip = 4,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .translation_indices = {8},
          .nq = 5,
          .nv = 5,
          .timestep = 0.01,
          .dt = 0.04,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({}, 5),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_EQ(m->opt.viscosity, 0.1);
                EXPECT_EQ(m->opt.density, 4000.0);
              },
          .state =
              [](const mjModel*, const mjData* d) {
                return ExpectedState()
                    .Add(d->qpos + 2, 3)
                    .Add(d->qvel, 5)
                    .Add(d->qpos[0]);
              },
          .action_amplitude = 1.2,
          .terminates = false,
          .qpos_noise = Uniform(0.1),
          .qvel_noise = Uniform(0.1),
          .hold = Sine(2, 1.2),
          .hold_seed = 11,
          .hold_noise = 1.0,
      },
      {
          .id = "reacher",
          .gym_id = "Reacher-v2",
          .obs_dim = 11,
          .act_dim = 2,
          .model_state_dim = 11,
          .frame_skip = 2,
          .max_episode_steps = 50,
          .act_limit = 1.0,
          .nq = 4,
          .nv = 4,
          .timestep = 0.01,
          .dt = 0.02,
          .integrator = mjINT_RK4,
          .qpos0 = {0.0, 0.0, 0.1, -0.1},  // The target slides' ref.
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_DOUBLE_EQ(m->actuator_gear[0], 200.0);
                EXPECT_DOUBLE_EQ(m->dof_armature[0], 1.0);
                EXPECT_DOUBLE_EQ(m->dof_damping[1], 1.0);
                EXPECT_DOUBLE_EQ(m->dof_armature[2], 0.0);
                EXPECT_FALSE(m->jnt_limited[0]);
                EXPECT_TRUE(m->jnt_limited[1]);
              },
          .state =
              [](const mjModel* m, const mjData* d) {
                const int tip = Id(m, mjOBJ_BODY, "fingertip");
                const int target = Id(m, mjOBJ_BODY, "target");
                ExpectedState e;
                e.Cos(d->qpos, 2).Sin(d->qpos, 2).Add(d->qpos + 2, 2);
                e.Add(d->qvel, 2);
                for (int k = 0; k < 3; ++k) {
                  e.Add(d->xpos[3 * tip + k] - d->xpos[3 * target + k]);
                }
                return e;
              },
          .action_amplitude = 1.2,
          .terminates = false,
          .qpos_noise = Uniform(0.1),
          .qvel_noise = Uniform(0.005),
          .placed_qpos = {2, 3},
          .zero_qvel = {2, 3},
          .hold = Sine(2, 1.2),
          .hold_seed = 9,
          .hold_noise = 1.0,
      },
      {
          .id = "ant",
          .gym_id = "Ant-v3",
          .obs_dim = 27,
          .act_dim = 8,
          .model_state_dim = 29,
          .frame_skip = 5,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .translation_indices = {27, 28},
          .nq = 15,
          .nv = 14,
          .timestep = 0.01,
          .dt = 0.05,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({0.0, 0.0, 0.75, 1.0, 0.0, 0.0, 0.0}, 8),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_EQ(m->nbody, 14);
                for (int i = 0; i < 8; ++i) {
                  EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 150.0);
                }
                EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.0);
                EXPECT_DOUBLE_EQ(m->dof_armature[6], 1.0);
                EXPECT_DOUBLE_EQ(m->dof_damping[6], 1.0);
                // Gym's actuator order starts with the back right leg.
                EXPECT_EQ(m->actuator_trnid[0], Id(m, mjOBJ_JOINT, "hip_4"));
              },
          .state =
              [](const mjModel* m, const mjData* d) {
                const int torso = Id(m, mjOBJ_BODY, "torso");
                return ExpectedState()
                    .Add(d->qpos + 2, 13)
                    .Add(d->qvel, 14)
                    .Add(d->xpos + 3 * torso, 2);
              },
          .action_amplitude = 1.3,
          .qpos_noise = Uniform(0.1),
          .qvel_noise = Normal(0.1),
          .quaternion = 3,
          // At rest, the ant stands on its legs.
          .hold = Zero(8),
          .hold_seed = 11,
          .hold_noise = 1.0,
      },
      {
          .id = "humanoid",
          .gym_id = "Humanoid-v3",
          .obs_dim = 376,
          .act_dim = 17,
          .model_state_dim = 378,
          .frame_skip = 5,
          .max_episode_steps = 1000,
          .act_limit = 0.4,
          .translation_indices = {376, 377},
          .nq = 24,
          .nv = 23,
          .timestep = 0.003,
          .dt = 0.015,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({0.0, 0.0, 1.4, 1.0, 0.0, 0.0, 0.0}, 17),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_EQ(m->nbody, 14);
                EXPECT_EQ(m->ntendon, 2);
                EXPECT_EQ(m->opt.solver, mjSOL_PGS);
                EXPECT_EQ(m->opt.iterations, 50);
                const int hip_y = Id(m, mjOBJ_ACTUATOR, "right_hip_y");
                EXPECT_DOUBLE_EQ(m->actuator_gear[6 * hip_y], 300.0);
              },
          // cfrc_ext, which the task computes from the contacts, is what
          // mj_rnePostConstraint gives.
          .state =
              [](const mjModel* m, const mjData* d) {
                ExpectedState e;
                e.Add(d->qpos + 2, 22).Add(d->qvel, 23).Add(d->cinert, 140);
                e.Add(d->cvel, 84).Add(d->qfrc_actuator, 23);
                for (double f : testing::ReferenceCfrcExt(m, d))
                  e.Near(f, 1e-9);
                // The library may fuse the centre of mass' multiply-adds.
                return e.Near(MassCenter(m, d, 0), 1e-12)
                    .Near(MassCenter(m, d, 1), 1e-12);
              },
          .action_amplitude = 0.5,
          .qpos_noise = Uniform(0.01),
          .qvel_noise = Uniform(0.01),
          .quaternion = 3,
          .hold = Zero(17),
          .hold_without_gravity = true,
      },
      {
          .id = "pusher",
          .gym_id = "Pusher-v2",
          .obs_dim = 23,
          .act_dim = 7,
          .model_state_dim = 23,
          .frame_skip = 5,
          .max_episode_steps = 100,
          .act_limit = 2.0,
          .nq = 11,
          .nv = 11,
          .timestep = 0.01,
          .dt = 0.05,
          .integrator = mjINT_EULER,
          .qpos0 = Qpos0({}, 11),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_EQ(m->opt.iterations, 20);
                EXPECT_DOUBLE_EQ(m->opt.gravity[2], 0.0);
                EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.04);
                EXPECT_DOUBLE_EQ(m->dof_damping[2], 0.1);
                EXPECT_DOUBLE_EQ(m->dof_damping[7], 0.5);
                EXPECT_EQ(Id(m, mjOBJ_JOINT, "obj_slidey"), 7);
              },
          .state =
              [](const mjModel* m, const mjData* d) {
                const int tip = Id(m, mjOBJ_BODY, "tips_arm");
                const int object = Id(m, mjOBJ_BODY, "object");
                const int goal = Id(m, mjOBJ_BODY, "goal");
                return ExpectedState()
                    .Add(d->qpos, 7)
                    .Add(d->qvel, 7)
                    .Add(d->xpos + 3 * tip, 3)
                    .Add(d->xpos + 3 * object, 3)
                    .Add(d->xpos + 3 * goal, 3);
              },
          .action_amplitude = 2.5,
          .terminates = false,
          // No qpos noise: the arm starts at qpos0 exactly.
          .qvel_noise = Uniform(0.005),
          .placed_qpos = {7, 8},
          .zero_qvel = {7, 8, 9, 10},
          .hold = Sine(7, 2.5),
          .hold_seed = 9,
          .hold_noise = 1.0,
      },
      {
          .id = "inverted_pendulum",
          .gym_id = "InvertedPendulum-v2",
          .obs_dim = 4,
          .act_dim = 1,
          .model_state_dim = 4,
          .frame_skip = 2,
          .max_episode_steps = 1000,
          .act_limit = 3.0,
          .nq = 2,
          .nv = 2,
          .timestep = 0.02,
          .dt = 0.04,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({}, 2),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_DOUBLE_EQ(m->actuator_gear[0], 100.0);
                EXPECT_TRUE(m->actuator_ctrllimited[0]);
                EXPECT_DOUBLE_EQ(m->dof_damping[0], 1.0);
                EXPECT_DOUBLE_EQ(m->dof_damping[1], 1.0);
              },
          .state =
              [](const mjModel*, const mjData* d) {
                return ExpectedState().Add(d->qpos, 2).Add(d->qvel, 2);
              },
          .action_amplitude = 3.6,
          .qpos_noise = Uniform(0.01),
          .qvel_noise = Uniform(0.01),
          // Without gravity the upright pole at rest stays up.
          .hold = Zero(1),
          .hold_without_gravity = true,
      },
      {
          .id = "inverted_double_pendulum",
          .gym_id = "InvertedDoublePendulum-v2",
          .obs_dim = 11,
          .act_dim = 1,
          .model_state_dim = 15,
          .frame_skip = 5,
          .max_episode_steps = 1000,
          .act_limit = 1.0,
          .nq = 3,
          .nv = 3,
          .timestep = 0.01,
          .dt = 0.05,
          .integrator = mjINT_RK4,
          .qpos0 = Qpos0({}, 3),
          .expect_physics =
              [](const mjModel* m) {
                EXPECT_DOUBLE_EQ(m->opt.gravity[0], 1e-5);
                EXPECT_DOUBLE_EQ(m->actuator_gear[0], 500.0);
                for (int i = 0; i < 3; ++i) {
                  EXPECT_DOUBLE_EQ(m->dof_damping[i], 0.05);
                }
                EXPECT_GE(Id(m, mjOBJ_SITE, "tip"), 0);
              },
          .state =
              [](const mjModel* m, const mjData* d) {
                const int tip = Id(m, mjOBJ_SITE, "tip");
                return ExpectedState()
                    .Add(d->qpos[0])
                    .Sin(d->qpos + 1, 2)
                    .Cos(d->qpos + 1, 2)
                    .Add(d->qvel, 3, 10.0)
                    .Add(d->qfrc_constraint, 3, 10.0)
                    .Add(d->site_xpos[3 * tip])
                    .Add(d->site_xpos[3 * tip + 2])
                    .Add(d->qvel + 1, 2);
              },
          .action_amplitude = 1.2,
          .qpos_noise = Uniform(0.1),
          .qvel_noise = Normal(0.1),
          // Without gravity the upright poles at rest stay up.
          .hold = Zero(1),
          .hold_without_gravity = true,
      },
  };
  return *kTasks;
}

std::vector<TaskRow> TasksThatNeverTerminate() {
  std::vector<TaskRow> rows;
  std::copy_if(Tasks().begin(), Tasks().end(), std::back_inserter(rows),
               [](const TaskRow& row) { return !row.terminates; });
  return rows;
}

// The model state s is `expected`, entry by entry.
void ExpectState(std::span<const double> s, const ExpectedState& expected) {
  ASSERT_EQ(s.size(), expected.value.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const double e = expected.value[i];
    if (expected.tolerance[i] == 0.0) {
      ASSERT_EQ(s[i], e) << "s[" << i << "]";
    } else {
      ASSERT_NEAR(s[i], e, expected.tolerance[i] * (1 + std::abs(e)))
          << "s[" << i << "]";
    }
  }
}

// Over `values` drawn from `noise` at `scale`: uniform ones lie in
// [-s, s] and fill it (the largest beyond 0.95 s); normal ones have a mean
// within 0.1 s of 0 and a mean square within 10% of s^2 (so a standard
// deviation within 6% of s); without noise all are 0.
void ExpectDrawnFrom(const Noise& noise, double scale,
                     const std::vector<double>& values) {
  ASSERT_GT(values.size(), 1000u);
  const double s = noise.scale * scale;
  double largest = 0.0, sum = 0.0, sum_sq = 0.0;
  for (double v : values) {
    largest = std::max(largest, std::abs(v));
    sum += v;
    sum_sq += v * v;
  }
  switch (noise.kind) {
    case Noise::kNone:
      EXPECT_EQ(largest, 0.0);
      break;
    case Noise::kUniform:
      EXPECT_LE(largest, s);
      EXPECT_GT(largest, 0.95 * s) << "noise scale " << scale << " not applied";
      break;
    case Noise::kNormal:
      EXPECT_NEAR(sum / values.size(), 0.0, 0.1 * s);
      EXPECT_NEAR(sum_sq / values.size(), s * s, 0.1 * s * s);
      break;
  }
}

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// The task's model file with gravity set to 0 (an attribute of <option>).
std::string ModelWithoutGravity(const std::string& model_file) {
  std::ifstream in(model_file);
  std::stringstream xml;
  xml << in.rdbuf();
  std::string text = xml.str();
  const size_t option = text.find("<option");
  EXPECT_NE(option, std::string::npos) << model_file;
  if (option == std::string::npos) return model_file;
  const size_t end = text.find('>', option);
  const size_t gravity = text.find("gravity=\"", option);
  if (gravity < end) {
    const size_t value = gravity + 9;
    text.replace(value, text.find('"', value) - value, "0 0 0");
  } else {
    text.insert(option + 7, " gravity=\"0 0 0\"");
  }
  const std::string path =
      testing::MakeTempDir("task_table_test") + "/no_gravity.xml";
  std::ofstream(path) << text;
  return path;
}

class TaskTableTest : public ::testing::TestWithParam<TaskRow> {
 protected:
  void SetUp() override {
    task_ = testing::LoadTaskOrFail(GetParam().id);
    ASSERT_NE(task_, nullptr);
  }

  std::vector<double> Action(int t) const {
    return testing::SineAction(t, GetParam().act_dim,
                               GetParam().action_amplitude);
  }

  std::shared_ptr<const LoadedTask> task_;
};

TEST_P(TaskTableTest, SpecHasGymDimensions) {
  const TaskRow& row = GetParam();
  const TaskSpec& spec = task_->spec();
  EXPECT_EQ(spec.id, row.id);
  EXPECT_EQ(spec.gym_id, row.gym_id);
  EXPECT_EQ(spec.obs_dim, row.obs_dim);
  EXPECT_EQ(spec.act_dim, row.act_dim);
  EXPECT_EQ(spec.model_state_dim(), row.model_state_dim);
  EXPECT_EQ(spec.frame_skip, row.frame_skip);
  EXPECT_EQ(spec.max_episode_steps, row.max_episode_steps);
  EXPECT_EQ(spec.translation_indices, row.translation_indices);
  EXPECT_EQ(spec.act_low, std::vector<double>(row.act_dim, -row.act_limit));
  EXPECT_EQ(spec.act_high, std::vector<double>(row.act_dim, row.act_limit));
}

TEST_P(TaskTableTest, LoadsByItsGymIdInAnyCase) {
  const TaskRow& row = GetParam();
  for (const std::string& name :
       {absl::AsciiStrToLower(row.gym_id), absl::AsciiStrToUpper(row.gym_id)}) {
    auto task = LoadedTask::Load(name);
    ASSERT_TRUE(task.ok()) << name << ": " << task.status();
    EXPECT_EQ((*task)->spec().id, row.id) << name;
  }
}

TEST_P(TaskTableTest, ModelHasGymDimensionsTimestepAndInitialPose) {
  const TaskRow& row = GetParam();
  const mjModel* m = task_->model();
  EXPECT_EQ(m->nq, row.nq);
  EXPECT_EQ(m->nv, row.nv);
  EXPECT_EQ(m->nu, row.act_dim);
  EXPECT_EQ(m->opt.timestep, row.timestep);
  EXPECT_EQ(m->opt.integrator, row.integrator);
  EXPECT_DOUBLE_EQ(task_->dt(), row.dt);
  EXPECT_EQ(std::vector<double>(m->qpos0, m->qpos0 + m->nq), row.qpos0);
}

TEST_P(TaskTableTest, ModelHasGymPhysicsParameters) {
  GetParam().expect_physics(task_->model());
}

TEST_P(TaskTableTest, StepsWithoutMujocoWarningsOrErrors) {
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task_, 7, 1.0, 300, [this](int t) { return Action(t); });
  EXPECT_EQ(steps.size(), 300u);
}

// After each reset and step, over episodes that end.
TEST_P(TaskTableTest, ModelStateIsTheDeclaredLayoutOfMjData) {
  const mjModel* m = task_->model();
  Env env(task_, 5, 1.0);
  std::vector<double> s(env.spec().model_state_dim());
  env.Reset(s);
  ASSERT_NO_FATAL_FAILURE(ExpectState(s, GetParam().state(m, env.data())));
  for (int t = 0; t < 200; ++t) {
    const StepResult r = env.Step(Action(t), s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_NO_FATAL_FAILURE(ExpectState(s, GetParam().state(m, env.data())))
        << "step " << t;
    if (r.terminated || r.truncated) env.Reset(s);
  }
}

// Velocities beyond 10, where some tasks clip and others do not.
TEST_P(TaskTableTest, ModelStateIsTheDeclaredLayoutAtVelocitiesBeyondTen) {
  const mjModel* m = task_->model();
  // Reset noise of 20 times the task's qvel noise.
  Env env(task_, 5, 20.0 / GetParam().qvel_noise.scale);
  std::vector<double> s(env.spec().model_state_dim());
  env.Reset(s);
  ASSERT_NO_FATAL_FAILURE(ExpectState(s, GetParam().state(m, env.data())));
  int beyond_ten = 0;
  for (int i = 0; i < m->nv; ++i) {
    beyond_ten += std::abs(env.data()->qvel[i]) > 10.0;
  }
  EXPECT_GT(beyond_ten, 0);
}

// Env's reward and terminated are r(s, a, s') and done(s') of the model
// states, with the action clipped to the range.
TEST_P(TaskTableTest, StepRewardAndTerminationAreThoseOfTheModelStates) {
  const Task& task = task_->task();
  Env env(task_, 11, 1.0);
  std::vector<double> s(env.spec().model_state_dim());
  std::vector<double> s_next(s.size());
  env.Reset(s);
  for (int t = 0; t < 300; ++t) {
    const std::vector<double> a = Action(t);
    const StepResult r = env.Step(a, s_next);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const std::vector<double> clipped =
        testing::ClipToActionRange(task_->spec(), a);
    ASSERT_EQ(r.reward, task.Reward(s, clipped, s_next, task_->dt()))
        << "step " << t;
    ASSERT_EQ(r.terminated, task.Terminated(s_next)) << "step " << t;
    s = s_next;
    if (r.terminated || r.truncated) env.Reset(s);
  }
}

TEST_P(TaskTableTest, TruncatesAtTheTimeLimitWhenItNeverFalls) {
  const TaskRow& row = GetParam();
  std::shared_ptr<const LoadedTask> task = task_;
  if (row.hold_without_gravity) {
    auto loaded = LoadedTask::LoadWithModel(
        row.id, ModelWithoutGravity(task_->spec().model_file));
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    task = *loaded;
  }
  Env env(task, row.hold_seed, row.hold_noise);
  std::vector<double> s(env.spec().model_state_dim());
  env.Reset(s);
  for (int t = 0; t < row.max_episode_steps; ++t) {
    const StepResult r = env.Step(row.hold(t, s), s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_FALSE(r.terminated) << "step " << t;
    ASSERT_EQ(r.truncated, t == row.max_episode_steps - 1) << "step " << t;
  }
}

// qpos - qpos0 at noise scales 0.5, 1 and 3; a free joint's quaternion is
// normalised instead.
TEST_P(TaskTableTest, ResetQposNoiseFollowsTheGymDistribution) {
  const TaskRow& row = GetParam();
  const mjModel* m = task_->model();
  for (double scale : {0.5, 1.0, 3.0}) {
    SCOPED_TRACE(::testing::Message() << "noise scale " << scale);
    Env env(task_, 5, scale);
    std::vector<double> s(env.spec().model_state_dim());
    std::vector<double> deviations;
    for (int k = 0; k < 2000; ++k) {
      env.Reset(s);
      const double* q = env.data()->qpos;
      for (int i = 0; i < m->nq; ++i) {
        const bool in_quaternion = row.quaternion >= 0 && i >= row.quaternion &&
                                   i < row.quaternion + 4;
        if (in_quaternion || Contains(row.placed_qpos, i)) continue;
        deviations.push_back(q[i] - m->qpos0[i]);
      }
      if (row.quaternion >= 0) {
        const double* quat = q + row.quaternion;
        ASSERT_NEAR(std::hypot(std::hypot(quat[0], quat[1]),
                               std::hypot(quat[2], quat[3])),
                    1.0, 1e-12);
      }
    }
    ExpectDrawnFrom(row.qpos_noise, scale, deviations);
  }
}

// qvel at noise scales 0.5, 1 and 3; the zero_qvel entries stay at 0.
TEST_P(TaskTableTest, ResetQvelNoiseFollowsTheGymDistribution) {
  const TaskRow& row = GetParam();
  const mjModel* m = task_->model();
  for (double scale : {0.5, 1.0, 3.0}) {
    SCOPED_TRACE(::testing::Message() << "noise scale " << scale);
    Env env(task_, 5, scale);
    std::vector<double> s(env.spec().model_state_dim());
    std::vector<double> velocities;
    for (int k = 0; k < 2000; ++k) {
      env.Reset(s);
      const double* v = env.data()->qvel;
      for (int i = 0; i < m->nv; ++i) {
        if (Contains(row.zero_qvel, i)) {
          ASSERT_EQ(v[i], 0.0) << "qvel[" << i << "]";
        } else {
          velocities.push_back(v[i]);
        }
      }
    }
    ExpectDrawnFrom(row.qvel_noise, scale, velocities);
  }
}

// With noise scale 0, Reset leaves qpos at qpos0 (placed entries aside) and
// qvel at 0.
TEST_P(TaskTableTest, ZeroNoiseResetIsExactlyQpos0AtRest) {
  const mjModel* m = task_->model();
  Env quiet(task_, 5, 0.0);
  std::vector<double> s(quiet.spec().model_state_dim());
  quiet.Reset(s);
  for (int i = 0; i < m->nq; ++i) {
    if (Contains(GetParam().placed_qpos, i)) continue;
    EXPECT_EQ(quiet.data()->qpos[i], m->qpos0[i]) << "qpos[" << i << "]";
  }
  for (int i = 0; i < m->nv; ++i) {
    EXPECT_EQ(quiet.data()->qvel[i], 0.0) << "qvel[" << i << "]";
  }
}

TEST_P(TaskTableTest, AnotherSeedStartsElsewhere) {
  Env a(task_, 42, 1.0);
  Env b(task_, 43, 1.0);
  std::vector<double> sa(a.spec().model_state_dim());
  std::vector<double> sb(b.spec().model_state_dim());
  a.Reset(sa);
  b.Reset(sb);
  EXPECT_NE(sa, sb);
}

TEST_P(TaskTableTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  testing::ExpectBitIdenticalTrajectories(task_, 9, 300,
                                          [this](int t) { return Action(t); });
}

INSTANTIATE_TEST_SUITE_P(Builtin, TaskTableTest, ::testing::ValuesIn(Tasks()),
                         [](const auto& info) { return info.param.id; });

// The tasks without a termination condition.
class NeverTerminatingTaskTest : public TaskTableTest {};

TEST_P(NeverTerminatingTaskTest, NeverTerminates) {
  const Task& task = task_->task();
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task_, 11, 1.0, 1000, [this](int t) { return Action(t); });
  ASSERT_EQ(steps.size(), 1000u);
  for (size_t t = 0; t < steps.size(); ++t) {
    ASSERT_FALSE(steps[t].result.terminated) << "step " << t;
    ASSERT_FALSE(task.Terminated(steps[t].state)) << "step " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(Builtin, NeverTerminatingTaskTest,
                         ::testing::ValuesIn(TasksThatNeverTerminate()),
                         [](const auto& info) { return info.param.id; });

}  // namespace
}  // namespace shrinkrl
