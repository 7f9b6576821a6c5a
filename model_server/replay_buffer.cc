#include "model_server/replay_buffer.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "common/check.h"
#include "common/state_codec.h"
#include "common/status_macros.h"

namespace shrinkrl {

ReplayBuffer::ReplayBuffer(int state_dim, int act_dim, int capacity,
                           double validation_fraction, uint64_t seed)
    : state_dim_(state_dim),
      act_dim_(act_dim),
      capacity_(capacity),
      validation_fraction_(validation_fraction),
      split_rng_(seed),
      states_(static_cast<size_t>(capacity) * state_dim),
      next_states_(static_cast<size_t>(capacity) * state_dim),
      actions_(static_cast<size_t>(capacity) * act_dim),
      episode_steps_(capacity),
      terminated_(capacity),
      validation_(capacity) {
  SHRINKRL_CHECK(state_dim > 0 && act_dim > 0 && capacity > 0,
                 "replay buffer dimensions must be positive");
  SHRINKRL_CHECK(validation_fraction >= 0.0 && validation_fraction < 1.0,
                 "validation fraction must be in [0, 1)");
}

absl::Status ReplayBuffer::Add(const TrajectoryChunk& chunk,
                               const TaskSpec& spec) {
  SHRINKRL_CHECK(spec.model_state_dim() == state_dim_ &&
                     spec.act_dim == act_dim_ &&
                     static_cast<int>(spec.act_low.size()) == act_dim_ &&
                     static_cast<int>(spec.act_high.size()) == act_dim_,
                 "task spec does not match the replay buffer");
  RETURN_IF_ERROR(ValidateChunk(chunk, state_dim_, act_dim_));
  const int t_len = chunk.length();
  for (int t = 0; t < t_len; ++t) {
    const int slot = head_;
    std::copy_n(chunk.state(t), state_dim_,
                states_.begin() + static_cast<size_t>(slot) * state_dim_);
    std::copy_n(chunk.state(t + 1), state_dim_,
                next_states_.begin() + static_cast<size_t>(slot) * state_dim_);
    const double* a = chunk.action(t);
    double* out = actions_.data() + static_cast<size_t>(slot) * act_dim_;
    for (int j = 0; j < act_dim_; ++j) {
      out[j] = std::clamp(a[j], spec.act_low[j], spec.act_high[j]);
    }
    episode_steps_[slot] = chunk.episode_steps[t];
    terminated_[slot] = chunk.terminated && t + 1 == t_len;
    validation_[slot] = split_rng_.Uniform() < validation_fraction_;
    head_ = (head_ + 1) % capacity_;
    size_ = std::min(size_ + 1, capacity_);
    ++total_added_;
  }
  return absl::OkStatus();
}

std::vector<int> ReplayBuffer::TrainSlots() const {
  std::vector<int> slots;
  slots.reserve(size_);
  for (int i = 0; i < size_; ++i) {
    const int slot = SlotOf(i);
    if (!validation_[slot]) slots.push_back(slot);
  }
  return slots;
}

std::vector<int> ReplayBuffer::ValidationSlots() const {
  std::vector<int> slots;
  for (int i = 0; i < size_; ++i) {
    const int slot = SlotOf(i);
    if (validation_[slot]) slots.push_back(slot);
  }
  return slots;
}

std::vector<int> ReplayBuffer::SlotsWithEpisodeStepAtMost(int max_episode_step,
                                                          int newest) const {
  std::vector<int> slots;
  for (int i = newest > 0 ? std::max(0, size_ - newest) : 0; i < size_; ++i) {
    const int slot = SlotOf(i);
    if (episode_steps_[slot] <= max_episode_step) slots.push_back(slot);
  }
  return slots;
}

void ReplayBuffer::Gather(const std::vector<int>& slots,
                          RowMatrix<double>* states, RowMatrix<double>* actions,
                          RowMatrix<double>* next_states) const {
  const int n = static_cast<int>(slots.size());
  states->resize(n, state_dim_);
  actions->resize(n, act_dim_);
  next_states->resize(n, state_dim_);
  for (int i = 0; i < n; ++i) {
    const int slot = slots[i];
    std::copy_n(state(slot), state_dim_, states->row(i).data());
    std::copy_n(action(slot), act_dim_, actions->row(i).data());
    std::copy_n(next_state(slot), state_dim_, next_states->row(i).data());
  }
}

void ReplayBuffer::ToCheckpoint(const std::string& prefix,
                                proto::Checkpoint* checkpoint,
                                int64_t from) const {
  // Straight into the checkpoint's tensors, oldest first: on Humanoid the
  // buffer is 300 MB, and a copy of it on the way doubled a snapshot's
  // memory.
  const int skip =
      static_cast<int>(std::clamp<int64_t>(from - first_index(), 0, size_));
  const int64_t n = size_ - skip;
  auto* states =
      internal::AddTensor(prefix + "states", n * state_dim_, checkpoint);
  auto* next_states =
      internal::AddTensor(prefix + "next_states", n * state_dim_, checkpoint);
  auto* actions =
      internal::AddTensor(prefix + "actions", n * act_dim_, checkpoint);
  auto* steps = internal::AddTensor(prefix + "episode_steps", n, checkpoint);
  auto* flags = internal::AddTensor(prefix + "flags", n, checkpoint);
  for (int i = skip; i < size_; ++i) {
    const int slot = SlotOf(i);
    std::copy_n(state(slot), state_dim_,
                states->AddNAlreadyReserved(state_dim_));
    std::copy_n(next_state(slot), state_dim_,
                next_states->AddNAlreadyReserved(state_dim_));
    std::copy_n(action(slot), act_dim_, actions->AddNAlreadyReserved(act_dim_));
    steps->AddAlreadyReserved(episode_steps_[slot]);
    // Bit 0: terminated at s'; bit 1: validation split.
    flags->AddAlreadyReserved(terminated_[slot] | (validation_[slot] << 1));
  }
  proto::ReplayBufferState& state =
      (*checkpoint->mutable_replay_buffers())[prefix];
  state.set_state_dim(state_dim_);
  state.set_act_dim(act_dim_);
  state.set_capacity(capacity_);
  state.set_size(size_);
  state.set_total_added(total_added_);
  *state.mutable_split_rng() = split_rng_.ToProto();
  if (skip > 0) state.set_tensors_from(first_index() + skip);
}

absl::Status ReplayBuffer::FromCheckpoint(const std::string& prefix,
                                          const proto::Checkpoint& checkpoint) {
  const auto found = checkpoint.replay_buffers().find(prefix);
  if (found == checkpoint.replay_buffers().end()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint has no replay buffer state '", prefix, "'"));
  }
  const proto::ReplayBufferState& state = found->second;
  if (state.state_dim() != state_dim_ || state.act_dim() != act_dim_ ||
      state.capacity() != capacity_) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpointed replay buffer has state_dim ", state.state_dim(),
        ", act_dim ", state.act_dim(), ", capacity ", state.capacity(),
        "; this server expects ", state_dim_, ", ", act_dim_, ", ", capacity_));
  }
  const int64_t n = state.size();
  if (n < 0 || n > capacity_ || state.total_added() < n) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpointed replay buffer has size ", n, " and total count ",
        state.total_added(), " (capacity ", capacity_, ")"));
  }
  if (state.has_tensors_from()) {
    return absl::InvalidArgumentError(
        "checkpointed replay buffer holds only its newest transitions; the "
        "older ones are in segment files beside the checkpoint (read it with "
        "ModelStateFiles::Read)");
  }
  ASSIGN_OR_RETURN(
      auto states,
      internal::GetTensor(checkpoint, prefix + "states", n * state_dim_));
  ASSIGN_OR_RETURN(
      auto next_states,
      internal::GetTensor(checkpoint, prefix + "next_states", n * state_dim_));
  ASSIGN_OR_RETURN(
      auto actions,
      internal::GetTensor(checkpoint, prefix + "actions", n * act_dim_));
  ASSIGN_OR_RETURN(
      auto steps, internal::GetTensor(checkpoint, prefix + "episode_steps", n));
  ASSIGN_OR_RETURN(auto flags,
                   internal::GetTensor(checkpoint, prefix + "flags", n));
  Rng rng;
  RETURN_IF_ERROR(rng.FromProto(state.split_rng()));
  for (int64_t i = 0; i < n; ++i) {
    if (!(steps[i] >= 0) || flags[i] < 0 || flags[i] > 3) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpointed replay buffer entry ", i, " has episode step ",
          steps[i], " and flags ", flags[i]));
    }
  }
  split_rng_ = rng;
  std::copy(states.begin(), states.end(), states_.begin());
  std::copy(next_states.begin(), next_states.end(), next_states_.begin());
  std::copy(actions.begin(), actions.end(), actions_.begin());
  for (int64_t i = 0; i < n; ++i) {
    episode_steps_[i] = static_cast<int32_t>(steps[i]);
    const int f = static_cast<int>(flags[i]);
    terminated_[i] = f & 1;
    validation_[i] = (f >> 1) & 1;
  }
  size_ = static_cast<int>(n);
  head_ = size_ % capacity_;
  total_added_ = state.total_added();
  return absl::OkStatus();
}

}  // namespace shrinkrl
