// A run's stored config.json, as `--resume` reads it back
// (learner/config.h CheckSameConfig), against a resolved config.
// The config's own JSON, whatever its step budget, must be accepted.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/check.h"
#include "learner/config.h"
#include "learner/training_loop.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace shrinkrl;
  static const TrainConfig config;
  static const std::string own = ConfigToJson(config);
  const std::string stored(reinterpret_cast<const char*>(data), size);
  const absl::Status status = CheckSameConfig(stored, config);
  SHRINKRL_CHECK(status.ok() || stored != own,
                 "the config's own JSON is the same experiment");
  return 0;
}
