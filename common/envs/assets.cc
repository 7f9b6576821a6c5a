#include "common/envs/assets.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace shrinkrl {

std::vector<std::string> AssetSearchPath() {
  namespace fs = std::filesystem;
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("SHRINKRL_ASSET_DIR"); env && *env) {
    dirs.emplace_back(env);
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(
        (exe.parent_path().parent_path() / "share/shrinkrl/assets").string());
  }
  dirs.emplace_back(SHRINKRL_ASSET_INSTALL_DIR);
  dirs.emplace_back(SHRINKRL_ASSET_SOURCE_DIR);
  return dirs;
}

absl::StatusOr<std::string> FindAsset(const std::string& name) {
  const std::vector<std::string> dirs = AssetSearchPath();
  for (const std::string& dir : dirs) {
    const std::filesystem::path candidate = std::filesystem::path(dir) / name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) {
      return candidate.string();
    }
  }
  return absl::NotFoundError(
      absl::StrCat("model file '", name,
                   "' not found; searched: ", absl::StrJoin(dirs, ", "),
                   " (set SHRINKRL_ASSET_DIR to the folder holding it)"));
}

}  // namespace shrinkrl
