#include "common/checkpoint.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/wire_format_lite.h>

#include <algorithm>
#include <filesystem>
#include <string_view>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/crc32c.h"
#include "common/file_util.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

// The stored checksum is masked (as LevelDB masks its CRCs) so that a file
// truncated before its payload — empty payload, absent checksum field read
// as 0 — cannot pass: the masked CRC of "" is not 0.
uint32_t Mask(uint32_t crc) {
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

uint32_t MaskedCrc(const std::string& bytes) { return Mask(Crc32c(bytes)); }

// A ZeroCopyOutputStream over one 1 MiB buffer: each filled part goes to
// `sink` before the buffer is handed out again, so that a message is
// serialized in pieces without the whole of it in memory. The first error
// of `sink` stops it and is kept in `status`.
class ChunkStream final : public google::protobuf::io::ZeroCopyOutputStream {
 public:
  explicit ChunkStream(absl::FunctionRef<absl::Status(std::string_view)> sink)
      : buffer_(kSize), sink_(sink) {}
  bool Next(void** data, int* size) override {
    if (!Flush()) return false;
    *data = buffer_.data();
    *size = kSize;
    used_ = kSize;
    return true;
  }
  void BackUp(int count) override { used_ -= count; }
  int64_t ByteCount() const override { return flushed_ + used_; }
  // Hands the last part to `sink`.
  bool Flush() {
    if (used_ == 0) return true;
    status = sink_(std::string_view(buffer_.data(), used_));
    if (!status.ok()) return false;
    flushed_ += used_;
    used_ = 0;
    return true;
  }
  absl::Status status;

 private:
  static constexpr int kSize = 1 << 20;
  std::vector<char> buffer_;
  absl::FunctionRef<absl::Status(std::string_view)> sink_;
  int used_ = 0;
  int64_t flushed_ = 0;
};

// Serializes `checkpoint`, of `size` bytes, to `sink` in pieces; the
// sink's error, or INTERNAL naming `path` when it did not serialize to
// `size` bytes.
absl::Status SerializeInPieces(
    const proto::Checkpoint& checkpoint, size_t size, const std::string& path,
    absl::FunctionRef<absl::Status(std::string_view)> sink) {
  ChunkStream stream(sink);
  const bool serialized =
      checkpoint.SerializeToZeroCopyStream(&stream) && stream.Flush();
  RETURN_IF_ERROR(stream.status);
  if (!serialized || static_cast<size_t>(stream.ByteCount()) != size) {
    return absl::InternalError(absl::StrCat("the checkpoint for '", path,
                                            "' did not serialize to ", size,
                                            " bytes"));
  }
  return absl::OkStatus();
}

}  // namespace

std::string EncodeCheckpoint(const proto::Checkpoint& checkpoint) {
  proto::CheckpointFile file;
  file.set_magic(kCheckpointMagic);
  file.set_format_version(kCheckpointFormatVersion);
  std::string payload;
  checkpoint.SerializeToString(&payload);
  file.set_crc32c(MaskedCrc(payload));
  file.set_payload(std::move(payload));
  return file.SerializeAsString();
}

absl::StatusOr<proto::Checkpoint> DecodeCheckpoint(const std::string& bytes,
                                                   const std::string& source) {
  proto::CheckpointFile file;
  if (!file.ParseFromString(bytes) || file.magic() != kCheckpointMagic) {
    return absl::DataLossError(absl::StrCat(
        source, " is not a shrinkrl checkpoint (truncated or another format)"));
  }
  if (file.format_version() != kCheckpointFormatVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        source, " has checkpoint format version ", file.format_version(),
        "; this build reads version ", kCheckpointFormatVersion));
  }
  if (MaskedCrc(file.payload()) != file.crc32c()) {
    return absl::DataLossError(
        absl::StrCat(source, " is corrupted (checksum mismatch)"));
  }
  proto::Checkpoint checkpoint;
  if (!checkpoint.ParseFromString(file.payload())) {
    return absl::DataLossError(
        absl::StrCat(source, " has a checksummed but unparsable payload"));
  }
  return checkpoint;
}

