// Locating the tasks' MJCF model files at run time, with or without the
// source tree. Thread-safe (reads the environment and the filesystem only).
#ifndef SHRINKRL_COMMON_ENVS_ASSETS_H_
#define SHRINKRL_COMMON_ENVS_ASSETS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace shrinkrl {

// Directories searched for model files, in order: $SHRINKRL_ASSET_DIR, the
// install location relative to the running binary (<prefix>/bin/../share/
// shrinkrl/assets), the configured install prefix, the source tree.
std::vector<std::string> AssetSearchPath();

// Full path of the model file `name` (e.g. "hopper.xml"), or NOT_FOUND
// naming every directory that was searched.
absl::StatusOr<std::string> FindAsset(const std::string& name);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_ASSETS_H_
