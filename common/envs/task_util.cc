#include "common/envs/task_util.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>

#include "common/random.h"

namespace shrinkrl::internal {

void SetQposUniformNoise(const mjModel* model, mjData* data, int nq,
                         double half_width, Rng& rng) {
  for (int i = 0; i < nq; ++i) {
    data->qpos[i] = model->qpos0[i] + rng.Uniform(-half_width, half_width);
  }
}

void SetQvelUniformNoise(mjData* data, int nv, double half_width, Rng& rng) {
  for (int i = 0; i < nv; ++i) {
    data->qvel[i] = rng.Uniform(-half_width, half_width);
  }
}

void SetQvelNormalNoise(mjData* data, int nv, double scale, Rng& rng) {
  for (int i = 0; i < nv; ++i) data->qvel[i] = scale * rng.Normal();
}

void CopyClipped(const double* src, double clip, std::span<double> out) {
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = std::clamp(src[i], -clip, clip);
  }
}

double SquaredNorm(std::span<const double> a) {
  double sum = 0.0;
  for (double v : a) sum += v * v;
  return sum;
}

double StepVelocity(std::span<const double> s, std::span<const double> s_next,
                    int index, double dt) {
  return (s_next[index] - s[index]) / dt;
}

bool AnyNonFinite(std::span<const double> v) {
  for (double x : v) {
    if (!std::isfinite(x)) return true;
  }
  return false;
}

}  // namespace shrinkrl::internal
