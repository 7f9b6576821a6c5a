// Parameter / optimizer-state files (proto/checkpoint.proto): a versioned,
// checksummed envelope around a proto::Checkpoint, written atomically.
// Loading a truncated, corrupted or foreign file is an error naming the
// file, never a crash. Thread-safe (no shared state).
#ifndef SHRINKRL_COMMON_CHECKPOINT_H_
#define SHRINKRL_COMMON_CHECKPOINT_H_

#include <Eigen/Dense>
#include <string>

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

// A named flat tensor (values stored as double, so float round-trips
// bit-exactly).
template <typename Derived>
proto::Tensor MakeTensor(const std::string& name,
                         const Eigen::DenseBase<Derived>& values) {
  proto::Tensor tensor;
  tensor.set_name(name);
  tensor.add_shape(values.size());
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    tensor.add_values(static_cast<double>(values(i)));
  }
  return tensor;
}

// The tensor called `name` in `checkpoint`, which must have `size` entries;
// otherwise an error naming the tensor and the sizes.
absl::StatusOr<Eigen::VectorXd> FindTensor(const proto::Checkpoint& checkpoint,
                                           const std::string& name, int size);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_CHECKPOINT_H_