// The same bytes as EncodeCheckpoint, without the two copies of the
// payload it assembles (a PPO-MBS snapshot of Hopper is 30 MB, written
// every iteration): the payload is serialized twice in pieces, once for
// its checksum and once into the file. CheckpointFile's fields are written
// in field-number order, so the payload comes last, after its tag and
// length.
absl::Status WriteCheckpoint(const std::string& path,
                             const proto::Checkpoint& checkpoint) {
  const size_t size = checkpoint.ByteSizeLong();
  uint32_t crc = 0;
  RETURN_IF_ERROR(
      SerializeInPieces(checkpoint, size, path, [&](std::string_view piece) {
        crc = Crc32cExtend(crc, piece);
        return absl::OkStatus();
      }));
  proto::CheckpointFile head;
  head.set_magic(kCheckpointMagic);
  head.set_format_version(kCheckpointFormatVersion);
  head.set_crc32c(Mask(crc));
  std::string prefix = head.SerializeAsString();
  if (size > 0) {  // An empty bytes field is not written.
    google::protobuf::io::StringOutputStream out(&prefix);
    google::protobuf::io::CodedOutputStream coded(&out);
    coded.WriteTag(google::protobuf::internal::WireFormatLite::MakeTag(
        proto::CheckpointFile::kPayloadFieldNumber,
        google::protobuf::internal::WireFormatLite::WIRETYPE_LENGTH_DELIMITED));
    coded.WriteVarint64(size);
  }
  return WriteFileAtomicallyWith(path, [&](int fd, const std::string& file) {
    RETURN_IF_ERROR(WriteAll(fd, prefix, file));
    return SerializeInPieces(
        checkpoint, size, path,
        [&](std::string_view piece) { return WriteAll(fd, piece, file); });
  });
}

absl::StatusOr<proto::Checkpoint> ReadCheckpoint(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  return DecodeCheckpoint(bytes, absl::StrCat("checkpoint '", path, "'"));
}

namespace {

// The entries of `folder` whose file name satisfies `match` (none when the
// folder cannot be read), in directory order.
template <typename Match>
std::vector<std::filesystem::path> EntriesNamed(const std::string& folder,
                                                Match match) {
  std::vector<std::filesystem::path> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (match(entry.path().filename().string())) found.push_back(entry.path());
  }
  return found;
}

}  // namespace

std::vector<std::string> CheckpointFiles(const std::string& checkpoints,
                                         const std::string& kind) {
  std::vector<std::string> paths;
  for (const auto& path :
       EntriesNamed(checkpoints, [&](const std::string& file) {
         return file.starts_with(kind + "-") && file.ends_with(".ckpt");
       })) {
    paths.push_back(path.string());
  }
  // Zero-padded iterations sort as numbers.
  std::sort(paths.rbegin(), paths.rend());
  return paths;
}

void PruneCheckpoints(const std::string& checkpoints, const std::string& kind,
                      size_t keep, int64_t keep_every) {
  const std::vector<std::string> files = CheckpointFiles(checkpoints, kind);
  for (size_t i = keep; i < files.size(); ++i) {
    // <kind>-<iteration>.ckpt
    const std::string name = std::filesystem::path(files[i]).stem().string();
    int64_t iteration = 0;
    if (keep_every > 0 &&
        absl::SimpleAtoi(absl::string_view(name).substr(kind.size() + 1),
                         &iteration) &&
        iteration % keep_every == 0) {
      continue;
    }
    std::error_code ec;
    std::filesystem::remove(files[i], ec);
  }
}

std::vector<std::string> RemoveUnfinishedWrites(const std::string& checkpoints,
                                                const std::string& kind) {
  std::vector<std::string> removed;
  for (const auto& path :
       EntriesNamed(checkpoints, [&](const std::string& file) {
         return file.starts_with("." + kind + "-") &&
                file.find(".ckpt.tmp.") != std::string::npos;
       })) {
    std::error_code ec;
    if (std::filesystem::remove(path, ec)) {
      removed.push_back(path.filename().string());
    }
  }
  std::sort(removed.begin(), removed.end());
  return removed;
}

}  // namespace shrinkrl
