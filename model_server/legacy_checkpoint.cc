#include "model_server/legacy_checkpoint.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "common/random.h"
#include "common/state_codec.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

using internal::GetBlob;
using internal::GetWords;

constexpr char kPrefix[] = "model_server/";

absl::StatusOr<proto::RngState> RngOf(const proto::Checkpoint& c,
                                      const std::string& name) {
  ASSIGN_OR_RETURN(const std::string bytes, GetBlob(c, name));
  Rng rng;
  if (absl::Status s = rng.Deserialize(bytes); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("blob '", name, "': ", s.message()));
  }
  return rng.ToProto();
}

absl::StatusOr<int32_t> Dim(int64_t value, absl::string_view what) {
  if (value < 0 || value > std::numeric_limits<int32_t>::max()) {
    return absl::InvalidArgumentError(
        absl::StrCat("a replay buffer ", what, " of ", value));
  }
  return static_cast<int32_t>(value);
}

// "<prefix>{header,split_rng,tensors_from,segments}", the segments one line
// each: "<name> <first> <count>".
absl::StatusOr<proto::ReplayBufferState> BufferOf(const proto::Checkpoint& c,
                                                  const std::string& prefix) {
  ASSIGN_OR_RETURN(const std::vector<int64_t> h,
                   GetWords(c, prefix + "header", 5));
  proto::ReplayBufferState b;
  ASSIGN_OR_RETURN(const int32_t state_dim, Dim(h[0], "state_dim"));
  ASSIGN_OR_RETURN(const int32_t act_dim, Dim(h[1], "act_dim"));
  b.set_state_dim(state_dim);
  b.set_act_dim(act_dim);
  b.set_capacity(h[2]);
  b.set_size(h[3]);
  b.set_total_added(h[4]);
  ASSIGN_OR_RETURN(*b.mutable_split_rng(), RngOf(c, prefix + "split_rng"));
  if (c.blobs().contains(prefix + "tensors_from")) {
    ASSIGN_OR_RETURN(const std::vector<int64_t> w,
                     GetWords(c, prefix + "tensors_from", 1));
    b.set_tensors_from(w[0]);
  }
  const auto listed = c.blobs().find(prefix + "segments");
  if (listed == c.blobs().end()) return b;
  for (absl::string_view line :
       absl::StrSplit(listed->second, '\n', absl::SkipEmpty())) {
    const std::vector<absl::string_view> f = absl::StrSplit(line, ' ');
    int64_t first = 0, count = 0;
    if (f.size() != 3 || !absl::SimpleAtoi(f[1], &first) ||
        !absl::SimpleAtoi(f[2], &count)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "blob '", listed->first, "' has the line '", line,
          "'; expected 'buffer-<first>-<count>-<crc>.ckpt FIRST COUNT'"));
    }
    proto::BufferSegment& s = *b.add_segments();
    s.set_name(std::string(f[0]));
    s.set_first(first);
    s.set_count(count);
  }
  return b;
}

// "<prefix>sizes": the layer sizes as int64 words.
absl::Status AddModel(const std::string& prefix, const proto::Checkpoint& c,
                      proto::Checkpoint* out) {
  const auto sizes = c.blobs().find(prefix + "sizes");
  if (sizes == c.blobs().end()) return absl::OkStatus();
  const int n = static_cast<int>(sizes->second.size() / 8);
  ASSIGN_OR_RETURN(const std::vector<int64_t> words,
                   GetWords(c, sizes->first, n));
  proto::DynamicsModelState& m = (*out->mutable_dynamics_models())[prefix];
  for (int64_t w : words) {
    if (w <= 0 || w > std::numeric_limits<int32_t>::max()) {
      return absl::InvalidArgumentError(
          absl::StrCat("blob '", sizes->first, "' has a layer of ", w));
    }
    m.add_layers(static_cast<int32_t>(w));
  }
  return absl::OkStatus();
}

