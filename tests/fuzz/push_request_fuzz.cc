// A PushTrajectories message from the wire through the learner's checks
// (learner/rpc/batch_book.h): a header as the first message of a
// stream, or a chunk of a stream whose header was valid. What the checks
// admit must be a chunk the learner can index safely.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "common/check.h"
#include "learner/rpc/batch_book.h"
#include "proto/learner.pb.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace shrinkrl;
  proto::PushRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  const LoadedTask& task = *fuzz::Task();
  if (request.has_header()) {
    (void)CheckStreamHeader(task, request.header());
    return 0;
  }
  proto::StreamHeader header;
  header.set_actor_id(0);
  header.set_env_id(task.spec().id);
  header.set_spec_hash(task.spec_hash());
  SHRINKRL_CHECK(CheckStreamHeader(task, header).ok(), "a valid header");
  absl::StatusOr<TrajectoryChunk> chunk =
      CheckChunk(task, header, request.chunk());
  if (!chunk.ok()) return 0;
  const int t = chunk->length();
  SHRINKRL_CHECK(t > 0 && chunk->state_dim == task.spec().model_state_dim() &&
                     chunk->act_dim == task.spec().act_dim,
                 "an admitted chunk has the task's shape");
  SHRINKRL_CHECK(
      chunk->states.size() == static_cast<size_t>((t + 1) * chunk->state_dim) &&
          chunk->actions.size() == static_cast<size_t>(t * chunk->act_dim) &&
          chunk->log_probs.size() == static_cast<size_t>(t) &&
          chunk->episode_steps.size() == static_cast<size_t>(t),
      "an admitted chunk's fields have T-consistent sizes");
  // What the learner reads of every step.
  double sum = 0.0;
  for (int i = 0; i < t; ++i) {
    sum += chunk->state(i + 1)[chunk->state_dim - 1] +
           chunk->action(i)[chunk->act_dim - 1] + chunk->rewards[i];
  }
  volatile double sink = sum;  // ASan checks the reads above.
  (void)sink;
  return 0;
}
