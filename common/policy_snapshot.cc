#include "common/policy_snapshot.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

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

absl::Status CheckSnapshotShape(const PolicySnapshot& snapshot) {
  const PolicySnapshot& p = snapshot;
  if (p.obs_dim <= 0 || p.act_dim <= 0 || p.hidden.empty() ||
      *std::min_element(p.hidden.begin(), p.hidden.end()) <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "policy snapshot v", p.version, " has obs_dim ", p.obs_dim,
        ", act_dim ", p.act_dim, " and ", p.hidden.size(),
        " hidden sizes; all must be positive, and hidden non-empty"));
  }
  // Counted only while it does not pass the parameters there are.
  const int64_t have = static_cast<int64_t>(p.params.size());
  int64_t expected = 0;
  int64_t in = p.obs_dim;
  for (int h : p.hidden) {
    expected += in * h + h;
    in = h;
    if (expected > have) break;
  }
  if (expected <= have) expected += in * p.act_dim + 2 * int64_t{p.act_dim};
  if (have != expected) {
    return absl::InvalidArgumentError(absl::StrCat(
        "policy snapshot v", p.version, " has ", have, " parameters, expected ",
        expected > have ? absl::StrCat("more (", expected, "+)")
                        : absl::StrCat(expected),
        " for obs ", p.obs_dim, " act ", p.act_dim));
  }
  return absl::OkStatus();
}

absl::Status LoadSnapshot(const PolicySnapshot& snapshot,
                          GaussianPolicy<float>* policy,
                          RunningNormalizer* normalizer) {
  RETURN_IF_ERROR(CheckSnapshotShape(snapshot));
  *policy = GaussianPolicy<float>(snapshot.obs_dim, snapshot.act_dim,
                                  snapshot.hidden);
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
