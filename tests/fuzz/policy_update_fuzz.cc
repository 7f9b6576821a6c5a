// A PolicyUpdate from the wire as an actor takes it (actor/rpc/
// actor_client.cc): the policy converted from the wire and installed with
// ActorCore::SetPolicy, which must refuse what does not fit the task;
// a policy it admits is then stepped, so that ASan and UBSan watch every
// read of its weights and normalizer.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "actor/actor_core.h"
#include "common/wire.h"
#include "proto/learner.pb.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace shrinkrl;
  proto::PolicyUpdate update;
  if (!update.ParseFromArray(data, static_cast<int>(size))) return 0;
  // One actor for the process, as one actor takes update after update.
  static ActorCore* const core = new ActorCore(
      fuzz::Task(), ActorOptions{.actor_id = 0, .seed = 1, .chunk_length = 4});
  if (!core->SetPolicy(FromProto(update.policy())).ok()) return 0;
  (void)core->Collect(2);
  return 0;
}
