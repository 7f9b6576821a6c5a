// The model server's checkpoint files in one folder: model-<iteration>.ckpt
// holds the state, except the replay buffer's transitions, which live in
// segment files beside it, buffer-<first>-<count>-<crc>.ckpt, each written
// once and never changed. A snapshot writes only the transitions added
// since the previous one (on Humanoid about 31 MB instead of the whole
// 310 MB buffer) and names every segment that still holds some of its
// buffer; a segment no kept checkpoint names is removed. The name carries
// a checksum of the contents, so a run resumed from an older checkpoint
// never overwrites a segment another checkpoint names.
//
// Crash safety: a segment is written (atomically) before the checkpoint
// that names it, and removed only after every checkpoint naming it is.
//
// Threading: the model server's control calls use it one at a time; a
// mutex makes concurrent calls safe anyway.
#ifndef SHRINKRL_MODEL_SERVER_MODEL_STATE_FILES_H_
#define SHRINKRL_MODEL_SERVER_MODEL_STATE_FILES_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class ModelStateFiles {
 public:
  // Checkpoints in `dir`, pruned to the newest three and, with
  // keep_every > 0, those of every keep_every-th iteration.
  ModelStateFiles(std::string dir, int64_t keep_every);

  // dir/model-<iteration, 6 digits>.ckpt.
  std::string PathOf(int64_t iteration) const;

  // The global index of the first transition the next Write needs in its
  // checkpoint (ModelServer::ToCheckpoint's buffer_from): the older ones
  // are in segments already written. 0 (the whole buffer) at first, after
  // restoring a checkpoint that has none, and when the buffer is spread
  // over so many segments that the next one should hold all of it.
  int64_t BufferFrom() const ABSL_LOCKS_EXCLUDED(mu_);

  // Writes the model server state `checkpoint` (from
  // ModelServer::ToCheckpoint with BufferFrom(), or with 0) as
  // PathOf(iteration): its buffer's transitions go into a new segment, and
  // the file names the segments that hold the rest. Then prunes the
  // checkpoints and the segments none of them names. A checkpoint whose
  // buffer starts after what the segments hold is INTERNAL and writes
  // nothing.
  absl::Status Write(int64_t iteration, proto::Checkpoint checkpoint)
      ABSL_LOCKS_EXCLUDED(mu_);

  // The checkpoint at `path` with its buffer's transitions read back from
  // the segments it names (in its folder), ready for
  // ModelServer::FromCheckpoint. A missing, corrupt or mismatched segment
  // is an error naming it.
  static absl::StatusOr<proto::Checkpoint> Read(const std::string& path);

  // After the state Read returned was restored: the next Write continues
  // from its segments.
  void Restored(const proto::Checkpoint& checkpoint) ABSL_LOCKS_EXCLUDED(mu_);

  struct Segment {
    std::string name;
    int64_t first = 0;  // Global index of its first transition.
    int64_t count = 0;
  };

 private:
  void PruneLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string dir_;
  const int64_t keep_every_;
  mutable absl::Mutex mu_;
  // The segments of the newest checkpoint written or restored, oldest
  // first.
  std::vector<Segment> last_ ABSL_GUARDED_BY(mu_);
  // Segment names of each checkpoint file seen, by path: each file is read
  // for them at most once.
  std::map<std::string, std::vector<std::string>> named_ ABSL_GUARDED_BY(mu_);
};

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_MODEL_STATE_FILES_H_
