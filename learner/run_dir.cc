#include "learner/run_dir.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/checkpoint.h"
#include "common/file_util.h"
#include "common/status_macros.h"

namespace shrinkrl {

absl::StatusOr<std::unique_ptr<CsvWriter>> CsvWriter::Open(
    const std::string& path, const std::vector<std::string>& columns) {
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  const std::string header = absl::StrJoin(columns, ",");
  if (exists) {
    // A resumed run written by a version with other columns would get rows
    // that do not match its header.
    ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
    const std::string first = text.substr(0, text.find('\n'));
    if (!text.empty() && first != header) {
      return absl::FailedPreconditionError(
          absl::StrCat("'", path,
                       "' has other columns than this version of shrinkrl "
                       "writes (its header: ",
                       first,
                       "); continue the run with the "
                       "version that started it"));
    }
  }
  std::FILE* file = std::fopen(path.c_str(), "a");
  if (file == nullptr) {
    return absl::InternalError(
        absl::StrCat("cannot open '", path, "' for appending"));
  }
  if (!exists) {
    std::fprintf(file, "%s\n", header.c_str());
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

absl::Status CheckRunDirectory(const std::string& dir, bool resume) {
  std::error_code ec;
  const bool holds_run = std::filesystem::exists(dir + "/config.json", ec);
  if (holds_run && !resume) {
    return absl::FailedPreconditionError(
        absl::StrCat("run directory '", dir,
                     "' already exists; pass --resume to continue it or choose "
                     "another --name"));
  }
  if (!holds_run && resume) {
    return absl::NotFoundError(absl::StrCat(
        "--resume: run directory '", dir, "' does not exist (or has no run)"));
  }
  return absl::OkStatus();
}

absl::Status PrepareRunDirectory(const std::string& dir, bool resume) {
  RETURN_IF_ERROR(CheckRunDirectory(dir, resume));
  std::error_code ec;
  for (const char* sub : {"checkpoints", "logs"}) {
    std::filesystem::create_directories(std::filesystem::path(dir) / sub, ec);
    if (ec) {
      return absl::InternalError(absl::StrCat("cannot create run directory '",
                                              dir, "': ", ec.message()));
    }
  }
  return absl::OkStatus();
}

std::string CheckpointPath(const std::string& dir, const std::string& kind,
                           int64_t iteration) {
  return absl::StrFormat("%s/checkpoints/%s-%06d.ckpt", dir, kind, iteration);
}

std::vector<std::string> MainCheckpoints(const std::string& dir) {
  return CheckpointFiles(dir + "/checkpoints", "ckpt");
}

std::string CsvNumber(double v) { return absl::StrFormat("%.10g", v); }

}  // namespace shrinkrl
