// One policy version as the learner broadcasts it: flat parameters of the
// GaussianPolicy and the observation-normalizer statistics that version was
// trained with (actors normalize with exactly these, so the learner's
// log-probs at inner iteration 0 equal the actors').
//
// Plain data.
#ifndef SHRINKRL_COMMON_POLICY_SNAPSHOT_H_
#define SHRINKRL_COMMON_POLICY_SNAPSHOT_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "common/gaussian_policy.h"
#include "common/normalizer.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct PolicySnapshot {
  int64_t version = 0;
  int obs_dim = 0;
  int act_dim = 0;
  std::vector<int> hidden = {64, 64};
  std::vector<float> params;  // GaussianPolicy flat layout.
  proto::NormalizerState obs_normalizer;
};

// The snapshot of `policy` acting on observations normalized by `normalizer`.
PolicySnapshot MakeSnapshot(int64_t version,
                            const GaussianPolicy<float>& policy,
                            const RunningNormalizer& normalizer);

// The snapshot's sizes against its parameters: dimensions and hidden sizes
// positive, and params.size() the count they imply, counted without
// overflow (the sizes may come from the wire, and only a count that fits
// is ever allocated). INVALID_ARGUMENT naming what is wrong.
absl::Status CheckSnapshotShape(const PolicySnapshot& snapshot);

// Builds the policy and normalizer a snapshot describes (after
// CheckSnapshotShape); errors name the mismatching size or the non-finite
// value (such a policy is never used).
absl::Status LoadSnapshot(const PolicySnapshot& snapshot,
                          GaussianPolicy<float>* policy,
                          RunningNormalizer* normalizer);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_POLICY_SNAPSHOT_H_
