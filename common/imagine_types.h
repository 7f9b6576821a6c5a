// What the learner asks of a model server and what it hears back, as plain
// values: the Imagine request and the server's status. Both transports of
// the ModelClient seam (learner/training_loop.h) carry these, so the
// learner needs no more of the model server than this header.
#ifndef SHRINKRL_COMMON_IMAGINE_TYPES_H_
#define SHRINKRL_COMMON_IMAGINE_TYPES_H_

#include <atomic>
#include <cstdint>

#include "common/policy_snapshot.h"

namespace shrinkrl {

// The most steps one Imagine may ask for (about 0.5 GB of rollouts for
// the largest task, Humanoid).
inline constexpr int kMaxImagineSteps = 1'000'000;

struct ImagineRequest {
  // The policy version to roll out (its version is copied into every
  // returned chunk; its normalizer normalizes the observation prefix).
  PolicySnapshot policy;
  // Steps to imagine: ceil(num_steps / horizon) rollouts, the last one
  // shortened so that rollouts that do not terminate give exactly num_steps.
  int num_steps = 25'000;
  int horizon = 30;  // T_p.
  uint64_t seed = 0;
  // Start states only from the newest this many transitions of the buffer
  // (the batch just added); 0: from the whole buffer.
  int start_from_newest = 0;
  // When set and true, Imagine stops before its next step (CANCELLED).
  const std::atomic<bool>* cancelled = nullptr;
};

struct ModelServerStatus {
  bool has_model = false;     // Imagine can be served.
  int64_t model_version = 0;  // Finished trainings.
  // Losses (normalized units) of the served model's parameters.
  double train_loss = 0.0;
  double val_loss = 0.0;
  double zero_delta_val_loss = 0.0;  // Predicting Δs = 0, for scale.
  int best_epoch = 0;
  int buffer_size = 0;
  int64_t transitions_added = 0;
  bool training_in_flight = false;
  int64_t last_iteration = -1;    // Last OnPolicyIteration; -1 before any.
  int64_t trainings_skipped = 0;  // Scheduled with too little data.
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_IMAGINE_TYPES_H_
