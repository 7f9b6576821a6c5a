// The model server's replay buffer: the most recent `capacity` real
// transitions (s, clipped a, s', episode time of s, terminated-at-s'), each
// assigned to the training or the validation split once, when it is added.
// Ring storage allocated up front; adding never allocates per sample.
//
// Not thread-safe: ModelServer guards it with its mutex.
#ifndef SHRINKRL_MODEL_SERVER_REPLAY_BUFFER_H_
#define SHRINKRL_MODEL_SERVER_REPLAY_BUFFER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/envs/task.h"
#include "common/mlp.h"
#include "common/random.h"
#include "common/trajectory.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class ReplayBuffer {
 public:
  // `validation_fraction` of the transitions (drawn per transition from an
  // Rng seeded with `seed`) go to the validation split; 0.25 gives the
  // paper's 3:1 train:validation ratio.
  ReplayBuffer(int state_dim, int act_dim, int capacity,
               double validation_fraction, uint64_t seed);

  // Appends every transition of `chunk` (a chunk never spans episodes), with
  // the stored unclipped actions clipped to `spec`'s action range, as the
  // simulator saw them. The last transition is marked terminated when the
  // chunk is. Evicts the oldest transitions beyond capacity. A chunk that
  // fails ValidateChunk or whose dimensions differ from the buffer's is
  // INVALID_ARGUMENT and changes nothing.
  absl::Status Add(const TrajectoryChunk& chunk, const TaskSpec& spec);

  int state_dim() const { return state_dim_; }
  int act_dim() const { return act_dim_; }
  int capacity() const { return capacity_; }
  int size() const { return size_; }
  // Transitions ever added (including evicted ones).
  int64_t total_added() const { return total_added_; }

  // Transitions are addressed by slot; these list slots oldest first, so
  // that a restored buffer (whose slots may be laid out differently) lists
  // the same transitions in the same order.
  std::vector<int> TrainSlots() const;
  std::vector<int> ValidationSlots() const;
  // Slots whose state has episode time <= max_episode_step (the start
  // states of imaginary rollouts), oldest first; among the newest `newest`
  // transitions only, when it is > 0.
  std::vector<int> SlotsWithEpisodeStepAtMost(int max_episode_step,
                                              int newest = 0) const;

  const double* state(int slot) const {
    return states_.data() + static_cast<size_t>(slot) * state_dim_;
  }
  const double* next_state(int slot) const {
    return next_states_.data() + static_cast<size_t>(slot) * state_dim_;
  }
  const double* action(int slot) const {
    return actions_.data() + static_cast<size_t>(slot) * act_dim_;
  }
  int episode_step(int slot) const { return episode_steps_[slot]; }
  bool terminated(int slot) const { return terminated_[slot] != 0; }
  bool is_validation(int slot) const { return validation_[slot] != 0; }

  // Copies the transitions in `slots` into rows of the outputs (resized).
  void Gather(const std::vector<int>& slots, RowMatrix<double>* states,
              RowMatrix<double>* actions, RowMatrix<double>* next_states) const;

  // Global index (in total_added() numbering) of the oldest transition held.
  int64_t first_index() const { return total_added_ - size_; }

  // Writes the buffer into `checkpoint`: its transitions, oldest first, as
  // tensors named `prefix` + column, and the rest as replay_buffers[prefix].
  // With `from` above first_index(), the tensors hold only the transitions
  // from global index `from` on, and tensors_from says so: the older ones
  // are already in files (model_server/model_state_files.h), which put them
  // back before FromCheckpoint.
  void ToCheckpoint(const std::string& prefix, proto::Checkpoint* checkpoint,
                    int64_t from = 0) const;
  // Restores what ToCheckpoint wrote; errors (missing entries, dimensions
  // or capacity of another buffer) leave this buffer unchanged.
  absl::Status FromCheckpoint(const std::string& prefix,
                              const proto::Checkpoint& checkpoint);

 private:
  // Slot of the i-th oldest transition.
  int SlotOf(int i) const {
    return (head_ - size_ + i + capacity_) % capacity_;
  }

  int state_dim_;
  int act_dim_;
  int capacity_;
  double validation_fraction_;
  Rng split_rng_;
  int head_ = 0;  // Next slot to write.
  int size_ = 0;
  int64_t total_added_ = 0;
  std::vector<double> states_;
  std::vector<double> next_states_;
  std::vector<double> actions_;
  std::vector<int32_t> episode_steps_;
  std::vector<uint8_t> terminated_;
  std::vector<uint8_t> validation_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_REPLAY_BUFFER_H_
