// Helpers that put component state (model server, actors) into a
// proto::Checkpoint and read it back: flat tensors, and the small blobs of
// int64/double words (bit-exact, little-endian) that commit e699389 and
// before wrote. Errors name the entry
// and what was expected. Stateless; thread-safe.
#ifndef SHRINKRL_COMMON_STATE_CODEC_H_
#define SHRINKRL_COMMON_STATE_CODEC_H_

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl::internal {

// Appends a tensor `name` of `size` entries, still empty, with room for
// them reserved: the caller appends exactly `size` values (e.g. with
// AddNAlreadyReserved), so that large state is written into the checkpoint
// without a copy of it in between.
inline google::protobuf::RepeatedField<double>* AddTensor(
    const std::string& name, int64_t size, proto::Checkpoint* checkpoint) {
  proto::Tensor* tensor = checkpoint->add_tensors();
  tensor->set_name(name);
  tensor->add_shape(size);
  tensor->mutable_values()->Reserve(static_cast<int>(size));
  return tensor->mutable_values();
}

// Appends a tensor `name` holding `values`.
template <typename T>
void PutTensor(const std::string& name, std::span<const T> values,
               proto::Checkpoint* checkpoint) {
  google::protobuf::RepeatedField<double>* out =
      AddTensor(name, static_cast<int64_t>(values.size()), checkpoint);
  for (const T& v : values) out->AddAlreadyReserved(static_cast<double>(v));
}

// The values of tensor `name`, which must have exactly `size` entries.
absl::StatusOr<std::span<const double>> GetTensor(
    const proto::Checkpoint& checkpoint, const std::string& name, int64_t size);

// The blob `name` (of commit e699389 and before), decoded; it must hold exactly
// `count` words.
absl::StatusOr<std::vector<int64_t>> GetWords(
    const proto::Checkpoint& checkpoint, const std::string& name, int count);
absl::StatusOr<std::vector<double>> GetDoubles(
    const proto::Checkpoint& checkpoint, const std::string& name, int count);
// The blob `name` as raw bytes.
absl::StatusOr<std::string> GetBlob(const proto::Checkpoint& checkpoint,
                                    const std::string& name);

}  // namespace shrinkrl::internal

#endif  // SHRINKRL_COMMON_STATE_CODEC_H_
