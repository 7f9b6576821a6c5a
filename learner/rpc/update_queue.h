// The policy updates one Subscribe stream still has to write: the one in
// flight and at most one behind it. A later update folds into the one
// behind as GrantQuota (actor/grant_quota.h) would apply both: a new
// version (or run) replaces it, the same version adds its grant (-1 stays
// -1), and `finished` is kept. So an actor that reads its stream late, or a
// client that never reads it, costs the learner two updates, not one per
// version it missed, and reading the folded update leaves the actor owing
// what reading every update would have.
//
// Not thread-safe: the Subscriber's, under its mutex.
#ifndef SHRINKRL_LEARNER_RPC_UPDATE_QUEUE_H_
#define SHRINKRL_LEARNER_RPC_UPDATE_QUEUE_H_

#include <optional>

#include "proto/learner.pb.h"

namespace shrinkrl {

class UpdateQueue {
 public:
  void Push(proto::PolicyUpdate update);
  // The next update to write, now in flight until WriteDone; nullptr when
  // one is in flight already or none waits. Stable until WriteDone.
  const proto::PolicyUpdate* StartWrite();
  void WriteDone() { in_flight_.reset(); }

  bool writing() const { return in_flight_.has_value(); }
  bool waiting() const { return next_.has_value(); }

 private:
  std::optional<proto::PolicyUpdate> in_flight_;
  std::optional<proto::PolicyUpdate> next_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_UPDATE_QUEUE_H_
