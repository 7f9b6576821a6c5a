// An AddTransitions request from the wire through the model service's
// checks (model_server/rpc/model_service.h CheckTransitions). The service
// adds nothing unless every chunk passed, so the core must then accept
// every one of them: a chunk it refused after others were added would
// leave a half-added request in the buffer.
#include <cstddef>
#include <cstdint>

#include "common/check.h"
#include "model_server/rpc/model_service.h"
#include "proto/model_server.pb.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace shrinkrl;
  proto::AddTransitionsRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  absl::StatusOr<std::vector<TrajectoryChunk>> chunks =
      CheckTransitions(fuzz::Task()->spec(), request);
  if (!chunks.ok()) return 0;
  static auto* const core = fuzz::SmallModelServer(/*trained=*/false).release();
  for (const TrajectoryChunk& chunk : *chunks) {
    SHRINKRL_CHECK(core->AddTransitions(chunk).ok(),
                   "the core accepts what the service's check passed");
  }
  SHRINKRL_CHECK(core->Status().buffer_size <= 256, "the buffer is bounded");
  return 0;
}
