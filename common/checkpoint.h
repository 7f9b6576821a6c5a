// Parameter / optimizer-state files (proto/checkpoint.proto): a versioned,
// checksummed envelope around a proto::Checkpoint, written atomically.
// Loading a truncated, corrupted or foreign file is an error naming the
// file, never a crash. Tensors and blobs inside it: common/state_codec.h.
// Thread-safe (no shared state).
#ifndef SHRINKRL_COMMON_CHECKPOINT_H_
#define SHRINKRL_COMMON_CHECKPOINT_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

inline constexpr uint32_t kCheckpointFormatVersion = 1;
inline constexpr char kCheckpointMagic[] = "shrinkrl-checkpoint";

// Serialized envelope bytes of `checkpoint` / the checkpoint inside `bytes`
// (`source` names the origin in errors).
std::string EncodeCheckpoint(const proto::Checkpoint& checkpoint);
absl::StatusOr<proto::Checkpoint> DecodeCheckpoint(const std::string& bytes,
                                                   const std::string& source);

absl::Status WriteCheckpoint(const std::string& path,
                             const proto::Checkpoint& checkpoint);
absl::StatusOr<proto::Checkpoint> ReadCheckpoint(const std::string& path);

// Files named <kind>-<zero-padded iteration>.ckpt in the folder
// `checkpoints`, newest first.
std::vector<std::string> CheckpointFiles(const std::string& checkpoints,
                                         const std::string& kind);
// Removes all but the newest `keep` of those files, and, with keep_every > 0,
// those of an iteration that is a multiple of keep_every
// (--keep-checkpoint-every: checkpoints for `shrinkrl gradient-study`).
void PruneCheckpoints(const std::string& checkpoints, const std::string& kind,
                      size_t keep, int64_t keep_every = 0);
// Removes the temporary files that writes of <kind>-*.ckpt left when their
// process died mid-write (WriteFileAtomically's ".<name>.tmp.XXXXXX") and
// returns their names. Only for a process's own kind, at its start: another
// process may be writing its own kind in the same folder.
std::vector<std::string> RemoveUnfinishedWrites(const std::string& checkpoints,
                                                const std::string& kind);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_CHECKPOINT_H_
