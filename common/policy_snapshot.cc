#include "common/policy_snapshot.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/status_macros.h"

namespace shrinkrl {

PolicySnapshot MakeSnapshot(int64_t version,
                            const GaussianPolicy<float>& policy,
                            const RunningNormalizer& normalizer) {
  PolicySnapshot s;
  s.version = version;
  s.obs_dim = policy.obs_dim();
  s.act_dim = policy.act_dim();
  const Eigen::VectorXf flat = policy.FlatParams();
  s.params.assign(flat.data(), flat.data() + flat.size());
  s.obs_normalizer = normalizer.ToProto();
  return s;
}

absl::Status LoadSnapshot(const PolicySnapshot& snapshot,
                          GaussianPolicy<float>* policy,
                          RunningNormalizer* normalizer) {
  *policy = GaussianPolicy<float>(snapshot.obs_dim, snapshot.act_dim,
                                  snapshot.hidden);
  if (static_cast<int>(snapshot.params.size()) != policy->num_params()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "policy snapshot v", snapshot.version, " has ", snapshot.params.size(),
        " parameters, expected ", policy->num_params(), " for obs ",
        snapshot.obs_dim, " act ", snapshot.act_dim));
  }
  for (size_t i = 0; i < snapshot.params.size(); ++i) {
    if (!std::isfinite(snapshot.params[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "policy snapshot v", snapshot.version, " holds a non-finite ",
          "parameter (", snapshot.params[i], " at index ", i, ")"));
    }
  }
  policy->SetFlatParams(Eigen::Map<const Eigen::VectorXf>(
      snapshot.params.data(), snapshot.params.size()));
  *normalizer = RunningNormalizer(snapshot.obs_dim);
  RETURN_IF_ERROR(normalizer->FromProto(snapshot.obs_normalizer));
  if (!normalizer->mean().allFinite() || !normalizer->variance().allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy snapshot v", snapshot.version,
                     " has a non-finite observation normalizer"));
  }
  return absl::OkStatus();
}

}  // namespace shrinkrl
