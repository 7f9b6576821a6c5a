// Writes the seed corpus of every fuzz target into DIR/<target>/ (the
// checked-in tests/fuzz/corpus was made by `fuzz_make_corpus
// tests/fuzz/corpus`, beside seeds in earlier commits' formats, named
// *_ccfa45b.* and *_e699389.ckpt, copied from tests/data and git history):
// a few small valid inputs each. Large tensors are
// left out of the checkpoint seeds; checkpoint_fuzz lays every input over a
// complete valid checkpoint.
#include <cstdio>
#include <filesystem>
#include <string>

#include "actor/actor_core.h"
#include "common/checkpoint.h"
#include "common/file_util.h"
#include "common/wire.h"
#include "learner/config.h"
#include "learner/learner.h"
#include "proto/learner.pb.h"
#include "proto/model_server.pb.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace shrinkrl;

std::string root;

void Write(const std::string& target, const std::string& name,
           const std::string& bytes) {
  const std::string dir = root + "/" + target;
  std::filesystem::create_directories(dir);
  SHRINKRL_CHECK(WriteFileAtomically(dir + "/" + name, bytes).ok(), "write");
}

proto::ImagineRequest Imagine(int num_steps, int horizon) {
  const TaskSpec& spec = fuzz::Task()->spec();
  GaussianPolicy<float> policy(spec.obs_dim, spec.act_dim, {4});
  Rng rng(1);
  policy.Init(rng);
  proto::ImagineRequest r;
  r.set_env_id(spec.id);
  ToProto(MakeSnapshot(3, policy, RunningNormalizer(spec.obs_dim)),
          r.mutable_policy());
  r.set_num_steps(num_steps);
  r.set_horizon(horizon);
  r.set_seed(7);
  return r;
}

// The bytes FuzzedDataProvider reads as the given values, in the order a
// target consumes them: ConsumeIntegralInRange(min, max) reads one byte
// for a range (max - min) below 2^8, two for one below 2^16 (the first
// read the high one), none for an empty range; ConsumeBool one byte. The
// provider reads from the end of the data, so the bytes are reversed.
class ProviderBytes {
 public:
  ProviderBytes& One(int offset) {
    read_.push_back(static_cast<char>(offset));
    return *this;
  }
  ProviderBytes& Two(int offset) {
    read_.push_back(static_cast<char>(offset >> 8));
    read_.push_back(static_cast<char>(offset & 0xff));
    return *this;
  }
  std::string Bytes() const {
    return std::string(read_.rbegin(), read_.rend());
  }

 private:
  std::string read_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  root = argv[1];
  const LoadedTask& task = *fuzz::Task();

  proto::PushRequest header;
  header.mutable_header()->set_env_id(task.spec().id);
  header.mutable_header()->set_spec_hash(task.spec_hash());
  header.mutable_header()->set_run_id("run");
  Write("push_request", "header", header.SerializeAsString());
  for (int steps : {1, 3}) {
    proto::PushRequest chunk;
    TrajectoryChunk c = fuzz::MakeChunk(steps, 0);
    c.truncated = steps == 1;
    ToProto(c, chunk.mutable_chunk());
    Write("push_request", "chunk" + std::to_string(steps),
          chunk.SerializeAsString());
  }

  proto::AddTransitionsRequest add;
  add.set_iteration(4);
  ToProto(fuzz::MakeChunk(2, 0), add.add_chunks());
  ToProto(fuzz::MakeChunk(3, 1), add.add_chunks());
  Write("add_transitions", "two_chunks", add.SerializeAsString());

  Write("imagine_request", "steps8_h4", Imagine(8, 4).SerializeAsString());

  proto::PolicyUpdate update;
  update.set_run_id("run");
  update.set_grant_steps(8);
  *update.mutable_policy() = Imagine(1, 1).policy();
  Write("policy_update", "hidden4", update.SerializeAsString());
  proto::ImagineRequest newest = Imagine(5, 2);
  newest.set_start_from_newest(10);
  Write("imagine_request", "newest10", newest.SerializeAsString());

  auto learner = Learner::Create(TrainConfig(), fuzz::Task());
  SHRINKRL_CHECK(learner.ok(), "learner");
  proto::Checkpoint l;
  (*learner)->SaveTo(&l);
  l.clear_tensors();
  l.clear_adam();
  l.mutable_learner()->clear_sts_history();
  Write("checkpoint", "learner_no_tensors.ckpt", EncodeCheckpoint(l));
  Write("checkpoint", "learner_payload", l.SerializeAsString());
  proto::Checkpoint m;
  fuzz::SmallModelServer(/*trained=*/true)->ToCheckpoint(&m);
  Write("checkpoint", "model_server.ckpt", EncodeCheckpoint(m));
  // An in-process run's actor state, as checkpoint_fuzz's valid actor.
  ActorCore actor(fuzz::Task(), {.num_envs = 2, .chunk_length = 4});
  SHRINKRL_CHECK(actor.SetPolicy((*learner)->Snapshot()).ok(), "actor policy");
  actor.Collect(3);
  proto::Checkpoint a;
  actor.SaveTo("actor0", &a);
  Write("checkpoint", "actor.ckpt", EncodeCheckpoint(a));

  const TrainConfig config;
  Write("resume_config", "config.json", ConfigToJson(config));
  TrainConfig longer = config;
  longer.set_steps(2'000'000);
  Write("resume_config", "longer.json", ConfigToJson(longer));

  // batch_book_fuzz's calls (its switch): 0 subscribe (id + 1, env ok),
  // 1 unsubscribe, 2 bind, 4 offer (serial, id, on a bound stream?, which,
  // run ok, steps - 1, versions back + 1, invalid), 5 open, 6 rebalance,
  // 7 close. Two actors fill one batch of 200:
  ProviderBytes one_batch;
  one_batch.One(0).Two(199).One(2).Two(0);  // lag 0, B 200, 2 actors
  one_batch.One(0).One(1).One(1).One(0).One(2).One(1);
  one_batch.One(2).One(0).One(2).One(1).One(5).One(6);
  for (int stream : {0, 1}) {
    one_batch.One(4).One(0).One(0).One(1).One(stream).One(1).Two(99).One(1).One(
        1);
  }
  one_batch.One(7);
  Write("batch_book", "one_batch", one_batch.Bytes());
  // Lag 1: an actor with an assigned id pushes, a second one joins, the
  // next version keeps the chunk, the first actor leaves and its stream's
  // next chunk is stale.
  ProviderBytes lag;
  lag.One(1).Two(49).One(1).Two(300);  // lag 1, B 50, 1 actor, bound 300
  lag.One(0).One(0).One(1).One(2).One(0).One(5);
  lag.One(4).One(0).One(0).One(1).One(1).Two(79).One(1).One(1);
  lag.One(0).One(2).One(1).One(5).One(1).One(0);
  lag.One(4).One(0).One(0).One(1).One(1).Two(9).One(2).One(1).One(7);
  Write("batch_book", "lag_and_leave", lag.Bytes());

  Write("replay_action", "hopper", std::string("\x02") + "0.1,-0.2, 0.3");
  Write("replay_action", "one", std::string("\x00", 1) + "1e-3");
  return 0;
}
