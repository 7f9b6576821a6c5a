// Small helpers of the task layer (common/envs/file_task.cc): reset
// noise, state encoding pieces and reward terms. Internal to the task
// layer; stateless functions, thread-safe. Their order of RNG draws and
// floating-point operations is part of the built-in tasks' trajectories
// (tests/data/tasks/).
#ifndef SHRINKRL_COMMON_ENVS_TASK_UTIL_H_
#define SHRINKRL_COMMON_ENVS_TASK_UTIL_H_

#include <mujoco/mujoco.h>

#include <span>

#include "common/random.h"

namespace shrinkrl::internal {

// qpos[i] = qpos0[i] + U(-half_width, half_width) for i < nq, in index order.
void SetQposUniformNoise(const mjModel* model, mjData* data, int nq,
                         double half_width, Rng& rng);

// qvel[i] = U(-half_width, half_width) for i < nv, in index order.
void SetQvelUniformNoise(mjData* data, int nv, double half_width, Rng& rng);

// qvel[i] = scale * N(0, 1) for i < nv, in index order.
void SetQvelNormalNoise(mjData* data, int nv, double scale, Rng& rng);

// out[i] = clamp(src[i], -clip, clip) for i < out.size().
void CopyClipped(const double* src, double clip, std::span<double> out);

// |a|^2: the sum of squares every control cost is built on.
double SquaredNorm(std::span<const double> a);

// (s_next[index] - s[index]) / dt: the velocity of the translation
// coordinate at `index` over one control step.
double StepVelocity(std::span<const double> s, std::span<const double> s_next,
                    int index, double dt);

// Whether any entry is NaN or infinite.
bool AnyNonFinite(std::span<const double> v);

}  // namespace shrinkrl::internal

#endif  // SHRINKRL_COMMON_ENVS_TASK_UTIL_H_
