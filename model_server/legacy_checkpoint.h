// Model server checkpoints and buffer segments of commit e699389 and before,
// which hold their counters, RNGs and layer sizes as untyped blobs.
#ifndef SHRINKRL_MODEL_SERVER_LEGACY_CHECKPOINT_H_
#define SHRINKRL_MODEL_SERVER_LEGACY_CHECKPOINT_H_

#include "absl/status/status.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

// Reads the blobs of a model server checkpoint (kind "model_server") or a
// buffer segment (kind "model_server_buffer_segment") into the messages
// that hold them now, and drops them; any other checkpoint is left as it
// is. A malformed blob is INVALID_ARGUMENT naming it, and `checkpoint` is
// then unchanged.
absl::Status UpgradeLegacyModelServerCheckpoint(proto::Checkpoint* checkpoint);

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_LEGACY_CHECKPOINT_H_
