// One `shrinkrl replay` input line through ParseAction
// (deploy/cli/inputs.h). The first byte picks act_dim (1..17), the rest is
// the line. An accepted line gives act_dim finite numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "common/check.h"
#include "deploy/cli/inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int act_dim = 1 + data[0] % 17;
  const absl::string_view line(reinterpret_cast<const char*>(data + 1),
                               size - 1);
  std::vector<double> action(act_dim, std::nan(""));
  const std::string error = shrinkrl::cli::ParseAction(line, act_dim, action);
  if (!error.empty()) return 0;
  for (double a : action) {
    SHRINKRL_CHECK(std::isfinite(a), "an accepted line is finite numbers");
  }
  return 0;
}
