#include "common/gae.h"

#include "common/check.h"

namespace shrinkrl {

void ComputeGae(std::span<const GaeStep> steps, double gamma, double lambda,
                std::span<double> advantages, std::span<double> returns) {
  SHRINKRL_CHECK(
      advantages.size() == steps.size() && returns.size() == steps.size(),
      "GAE output sizes");
  double next_advantage = 0.0;
  for (size_t i = steps.size(); i-- > 0;) {
    const GaeStep& s = steps[i];
    const double bootstrap = s.terminated ? 0.0 : gamma * s.next_value;
    const double delta = s.reward + bootstrap - s.value;
    // The last step of the stream always ends a segment.
    const bool end = s.segment_end || i + 1 == steps.size();
    const double advantage =
        delta + (end ? 0.0 : gamma * lambda * next_advantage);
    advantages[i] = advantage;
    returns[i] = advantage + s.value;
    next_advantage = advantage;
  }
}

}  // namespace shrinkrl