// "model_server/{task,rng,counters,losses,served_is_train_model,
// pending_iteration}"; counters: last iteration, model version, trainings
// skipped, has a training model, serves a model, and the last training's
// best epoch, epochs and steps; losses: its train, validation, starting
// validation and zero-delta validation losses.
absl::Status AddServer(const proto::Checkpoint& c, proto::Checkpoint* out) {
  const std::string p = kPrefix;
  proto::ModelServerState& s = *out->mutable_model_server_state();
  ASSIGN_OR_RETURN(*s.mutable_task(), GetBlob(c, p + "task"));
  ASSIGN_OR_RETURN(*s.mutable_rng(), RngOf(c, p + "rng"));
  ASSIGN_OR_RETURN(const std::vector<int64_t> n,
                   GetWords(c, p + "counters", 8));
  ASSIGN_OR_RETURN(const std::vector<double> losses,
                   internal::GetDoubles(c, p + "losses", 4));
  s.set_last_iteration(n[0]);
  s.set_model_version(n[1]);
  s.set_trainings_skipped(n[2]);
  s.set_has_training_model(n[3] != 0);
  if (n[4] == 0) {
    s.set_served(proto::ModelServerState::SERVED_NONE);
  } else if (c.blobs().contains(p + "served_is_train_model")) {
    s.set_served(proto::ModelServerState::SERVED_IS_TRAINING_MODEL);
  } else {
    s.set_served(proto::ModelServerState::SERVED_OWN);
  }
  proto::DynamicsTrainingState& t = *s.mutable_last_training();
  t.set_best_epoch(static_cast<int32_t>(n[5]));
  t.set_epochs(static_cast<int32_t>(n[6]));
  t.set_steps(n[7]);
  t.set_train_loss(losses[0]);
  t.set_val_loss(losses[1]);
  t.set_start_val_loss(losses[2]);
  t.set_zero_delta_val_loss(losses[3]);
  if (const auto it = c.blobs().find(p + "pending_iteration");
      it != c.blobs().end()) {
    int64_t pending = 0;
    if (!absl::SimpleAtoi(it->second, &pending)) {
      return absl::InvalidArgumentError(
          absl::StrCat("blob '", it->first, "' is not a decimal integer"));
    }
    s.set_pending_iteration(pending);
  }
  if (c.blobs().contains(p + "buffer/header")) {
    ASSIGN_OR_RETURN((*out->mutable_replay_buffers())[p + "buffer/"],
                     BufferOf(c, p + "buffer/"));
  }
  RETURN_IF_ERROR(AddModel(p + "train_model/", c, out));
  return AddModel(p + "served_model/", c, out);
}

}  // namespace

absl::Status UpgradeLegacyModelServerCheckpoint(proto::Checkpoint* checkpoint) {
  const proto::Checkpoint& c = *checkpoint;
  if (c.blobs().empty()) return absl::OkStatus();
  proto::Checkpoint typed;  // The fields the blobs become.
  if (c.kind() == "model_server_buffer_segment") {
    ASSIGN_OR_RETURN(const std::vector<int64_t> range, GetWords(c, "range", 4));
    proto::BufferSegment& s = *typed.mutable_buffer_segment();
    ASSIGN_OR_RETURN(const int32_t state_dim, Dim(range[0], "state_dim"));
    ASSIGN_OR_RETURN(const int32_t act_dim, Dim(range[1], "act_dim"));
    s.set_state_dim(state_dim);
    s.set_act_dim(act_dim);
    s.set_first(range[2]);
    s.set_count(range[3]);
  } else if (c.kind() == "model_server") {
    RETURN_IF_ERROR(AddServer(c, &typed));
  } else {
    return absl::OkStatus();
  }
  checkpoint->mutable_blobs()->clear();
  checkpoint->MergeFrom(typed);
  return absl::OkStatus();
}

}  // namespace shrinkrl
