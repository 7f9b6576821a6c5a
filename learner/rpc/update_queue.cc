#include "learner/rpc/update_queue.h"

#include <utility>

namespace shrinkrl {

void UpdateQueue::Push(proto::PolicyUpdate update) {
  if (next_ && next_->run_id() == update.run_id() &&
      next_->policy().version() == update.policy().version()) {
    const int64_t a = next_->grant_steps(), b = update.grant_steps();
    update.set_grant_steps(a < 0 || b < 0 ? -1 : a + b);
  }
  if (next_) update.set_finished(update.finished() || next_->finished());
  next_ = std::move(update);
}

const proto::PolicyUpdate* UpdateQueue::StartWrite() {
  if (in_flight_ || !next_) return nullptr;
  in_flight_ = std::move(next_);
  next_.reset();
  return &*in_flight_;
}

}  // namespace shrinkrl
