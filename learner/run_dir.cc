#include "learner/run_dir.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace shrinkrl {

absl::StatusOr<std::unique_ptr<CsvWriter>> CsvWriter::Open(
    const std::string& path, const std::vector<std::string>& columns) {
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  std::FILE* file = std::fopen(path.c_str(), "a");
  if (file == nullptr) {
    return absl::InternalError(
        absl::StrCat("cannot open '", path, "' for appending"));
  }
  if (!exists) {
    std::fprintf(file, "%s\n", absl::StrJoin(columns, ",").c_str());
    std::fflush(file);
  }
  return std::unique_ptr<CsvWriter>(new CsvWriter(file, path, columns.size()));
}

CsvWriter::~CsvWriter() { std::fclose(file_); }

absl::Status CsvWriter::Append(const std::vector<std::string>& values) {
  if (values.size() != columns_) {
    return absl::InternalError(absl::StrCat(
        "row of ", values.size(), " values for ", columns_, " columns"));
  }
  const std::string line = absl::StrCat(absl::StrJoin(values, ","), "\n");
  if (std::fputs(line.c_str(), file_) < 0 || std::fflush(file_) != 0) {
    return absl::InternalError(absl::StrCat("cannot write to '", path_, "'"));
  }
  return absl::OkStatus();
}

absl::Status PrepareRunDirectory(const std::string& dir, bool resume) {
  std::error_code ec;
  const bool exists = std::filesystem::exists(dir, ec);
  if (exists && !resume) {
    return absl::FailedPreconditionError(
        absl::StrCat("run directory '", dir,
                     "' already exists; pass --resume to continue it or choose "
                     "another --name"));
  }
  if (!exists && resume) {
    return absl::NotFoundError(
        absl::StrCat("--resume: run directory '", dir, "' does not exist"));
  }
  std::filesystem::create_directories(
      std::filesystem::path(dir) / "checkpoints", ec);
  if (ec) {
    return absl::InternalError(absl::StrCat("cannot create run directory '",
                                            dir, "': ", ec.message()));
  }
  return absl::OkStatus();
}

std::string CheckpointPath(const std::string& dir, const std::string& kind,
                           int64_t iteration) {
  return absl::StrFormat("%s/checkpoints/%s-%06d.ckpt", dir, kind, iteration);
}

std::vector<std::string> MainCheckpoints(const std::string& dir) {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& entry :
       std::filesystem::directory_iterator(dir + "/checkpoints", ec)) {
    const std::string file = entry.path().filename().string();
    if (file.starts_with("ckpt-") && file.ends_with(".ckpt")) {
      paths.push_back(entry.path().string());
    }
  }
  // Zero-padded iterations sort as numbers.
  std::sort(paths.rbegin(), paths.rend());
  return paths;
}

std::string CsvNumber(double v) { return absl::StrFormat("%.10g", v); }

}  // namespace shrinkrl
