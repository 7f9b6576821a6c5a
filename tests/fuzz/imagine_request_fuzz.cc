// An Imagine request from the wire through the model server's checks
// (model_server/rpc/model_service.h FromWire, then ModelServer::Imagine's
// own) on an untrained and on a trained small server. Every chunk a
// successful rollout returns must pass the learner's ValidateChunk.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "common/check.h"
#include "model_server/rpc/model_service.h"
#include "proto/model_server.pb.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

// The production check allows up to kMaxImagineSteps (1,000,000) steps per
// request (model_server.h); the fuzzer caps what it imagines so an
// input stays fast. Requests above the cap are still checked untrained.
constexpr int kMaxFuzzSteps = 64;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace shrinkrl;
  proto::ImagineRequest wire;
  if (!wire.ParseFromArray(data, static_cast<int>(size))) return 0;
  const TaskSpec& spec = fuzz::Task()->spec();
  absl::StatusOr<ImagineRequest> request = FromWire(spec, wire);
  if (!request.ok()) return 0;

  static const auto* const untrained =
      fuzz::SmallModelServer(/*trained=*/false).release();
  const absl::StatusOr<std::vector<TrajectoryChunk>> none =
      untrained->Imagine(*request);
  SHRINKRL_CHECK(!none.ok(), "an untrained server imagines nothing");

  if (request->num_steps > kMaxFuzzSteps) return 0;
  static const auto* const trained =
      fuzz::SmallModelServer(/*trained=*/true).release();
  absl::StatusOr<std::vector<TrajectoryChunk>> chunks =
      trained->Imagine(*request);
  if (!chunks.ok()) return 0;
  int64_t steps = 0;
  for (const TrajectoryChunk& chunk : *chunks) {
    SHRINKRL_CHECK(
        ValidateChunk(chunk, spec.model_state_dim(), spec.act_dim).ok(),
        "an imagined chunk passes the learner's checks");
    steps += chunk.length();
  }
  SHRINKRL_CHECK(steps <= request->num_steps, "at most num_steps imagined");
  return 0;
}
