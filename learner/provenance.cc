#include "learner/provenance.h"

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <fstream>
#include <string>

#include "absl/base/config.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/stubs/common.h"
#include "grpcpp/grpcpp.h"
#include "learner/config.h"

namespace shrinkrl {

extern const char kGitCommit[];  // git_commit.cc, generated at build time.

namespace {

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown";
}

}  // namespace

std::string ProvenanceJson(const std::string& task, uint32_t task_hash) {
  std::string j = "{\n";
  auto add = [&](const char* key, const std::string& value, bool last = false) {
    absl::StrAppend(&j, "  ", JsonQuote(key), ": ", JsonQuote(value),
                    last ? "\n" : ",\n");
  };
  add("git_commit", kGitCommit);
  add("build_type", SHRINKRL_BUILD_TYPE);
  add("cxx_flags", SHRINKRL_CXX_FLAGS);
  add("compiler", __VERSION__);
  add("cpu", CpuModel());
  add("mujoco", mj_versionString());
  add("eigen", absl::StrFormat("%d.%d.%d", EIGEN_WORLD_VERSION,
                               EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION));
  add("protobuf",
      google::protobuf::internal::VersionString(GOOGLE_PROTOBUF_VERSION));
  add("abseil", absl::StrCat(ABSL_LTS_RELEASE_VERSION));
  add("grpc", grpc::Version());
  add("task", task);
  add("task_hash", absl::StrFormat("%08x", task_hash), /*last=*/true);
  return j + "}\n";
}

}  // namespace shrinkrl
