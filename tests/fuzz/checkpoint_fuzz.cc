// Checkpoint bytes through DecodeCheckpoint (common/checkpoint.h: the
// envelope) and every loader of what it holds: Learner::LoadFrom, the model
// server core's Restore after the reader of commit e699389's blobs
// (model_server/legacy_checkpoint.h), an in-process run's actor state
// (ActorCore::LoadFrom under "actor0", then stepped, as a resumed run steps
// it) and `shrinkrl eval`'s policy snapshot (deploy/cli/inputs.h). Bytes that
// are no envelope are taken as a bare payload, so the loaders are reached
// without a matching CRC. Each payload is loaded as it is and laid over a valid
// checkpoint of each kind (entries it names replace the valid ones), which
// reaches the checks deep inside the messages, blobs and tensors. A load may
// fail; it must not crash.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "actor/actor_core.h"
#include "common/check.h"
#include "common/checkpoint.h"
#include "deploy/cli/inputs.h"
#include "learner/config.h"
#include "learner/learner.h"
#include "model_server/legacy_checkpoint.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using shrinkrl::proto::Checkpoint;

Checkpoint Overlay(const Checkpoint& base, const Checkpoint& patch) {
  Checkpoint c = base;
  if (!patch.kind().empty()) c.set_kind(patch.kind());
  for (const auto& tensor : patch.tensors()) {
    bool replaced = false;
    for (auto& t : *c.mutable_tensors()) {
      if (t.name() == tensor.name()) {
        t = tensor;
        replaced = true;
        break;
      }
    }
    if (!replaced) *c.add_tensors() = tensor;
  }
  for (int i = 0; i < patch.adam_size(); ++i) {
    *(i < c.adam_size() ? c.mutable_adam(i) : c.add_adam()) = patch.adam(i);
  }
  for (const auto& [name, n] : patch.normalizers()) {
    (*c.mutable_normalizers())[name] = n;
  }
  for (const auto& [name, b] : patch.blobs()) (*c.mutable_blobs())[name] = b;
  for (const auto& [name, a] : patch.actors()) (*c.mutable_actors())[name] = a;
  if (patch.has_learner()) *c.mutable_learner() = patch.learner();
  if (patch.has_model_server_state()) {
    *c.mutable_model_server_state() = patch.model_server_state();
  }
  for (const auto& [name, b] : patch.replay_buffers()) {
    (*c.mutable_replay_buffers())[name] = b;
  }
  for (const auto& [name, m] : patch.dynamics_models()) {
    (*c.mutable_dynamics_models())[name] = m;
  }
  return c;
}

constexpr char kActorPrefix[] = "actor0";  // As learner/in_process.cc.

// One actor for every input, as one learner and one model server: a load
// that succeeds restores all of its state whatever came before, and it is
// stepped only then (a load that fails may leave it half restored, and no
// run steps an actor whose load failed). Building one per load (MuJoCo's
// data arenas) cost most of the target's time.
struct Loaders {
  std::unique_ptr<shrinkrl::Learner> learner;
  std::unique_ptr<shrinkrl::ModelServer> model_server;
  std::unique_ptr<shrinkrl::ActorCore> actor;
  shrinkrl::PolicySnapshot policy;
  Checkpoint valid_learner, valid_model_server, valid_actor;
};

Loaders& Get() {
  static Loaders* const loaders = [] {
    auto* l = new Loaders;
    auto learner = shrinkrl::Learner::Create(shrinkrl::TrainConfig(),
                                             shrinkrl::fuzz::Task());
    SHRINKRL_CHECK(learner.ok(), "fuzz set-up: cannot create a learner");
    l->learner = *std::move(learner);
    l->learner->SaveTo(&l->valid_learner);
    l->model_server = shrinkrl::fuzz::SmallModelServer(/*trained=*/true);
    l->model_server->ToCheckpoint(&l->valid_model_server);
    l->policy = l->learner->Snapshot();
    l->actor = std::make_unique<shrinkrl::ActorCore>(
        shrinkrl::fuzz::Task(),
        shrinkrl::ActorOptions{.num_envs = 2, .chunk_length = 4});
    SHRINKRL_CHECK(l->actor->SetPolicy(l->policy).ok(), "fuzz set-up: policy");
    l->actor->Collect(3);  // Open chunks and episode returns in the state.
    l->actor->SaveTo(kActorPrefix, &l->valid_actor);
    return l;
  }();
  return *loaders;
}

void LoadAll(const Checkpoint& c) {
  Loaders& l = Get();
  (void)l.learner->LoadFrom(c);
  Checkpoint upgraded = c;  // As ModelStateFiles::Read reads a file.
  if (shrinkrl::UpgradeLegacyModelServerCheckpoint(&upgraded).ok()) {
    (void)l.model_server->Restore(upgraded);
  }
  if (l.actor->LoadFrom(kActorPrefix, c).ok() &&
      l.actor->SetPolicy(l.policy).ok()) {
    l.actor->Collect(2);
  }
  (void)shrinkrl::cli::SnapshotFromCheckpoint(c, shrinkrl::fuzz::Task()->spec(),
                                              "fuzz");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  Checkpoint payload;
  absl::StatusOr<Checkpoint> decoded =
      shrinkrl::DecodeCheckpoint(bytes, "fuzz");
  if (decoded.ok()) {
    payload = *std::move(decoded);
  } else if (!payload.ParseFromString(bytes)) {
    return 0;
  }
  LoadAll(payload);
  Loaders& l = Get();
  LoadAll(Overlay(l.valid_learner, payload));
  LoadAll(Overlay(l.valid_model_server, payload));
  LoadAll(Overlay(l.valid_actor, payload));
  return 0;
}
