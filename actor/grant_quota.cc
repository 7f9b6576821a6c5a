#include "actor/grant_quota.h"

#include <algorithm>

namespace shrinkrl {

void GrantQuota::NewSession() {
  version_ = -1;
  quota_ = 0;
}

bool GrantQuota::Apply(const std::string& run_id, int64_t version,
                       int64_t grant_steps) {
  if (run_id != run_id_ || version != version_) {
    run_id_ = run_id;
    version_ = version;
    quota_ = grant_steps;
    return true;
  }
  if (quota_ >= 0) quota_ = grant_steps < 0 ? -1 : quota_ + grant_steps;
  return false;
}

void GrantQuota::Collected(int64_t steps) {
  if (quota_ > 0) quota_ = std::max<int64_t>(0, quota_ - steps);
}

int GrantQuota::NextRoundPerEnv(int num_envs, int chunk_length) const {
  if (quota_ == 0) return 0;
  const int64_t want = quota_ < 0 ? int64_t{chunk_length} * num_envs
                                  : std::min(quota_, kMaxStepsPerRound);
  return static_cast<int>((want + num_envs - 1) / num_envs);
}

}  // namespace shrinkrl
