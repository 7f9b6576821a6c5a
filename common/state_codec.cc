#include "common/state_codec.h"

#include <cstring>

#include "absl/strings/str_cat.h"

namespace shrinkrl::internal {
namespace {

// Fixed little-endian byte order, so a state directory moves between hosts.
template <typename T>
absl::StatusOr<std::vector<T>> DecodeFixed(const proto::Checkpoint& checkpoint,
                                           const std::string& name, int count) {
  auto it = checkpoint.blobs().find(name);
  if (it == checkpoint.blobs().end()) {
    return absl::NotFoundError(
        absl::StrCat("checkpoint has no entry '", name, "'"));
  }
  const std::string& bytes = it->second;
  if (bytes.size() != static_cast<size_t>(count) * 8) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint entry '", name, "' has ", bytes.size(),
                     " bytes, expected ", count * 8));
  }
  std::vector<T> out(count);
  for (int i = 0; i < count; ++i) {
    uint64_t bits = 0;
    for (int b = 0; b < 8; ++b) {
      bits |=
          static_cast<uint64_t>(static_cast<unsigned char>(bytes[i * 8 + b]))
          << (8 * b);
    }
    std::memcpy(&out[i], &bits, 8);
  }
  return out;
}

}  // namespace

absl::StatusOr<std::span<const double>> GetTensor(
    const proto::Checkpoint& checkpoint, const std::string& name,
    int64_t size) {
  for (const proto::Tensor& tensor : checkpoint.tensors()) {
    if (tensor.name() != name) continue;
    if (tensor.values_size() != size) {
      return absl::InvalidArgumentError(
          absl::StrCat("checkpoint tensor '", name, "' has ",
                       tensor.values_size(), " values, expected ", size));
    }
    return std::span<const double>(tensor.values().data(),
                                   static_cast<size_t>(size));
  }
  return absl::NotFoundError(
      absl::StrCat("checkpoint has no tensor '", name, "'"));
}

absl::StatusOr<std::vector<int64_t>> GetWords(
    const proto::Checkpoint& checkpoint, const std::string& name, int count) {
  return DecodeFixed<int64_t>(checkpoint, name, count);
}
absl::StatusOr<std::vector<double>> GetDoubles(
    const proto::Checkpoint& checkpoint, const std::string& name, int count) {
  return DecodeFixed<double>(checkpoint, name, count);
}

absl::StatusOr<std::string> GetBlob(const proto::Checkpoint& checkpoint,
                                    const std::string& name) {
  auto it = checkpoint.blobs().find(name);
  if (it == checkpoint.blobs().end()) {
    return absl::NotFoundError(
        absl::StrCat("checkpoint has no entry '", name, "'"));
  }
  return it->second;
}

}  // namespace shrinkrl::internal
