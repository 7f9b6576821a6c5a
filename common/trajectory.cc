#include "common/trajectory.h"

#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"

namespace shrinkrl {
namespace {

// The networks compute in single precision: a double beyond the float
// range (1e39, say) is finite here but infinite there.
bool FitsFloat(double x) {
  return std::isfinite(x) && std::abs(x) <= std::numeric_limits<float>::max();
}

}  // namespace

absl::Status ValidateChunk(const TrajectoryChunk& chunk, int state_dim,
                           int act_dim) {
  const size_t t = chunk.rewards.size();
  auto wrong = [&](const char* field, size_t got, size_t expected) {
    return absl::InvalidArgumentError(absl::StrCat(
        "chunk field '", field, "' has ", got, " values, expected ", expected,
        " (T = ", t, ", state_dim = ", state_dim, ", act_dim = ", act_dim,
        ")"));
  };
  if (chunk.state_dim != state_dim || chunk.act_dim != act_dim) {
    return absl::InvalidArgumentError(absl::StrCat(
        "chunk has state_dim ", chunk.state_dim, " and act_dim ", chunk.act_dim,
        ", expected ", state_dim, " and ", act_dim));
  }
  if (t == 0) return absl::InvalidArgumentError("chunk has no steps");
  if (chunk.states.size() != (t + 1) * state_dim) {
    return wrong("states", chunk.states.size(), (t + 1) * state_dim);
  }
  if (chunk.actions.size() != t * act_dim) {
    return wrong("actions", chunk.actions.size(), t * act_dim);
  }
  if (chunk.log_probs.size() != t)
    return wrong("log_probs", chunk.log_probs.size(), t);
  if (chunk.episode_steps.size() != t) {
    return wrong("episode_steps", chunk.episode_steps.size(), t);
  }
  const std::pair<const char*, const std::vector<double>*> fields[] = {
      {"states", &chunk.states},
      {"actions", &chunk.actions},
      {"log_probs", &chunk.log_probs},
      {"rewards", &chunk.rewards}};
  for (const auto& [name, values] : fields) {
    for (size_t i = 0; i < values->size(); ++i) {
      if (!FitsFloat((*values)[i])) {
        return absl::InvalidArgumentError(absl::StrCat(
            "chunk field '", name, "' holds ", (*values)[i], " at index ", i,
            ", not a finite single-precision number (|x| <= 3.4e38)"));
      }
    }
  }
  if (!FitsFloat(chunk.episode_return)) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk field 'episode_return' is ", chunk.episode_return,
                     ", not a finite single-precision number (|x| <= 3.4e38)"));
  }
  for (size_t i = 0; i < t; ++i) {
    if (chunk.episode_steps[i] < 0 ||
        (i > 0 && chunk.episode_steps[i] != chunk.episode_steps[i - 1] + 1)) {
      return absl::InvalidArgumentError(
          absl::StrCat("chunk episode_steps are not consecutive at step ", i));
    }
  }
  return absl::OkStatus();
}

}  // namespace shrinkrl
