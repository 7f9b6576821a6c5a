#include "common/checkpoint.h"

#include <algorithm>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "common/crc32c.h"
#include "common/file_util.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

// The stored checksum is masked (as LevelDB masks its CRCs) so that a file
// truncated before its payload — empty payload, absent checksum field read
// as 0 — cannot pass: the masked CRC of "" is not 0.
uint32_t MaskedCrc(const std::string& bytes) {
  const uint32_t crc = Crc32c(bytes);
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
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

absl::Status WriteCheckpoint(const std::string& path,
                             const proto::Checkpoint& checkpoint) {
  return WriteFileAtomically(path, EncodeCheckpoint(checkpoint));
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
                      size_t keep) {
  const std::vector<std::string> files = CheckpointFiles(checkpoints, kind);
  for (size_t i = keep; i < files.size(); ++i) {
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
