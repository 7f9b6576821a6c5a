#include "model_server/model_server.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "common/checkpoint.h"
#include "common/gaussian_policy.h"
#include "common/state_codec.h"
#include "google/protobuf/util/message_differencer.h"
#include "tests/model_server/test_data.h"

namespace shrinkrl {
namespace {

std::shared_ptr<const LoadedTask> Load(const char* id) {
  auto task = LoadedTask::Load(id);
  SHRINKRL_CHECK(task.ok(), "cannot load the test task");
  return *task;
}

// Small sizes: no behaviour tested here depends on them.
ModelServerOptions SmallOptions(uint64_t seed = 1) {
  ModelServerOptions o;
  o.buffer_capacity = 3000;
  o.train_subset = 1000;
  o.epochs = 2;
  o.batch_size = 128;
  o.model.hidden = {32, 32};
  o.sync_model = true;
  o.seed = seed;
  return o;
}

std::unique_ptr<ModelServer> MakeServer(std::shared_ptr<const LoadedTask> task,
                                        const ModelServerOptions& options) {
  auto server = ModelServer::Create(std::move(task), options);
  SHRINKRL_CHECK(server.ok(), "cannot create the model server");
  return *std::move(server);
}

void AddAll(ModelServer& server, const std::vector<TrajectoryChunk>& chunks) {
  for (const TrajectoryChunk& c : chunks) {
    ASSERT_TRUE(server.AddTransitions(c).ok());
  }
}

struct TestPolicy {
  GaussianPolicy<float> policy;
  RunningNormalizer normalizer;
};

TestPolicy MakePolicy(const TaskSpec& spec,
                      const std::vector<TrajectoryChunk>& chunks) {
  TestPolicy p{GaussianPolicy<float>(spec.obs_dim, spec.act_dim),
               RunningNormalizer(spec.obs_dim)};
  Rng rng(77);
  p.policy.Init(rng);
  p.policy.log_std().setConstant(-0.5f);
  for (const TrajectoryChunk& c : chunks) {
    for (int t = 0; t <= c.length(); ++t) {
      p.normalizer.Update(std::span<const double>(c.state(t), spec.obs_dim));
    }
  }
  return p;
}

ImagineRequest Request(const TestPolicy& p, int num_steps, int horizon,
                       uint64_t seed) {
  ImagineRequest r;
  r.policy = MakeSnapshot(42, p.policy, p.normalizer);
  r.num_steps = num_steps;
  r.horizon = horizon;
  r.seed = seed;
  return r;
}

std::vector<double> Tensor(const proto::Checkpoint& c, const std::string& n) {
  for (const proto::Tensor& t : c.tensors()) {
    if (t.name() == n) return {t.values().begin(), t.values().end()};
  }
  ADD_FAILURE() << "no tensor " << n;
  return {};
}

// The served model's tensor `n`: its own, or the training model's where
// the checkpoint says the served model is a copy of that one.
std::vector<double> ServedTensor(const proto::Checkpoint& c,
                                 const std::string& n) {
  const bool copy = c.model_server_state().served() ==
                    proto::ModelServerState::SERVED_IS_TRAINING_MODEL;
  return Tensor(c, std::string("model_server/") +
                       (copy ? "train_model/" : "served_model/") + n);
}

std::vector<double> ServedTensor(ModelServer& server, const std::string& n) {
  proto::Checkpoint c;
  server.ToCheckpoint(&c);
  return ServedTensor(c, n);
}

bool HasTensor(const proto::Checkpoint& c, const std::string& n) {
  return std::any_of(c.tensors().begin(), c.tensors().end(),
                     [&](const proto::Tensor& t) { return t.name() == n; });
}

void ExpectSameChunks(const std::vector<TrajectoryChunk>& a,
                      const std::vector<TrajectoryChunk>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].states, b[i].states) << "chunk " << i;
    EXPECT_EQ(a[i].actions, b[i].actions) << "chunk " << i;
    EXPECT_EQ(a[i].log_probs, b[i].log_probs) << "chunk " << i;
    EXPECT_EQ(a[i].rewards, b[i].rewards) << "chunk " << i;
    EXPECT_EQ(a[i].episode_steps, b[i].episode_steps) << "chunk " << i;
    EXPECT_EQ(a[i].terminated, b[i].terminated) << "chunk " << i;
    EXPECT_EQ(a[i].truncated, b[i].truncated) << "chunk " << i;
  }
}

class ModelServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    hopper_ = Load("hopper");
    data_ = testing::RandomActionChunks(hopper_, 2000, 5);
  }
  std::shared_ptr<const LoadedTask> hopper_;
  std::vector<TrajectoryChunk> data_;
};

TEST_F(ModelServerTest, ImagineWithoutATrainedModelFailsPrecondition) {
  auto server = MakeServer(hopper_, SmallOptions());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  EXPECT_EQ(server->Imagine(Request(p, 300, 30, 1)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  AddAll(*server, data_);
  EXPECT_EQ(server->Imagine(Request(p, 300, 30, 1)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_FALSE(server->Status().has_model);
}

// Issue 10, item 4: a request is bounded in size, and one whose caller
// gave up stops before its next step.
TEST_F(ModelServerTest, ImagineBeyondTheStepLimitIsInvalidArgument) {
  auto server = MakeServer(hopper_, SmallOptions());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  const absl::Status s =
      server->Imagine(Request(p, kMaxImagineSteps + 1, 30, 1)).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("expected in [1, 1000000]"));
}

TEST_F(ModelServerTest, CancelledImagineStopsBeforeItsNextStep) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  ImagineRequest request = Request(p, 3000, 30, 1);
  ASSERT_TRUE(server->Imagine(request).ok());
  std::atomic<bool> cancelled{true};
  request.cancelled = &cancelled;
  const absl::Status s = server->Imagine(request).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kCancelled);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("after 0 of 30 steps"));
}

TEST_F(ModelServerTest, TrainsEveryFifthIterationAndResetsEveryFifteenth) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  const auto more = testing::RandomActionChunks(hopper_, 100, 6);
  std::vector<double> target_mean;
  for (int i = 0; i <= 15; ++i) {
    AddAll(*server, more);  // New data changes statistics a reset would use.
    ASSERT_TRUE(server->OnPolicyIteration(i).ok());
    const ModelServerStatus s = server->Status();
    EXPECT_EQ(s.model_version, 1 + i / 5) << "iteration " << i;
    EXPECT_TRUE(s.has_model);
    EXPECT_EQ(s.last_iteration, i);
    if (i % 5 != 0) continue;
    const std::vector<double> mean = ServedTensor(*server, "target_mean");
    if (i == 5 || i == 10) {
      EXPECT_EQ(mean, target_mean) << "iteration " << i;
    }
    if (i == 15) {
      EXPECT_NE(mean, target_mean);
    }
    target_mean = mean;
  }
}

TEST_F(ModelServerTest, ReportsLossesOfTheServedModel) {
  ModelServerOptions o = SmallOptions();
  o.epochs = 20;
  o.model.learning_rate = 1e-3;
  auto server = MakeServer(hopper_, o);
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const ModelServerStatus s = server->Status();
  EXPECT_EQ(s.buffer_size, s.transitions_added);  // Below capacity.
  EXPECT_GE(s.buffer_size, 2000);
  EXPECT_GT(s.val_loss, 0.0);
  EXPECT_GT(s.train_loss, 0.0);
  EXPECT_LT(s.val_loss, s.zero_delta_val_loss);
  EXPECT_GE(s.best_epoch, 1);
  EXPECT_LE(s.best_epoch, 20);
  EXPECT_FALSE(s.training_in_flight);
}

TEST_F(ModelServerTest, ScheduledTrainingWithoutDataIsSkipped) {
  auto server = MakeServer(hopper_, SmallOptions());
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  EXPECT_FALSE(server->Status().has_model);
  EXPECT_EQ(server->Status().trainings_skipped, 1);
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(5).ok());
  EXPECT_TRUE(server->Status().has_model);
  EXPECT_EQ(server->Status().model_version, 1);
}

TEST_F(ModelServerTest, IterationsThatDoNotIncreaseAreRejected) {
  auto server = MakeServer(hopper_, SmallOptions());
  ASSERT_TRUE(server->OnPolicyIteration(3).ok());
  EXPECT_EQ(server->OnPolicyIteration(3).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(server->OnPolicyIteration(1).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(ModelServerTest, ChunksOfAnotherTaskAreRejected) {
  auto server = MakeServer(hopper_, SmallOptions());
  TrajectoryChunk c = data_[0];
  c.env_id = "walker2d";
  EXPECT_EQ(server->AddTransitions(c).code(),
            absl::StatusCode::kInvalidArgument);
  c.env_id = "Hopper-v3";
  EXPECT_TRUE(server->AddTransitions(c).ok());
  EXPECT_EQ(server->Status().buffer_size, c.length());
}

TEST_F(ModelServerTest, BadOptionsAreRejected) {
  ModelServerOptions o = SmallOptions();
  o.reset_every = 7;
  EXPECT_EQ(ModelServer::Create(hopper_, o).status().code(),
            absl::StatusCode::kInvalidArgument);
  o = SmallOptions();
  o.validation_fraction = 0.0;
  EXPECT_EQ(ModelServer::Create(hopper_, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(ModelServerTest, SyncTrainingIsDeterministicForASeed) {
  std::vector<std::vector<double>> params;
  std::vector<double> losses;
  for (uint64_t seed : {3, 3, 4}) {
    auto server = MakeServer(hopper_, SmallOptions(seed));
    AddAll(*server, data_);
    for (int i = 0; i <= 5; ++i) ASSERT_TRUE(server->OnPolicyIteration(i).ok());
    params.push_back(ServedTensor(*server, "params"));
    losses.push_back(server->Status().val_loss);
  }
  EXPECT_EQ(params[0], params[1]);
  EXPECT_EQ(losses[0], losses[1]);
  EXPECT_NE(params[0], params[2]);
}

TEST_F(ModelServerTest, BackgroundTrainingGivesTheSyncModel) {
  ModelServerOptions async = SmallOptions(3);
  async.sync_model = false;
  auto background = MakeServer(hopper_, async);
  auto sync = MakeServer(hopper_, SmallOptions(3));
  for (ModelServer* s : {background.get(), sync.get()}) {
    AddAll(*s, data_);
    for (int i = 0; i <= 15; ++i) {
      ASSERT_TRUE(s->OnPolicyIteration(i).ok());
      // A reset never drops the model being served.
      if (i == 15) {
        EXPECT_TRUE(s->Status().has_model);
      }
    }
    s->WaitForTraining();
    EXPECT_FALSE(s->Status().training_in_flight);
    EXPECT_EQ(s->Status().model_version, 4);
  }
  EXPECT_EQ(ServedTensor(*background, "params"), ServedTensor(*sync, "params"));
}

TEST_F(ModelServerTest, ImagineReturnsTheRequestedStepsWithinTheHorizon) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  const int num_steps = 1000, horizon = 30;
  auto chunks = server->Imagine(Request(p, num_steps, horizon, 9));
  ASSERT_TRUE(chunks.ok()) << chunks.status();
  ASSERT_EQ(chunks->size(), 34u);  // ceil(1000 / 30); the last one has 10.
  const TaskSpec& spec = hopper_->spec();
  const Task& task = hopper_->task();
  int steps = 0, lost_to_termination = 0, terminated = 0;
  for (size_t i = 0; i < chunks->size(); ++i) {
    const TrajectoryChunk& c = (*chunks)[i];
    const int limit = i + 1 == chunks->size() ? 10 : horizon;
    ASSERT_TRUE(ValidateChunk(c, spec.model_state_dim(), spec.act_dim).ok());
    EXPECT_EQ(c.actor_id, -1);
    EXPECT_EQ(c.policy_version, 42);
    EXPECT_EQ(c.env_id, "hopper");
    EXPECT_LE(c.length(), limit);
    EXPECT_NE(c.terminated, c.truncated);
    // Terminated exactly when done(s') fires; otherwise at the horizon.
    EXPECT_EQ(c.terminated, task.Terminated({c.state(c.length()),
                                             size_t(spec.model_state_dim())}));
    if (c.truncated) {
      EXPECT_EQ(c.length(), limit);
    }
    for (int t = 1; t < c.length(); ++t) {
      EXPECT_FALSE(
          task.Terminated({c.state(t), size_t(spec.model_state_dim())}));
    }
    steps += c.length();
    if (c.terminated) {
      ++terminated;
      lost_to_termination += limit - c.length();
    }
  }
  EXPECT_EQ(steps + lost_to_termination, num_steps);
  std::printf("imagined %d steps, %d of %zu rollouts terminated\n", steps,
              terminated, chunks->size());
}

TEST_F(ModelServerTest, ImaginedRewardsAndLogProbsMatchTheReturnedData) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  auto chunks = server->Imagine(Request(p, 600, 30, 2));
  ASSERT_TRUE(chunks.ok()) << chunks.status();
  const TaskSpec& spec = hopper_->spec();
  const int sd = spec.model_state_dim(), ad = spec.act_dim;
  int clipped_actions = 0;
  for (const TrajectoryChunk& c : *chunks) {
    RowMatrix<double> obs(c.length(), spec.obs_dim);
    RowMatrix<float> actions(c.length(), ad);
    for (int t = 0; t < c.length(); ++t) {
      std::vector<double> a(c.action(t), c.action(t) + ad);
      for (int j = 0; j < ad; ++j) {
        actions(t, j) = static_cast<float>(a[j]);
        if (std::abs(a[j]) > 1.0) ++clipped_actions;
        a[j] = std::clamp(a[j], spec.act_low[j], spec.act_high[j]);
      }
      EXPECT_EQ(c.rewards[t], hopper_->task().Reward(
                                  {c.state(t), size_t(sd)}, a,
                                  {c.state(t + 1), size_t(sd)}, hopper_->dt()));
      std::copy_n(c.state(t), spec.obs_dim, obs.row(t).data());
    }
    // The policy acted on the normalized observation prefix.
    p.normalizer.Normalize<double>({obs.data(), size_t(obs.size())});
    Mlp<float>::Workspace ws;
    const RowMatrix<float> obs_f = obs.cast<float>();
    p.policy.Mean(obs_f, &ws);
    const Vector<float> logp = p.policy.LogProb(ws.output(), actions);
    for (int t = 0; t < c.length(); ++t) {
      EXPECT_NEAR(c.log_probs[t], logp(t), 1e-4);
    }
  }
  EXPECT_GT(clipped_actions, 0);  // The stored actions are the unclipped ones.
}

TEST_F(ModelServerTest, ImagineStartsFromRealStatesEarlyEnoughForTheHorizon) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  std::set<std::pair<int, std::vector<double>>> real;
  const int sd = hopper_->spec().model_state_dim();
  for (const TrajectoryChunk& c : data_) {
    for (int t = 0; t < c.length(); ++t) {
      real.insert({c.episode_steps[t], {c.state(t), c.state(t) + sd}});
    }
  }
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  // T_max = 1000: starts must have episode time <= 5.
  auto chunks = server->Imagine(Request(p, 995 * 4, 995, 3));
  ASSERT_TRUE(chunks.ok()) << chunks.status();
  ASSERT_EQ(chunks->size(), 4u);
  for (const TrajectoryChunk& c : *chunks) {
    EXPECT_LE(c.episode_steps[0], 5);
    EXPECT_TRUE(real.count({c.episode_steps[0], {c.state(0), c.state(0) + sd}}))
        << "start state is not a real state with its episode time";
    for (int t = 1; t < c.length(); ++t) {
      EXPECT_EQ(c.episode_steps[t], c.episode_steps[0] + t);
    }
  }
}

// The paper's order: with start_from_newest = N every rollout starts from
// one of the N transitions added last (the learner's current batch), never
// from an older batch still in the buffer.
TEST_F(ModelServerTest, ImagineStartsFromTheNewestTransitionsWhenAsked) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  const std::vector<TrajectoryChunk> newest =
      testing::RandomActionChunks(hopper_, 500, 9);
  AddAll(*server, newest);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const int sd = hopper_->spec().model_state_dim();
  std::set<std::vector<double>> current;
  int n = 0;
  for (const TrajectoryChunk& c : newest) {
    for (int t = 0; t < c.length(); ++t, ++n) {
      current.insert({c.state(t), c.state(t) + sd});
    }
  }
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  ImagineRequest request = Request(p, 3000, 10, 4);
  request.start_from_newest = n;
  auto chunks = server->Imagine(request);
  ASSERT_TRUE(chunks.ok()) << chunks.status();
  ASSERT_FALSE(chunks->empty());
  for (const TrajectoryChunk& c : *chunks) {
    EXPECT_TRUE(current.count({c.state(0), c.state(0) + sd}))
        << "rollout " << c.env_index << " starts outside the newest batch";
  }
  // Without it, the older transitions are starts too.
  auto all = server->Imagine(Request(p, 3000, 10, 4));
  ASSERT_TRUE(all.ok()) << all.status();
  int outside = 0;
  for (const TrajectoryChunk& c : *all) {
    outside += current.count({c.state(0), c.state(0) + sd}) == 0;
  }
  EXPECT_GT(outside, 0);
  request.start_from_newest = -1;
  EXPECT_EQ(server->Imagine(request).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ModelServerReacherTest, ImagineStartsReacherOnlyFromInitialStates) {
  auto reacher = Load("reacher");
  auto server = MakeServer(reacher, SmallOptions());
  const auto data = testing::RandomActionChunks(reacher, 1000, 8, 16);
  AddAll(*server, data);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(reacher->spec(), data);
  auto chunks = server->Imagine(Request(p, 200, 10, 4));
  ASSERT_TRUE(chunks.ok()) << chunks.status();
  ASSERT_EQ(chunks->size(), 20u);
  for (const TrajectoryChunk& c : *chunks) EXPECT_EQ(c.episode_steps[0], 0);
}

TEST_F(ModelServerTest, ImagineIsDeterministicForASeed) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  auto a = server->Imagine(Request(p, 900, 30, 5));
  auto b = server->Imagine(Request(p, 900, 30, 5));
  auto c = server->Imagine(Request(p, 900, 30, 6));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ExpectSameChunks(*a, *b);
  EXPECT_NE((*a)[0].states, (*c)[0].states);
}

TEST_F(ModelServerTest, ImagineRejectsAPolicyOfTheWrongShape) {
  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  ImagineRequest r = Request(p, 300, 30, 1);
  r.policy.params.pop_back();
  EXPECT_EQ(server->Imagine(r).status().code(),
            absl::StatusCode::kInvalidArgument);
  r = Request(p, 300, 30, 1);
  r.policy.obs_normalizer = RunningNormalizer(5).ToProto();
  EXPECT_EQ(server->Imagine(r).status().code(),
            absl::StatusCode::kInvalidArgument);
  r = Request(p, 300, 0, 1);
  EXPECT_EQ(server->Imagine(r).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Hidden sizes whose parameter count overflowed int64 (UBSan stopped
  // there; tests/fuzz/regressions/imagine_request holds the wire form).
  r = Request(p, 300, 30, 1);
  r.policy.hidden = {INT_MAX, INT_MAX, INT_MAX};
  EXPECT_EQ(server->Imagine(r).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(ModelServerTest, CheckpointRoundTripContinuesIdentically) {
  const auto first =
      std::vector<TrajectoryChunk>(data_.begin(), data_.begin() + 40);
  const auto second = testing::RandomActionChunks(hopper_, 1500, 9);
  auto original = MakeServer(hopper_, SmallOptions(12));
  AddAll(*original, first);
  for (int i = 0; i <= 7; ++i) ASSERT_TRUE(original->OnPolicyIteration(i).ok());

  proto::Checkpoint saved;
  original->ToCheckpoint(&saved);
  auto decoded = DecodeCheckpoint(EncodeCheckpoint(saved), "test");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  // Another seed: everything that matters must come from the checkpoint.
  auto resumed = MakeServer(hopper_, SmallOptions(99));
  ASSERT_TRUE(resumed->FromCheckpoint(*decoded).ok());

  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  std::vector<std::vector<TrajectoryChunk>> imagined;
  for (ModelServer* s : {original.get(), resumed.get()}) {
    AddAll(*s, second);  // Wraps the 3000-transition buffer.
    for (int i = 8; i <= 15; ++i) ASSERT_TRUE(s->OnPolicyIteration(i).ok());
    auto chunks = s->Imagine(Request(p, 600, 30, 13));
    ASSERT_TRUE(chunks.ok()) << chunks.status();
    imagined.push_back(*std::move(chunks));
  }
  ExpectSameChunks(imagined[0], imagined[1]);
  const ModelServerStatus a = original->Status(), b = resumed->Status();
  EXPECT_EQ(a.model_version, b.model_version);
  EXPECT_EQ(a.val_loss, b.val_loss);
  EXPECT_EQ(a.train_loss, b.train_loss);
  EXPECT_EQ(a.transitions_added, b.transitions_added);
  proto::Checkpoint ca, cb;
  original->ToCheckpoint(&ca);
  resumed->ToCheckpoint(&cb);
  EXPECT_EQ(ServedTensor(ca, "params"), ServedTensor(cb, "params"));
  for (const char* name :
       {"model_server/train_model/params", "model_server/buffer/states",
        "model_server/buffer/flags"}) {
    EXPECT_EQ(Tensor(ca, name), Tensor(cb, name)) << name;
  }
  EXPECT_EQ(ca.adam(0).m().values().size(), cb.adam(0).m().values().size());
  EXPECT_TRUE(std::equal(ca.adam(0).v().values().begin(),
                         ca.adam(0).v().values().end(),
                         cb.adam(0).v().values().begin()));
}

// After a training the served model is a copy of the training model: a
// checkpoint holds it once, and restores both.
TEST_F(ModelServerTest, CheckpointHoldsTheServedCopyOfTheTrainingModelOnce) {
  auto original = MakeServer(hopper_, SmallOptions(12));
  AddAll(*original, data_);
  ASSERT_TRUE(original->OnPolicyIteration(0).ok());  // Trains.
  proto::Checkpoint saved;
  original->ToCheckpoint(&saved);
  EXPECT_EQ(saved.model_server_state().served(),
            proto::ModelServerState::SERVED_IS_TRAINING_MODEL);
  EXPECT_FALSE(HasTensor(saved, "model_server/served_model/params"));
  EXPECT_EQ(saved.adam_size(), 1);

  auto resumed = MakeServer(hopper_, SmallOptions(99));
  ASSERT_TRUE(resumed->FromCheckpoint(saved).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  auto a = original->Imagine(Request(p, 300, 10, 4));
  auto b = resumed->Imagine(Request(p, 300, 10, 4));
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectSameChunks(*a, *b);

  // The mark without a training model to copy names what is wrong.
  proto::Checkpoint broken = saved;
  broken.mutable_model_server_state()->set_has_training_model(false);
  const absl::Status status = resumed->FromCheckpoint(broken);
  EXPECT_TRUE(absl::IsInvalidArgument(status)) << status;
  EXPECT_THAT(std::string(status.message()),
              ::testing::HasSubstr("copy of its training model"));
}

// A training that has finished when the state before it is completed
// leaves nothing pending: the state restores as the trained one.
TEST_F(ModelServerTest, StateBeforeAFinishedTrainingRestoresToTheTrainedState) {
  auto original = MakeServer(hopper_, SmallOptions(12));
  AddAll(*original, data_);
  for (int i = 0; i <= 4; ++i) ASSERT_TRUE(original->OnPolicyIteration(i).ok());
  proto::Checkpoint before;
  ASSERT_TRUE(original->OnPolicyIteration(5, &before).ok());  // Trains.
  ASSERT_TRUE(original->CompleteState(&before).ok());
  EXPECT_FALSE(before.model_server_state().has_pending_iteration());
  auto resumed = MakeServer(hopper_, SmallOptions(99));
  ASSERT_TRUE(resumed->Restore(before).ok());
  original->WaitForTraining();
  resumed->WaitForTraining();
  const ModelServerStatus a = original->Status(), b = resumed->Status();
  EXPECT_EQ(a.last_iteration, 5);
  EXPECT_EQ(b.last_iteration, 5);
  EXPECT_EQ(a.model_version, b.model_version);
  EXPECT_EQ(a.val_loss, b.val_loss);
  EXPECT_EQ(ServedTensor(*original, "params"),
            ServedTensor(*resumed, "params"));
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  auto x = original->Imagine(Request(p, 300, 30, 4));
  auto y = resumed->Imagine(Request(p, 300, 30, 4));
  ASSERT_TRUE(x.ok() && y.ok());
  ExpectSameChunks(*x, *y);
  // A plain checkpoint has nothing pending: Restore is FromCheckpoint.
  proto::Checkpoint plain;
  original->ToCheckpoint(&plain);
  auto again = MakeServer(hopper_, SmallOptions(7));
  ASSERT_TRUE(again->Restore(plain).ok());
  EXPECT_EQ(again->Status().model_version, a.model_version);
}

// Background options whose training lasts about 0.2 s here (Release; tens
// of times longer under the sanitizers), long beside the microseconds of
// an iteration that schedules none.
ModelServerOptions SlowBackgroundOptions(uint64_t seed) {
  ModelServerOptions o = SmallOptions(seed);
  o.sync_model = false;
  o.epochs = 25;
  o.model.hidden = {128, 128};
  return o;
}

TEST_F(ModelServerTest, IterationsWithoutATrainingDoNotWaitForTheOneInFlight) {
  auto server = MakeServer(hopper_, SlowBackgroundOptions(12));
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());  // Starts a training.
  for (int i = 1; i <= 4; ++i) ASSERT_TRUE(server->OnPolicyIteration(i).ok());
  EXPECT_TRUE(server->Status().training_in_flight);
  EXPECT_EQ(server->Status().last_iteration, 4);
  ASSERT_TRUE(server->OnPolicyIteration(5).ok());  // Waits, then trains.
  server->WaitForTraining();
  EXPECT_EQ(server->Status().model_version, 2);
}

// A snapshot need not wait for a training: while one is in flight, the
// state before an iteration is the one from before that training, and
// restored it re-runs that training to the same model.
TEST_F(ModelServerTest, StateBeforeDuringATrainingReRunsThatTraining) {
  auto original = MakeServer(hopper_, SlowBackgroundOptions(12));
  AddAll(*original, data_);
  ASSERT_TRUE(original->OnPolicyIteration(0).ok());
  proto::Checkpoint before;
  ASSERT_TRUE(original->OnPolicyIteration(1, &before).ok());
  ASSERT_TRUE(original->Status().training_in_flight);
  EXPECT_EQ(before.model_server_state().pending_iteration(), 0);
  ASSERT_TRUE(original->CompleteState(&before).ok());
  auto resumed = MakeServer(hopper_, SlowBackgroundOptions(99));
  ASSERT_TRUE(resumed->Restore(before).ok());
  original->WaitForTraining();
  resumed->WaitForTraining();
  EXPECT_EQ(resumed->Status().model_version, 1);
  EXPECT_EQ(ServedTensor(*original, "params"),
            ServedTensor(*resumed, "params"));
}

// The state before a training leaves the replay buffer out until
// CompleteState, which completes it only while the buffer is as it was at
// that iteration.
TEST_F(ModelServerTest, StateBeforeATrainingTakesOnlyAnUnchangedBuffer) {
  auto server = MakeServer(hopper_, SmallOptions(12));
  AddAll(*server, data_);
  proto::Checkpoint before;
  ASSERT_TRUE(server->OnPolicyIteration(0, &before).ok());
  for (const proto::Tensor& t : before.tensors()) {
    EXPECT_FALSE(absl::StartsWith(t.name(), "model_server/buffer/"))
        << t.name();
  }
  auto fresh = MakeServer(hopper_, SmallOptions(99));
  EXPECT_FALSE(fresh->Restore(before).ok());  // Not a whole state yet.

  proto::Checkpoint whole = before;
  ASSERT_TRUE(server->CompleteState(&whole).ok());
  proto::Checkpoint plain;
  server->ToCheckpoint(&plain);
  EXPECT_EQ(Tensor(whole, "model_server/buffer/states"),
            Tensor(plain, "model_server/buffer/states"));

  ASSERT_TRUE(server->AddTransitions(data_[0]).ok());
  proto::Checkpoint stale = before;
  EXPECT_TRUE(absl::IsFailedPrecondition(server->CompleteState(&stale)));
  EXPECT_TRUE(
      google::protobuf::util::MessageDifferencer::Equals(stale, before));
}

TEST_F(ModelServerTest, MismatchedCheckpointIsRejectedAndChangesNothing) {
  auto reacher = Load("reacher");
  auto other_task = MakeServer(reacher, SmallOptions());
  proto::Checkpoint reacher_state;
  other_task->ToCheckpoint(&reacher_state);

  auto server = MakeServer(hopper_, SmallOptions());
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const std::vector<double> params = ServedTensor(*server, "params");
  const int buffer_size = server->Status().buffer_size;
  EXPECT_EQ(server->FromCheckpoint(reacher_state).code(),
            absl::StatusCode::kInvalidArgument);

  proto::Checkpoint own;
  server->ToCheckpoint(&own);
  ModelServerOptions wider = SmallOptions();
  wider.model.hidden = {64, 32};
  auto wider_server = MakeServer(hopper_, wider);
  EXPECT_EQ(wider_server->FromCheckpoint(own).code(),
            absl::StatusCode::kInvalidArgument);

  proto::Checkpoint corrupt = own;
  corrupt.mutable_tensors()->RemoveLast();
  EXPECT_FALSE(server->FromCheckpoint(corrupt).ok());
  proto::Checkpoint truncated_rng = own;
  truncated_rng.mutable_model_server_state()->mutable_rng()->clear_words();
  EXPECT_FALSE(server->FromCheckpoint(truncated_rng).ok());
  proto::Checkpoint wrong_kind = own;
  wrong_kind.set_kind("learner");
  EXPECT_FALSE(server->FromCheckpoint(wrong_kind).ok());

  EXPECT_EQ(ServedTensor(*server, "params"), params);
  EXPECT_EQ(server->Status().buffer_size, buffer_size);
  EXPECT_EQ(server->Status().model_version, 1);
}

ModelServerOptions EnsembleOptions(uint64_t seed = 1) {
  ModelServerOptions o = SmallOptions(seed);
  o.model.gaussian = true;
  o.ensemble = {.members = 3, .elites = 2};
  return o;
}

TEST_F(ModelServerTest, EnsembleOptionsOutOfRangeAreRejectedByName) {
  ModelServerOptions o = EnsembleOptions();
  o.ensemble.elites = 4;
  const absl::Status s = ModelServer::Create(hopper_, o).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("ensemble members/elites"));
}

// An ensemble server trains every member and serves rollouts that are the
// same for the same seed and differ from the single model's.
TEST_F(ModelServerTest, EnsembleTrainsItsMembersAndImaginesDeterministically) {
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  std::vector<std::vector<TrajectoryChunk>> imagined;
  for (const ModelServerOptions& o :
       {EnsembleOptions(3), EnsembleOptions(3), SmallOptions(3)}) {
    auto server = MakeServer(hopper_, o);
    AddAll(*server, data_);
    ASSERT_TRUE(server->OnPolicyIteration(0).ok());
    EXPECT_EQ(server->Status().model_version, 1);
    EXPECT_GT(server->Status().val_loss, 0.0);
    auto chunks = server->Imagine(Request(p, 600, 30, 13));
    ASSERT_TRUE(chunks.ok()) << chunks.status();
    imagined.push_back(*std::move(chunks));
  }
  ExpectSameChunks(imagined[0], imagined[1]);
  ASSERT_FALSE(imagined[2].empty());
  EXPECT_NE(imagined[0][0].states, imagined[2][0].states);

  auto server = MakeServer(hopper_, EnsembleOptions(3));
  AddAll(*server, data_);
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  proto::Checkpoint c;
  server->ToCheckpoint(&c);
  const auto& ensembles = c.dynamics_ensembles();
  ASSERT_EQ(ensembles.count("model_server/train_model/"), 1u);
  EXPECT_EQ(ensembles.at("model_server/train_model/").members(), 3);
  EXPECT_EQ(ensembles.at("model_server/train_model/").elites_size(), 2);
  for (int m = 0; m < 3; ++m) {
    EXPECT_TRUE(
        HasTensor(c, absl::StrCat("model_server/train_model/m", m, "/params")));
  }
}

TEST_F(ModelServerTest, EnsembleCheckpointRoundTripContinuesIdentically) {
  auto original = MakeServer(hopper_, EnsembleOptions(12));
  AddAll(*original, data_);
  for (int i = 0; i <= 5; ++i) ASSERT_TRUE(original->OnPolicyIteration(i).ok());
  proto::Checkpoint saved;
  original->ToCheckpoint(&saved);
  auto decoded = DecodeCheckpoint(EncodeCheckpoint(saved), "test");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  auto resumed = MakeServer(hopper_, EnsembleOptions(99));
  ASSERT_TRUE(resumed->FromCheckpoint(*decoded).ok());
  const TestPolicy p = MakePolicy(hopper_->spec(), data_);
  std::vector<std::vector<TrajectoryChunk>> imagined;
  for (ModelServer* s : {original.get(), resumed.get()}) {
    for (int i = 6; i <= 10; ++i) ASSERT_TRUE(s->OnPolicyIteration(i).ok());
    auto chunks = s->Imagine(Request(p, 600, 30, 13));
    ASSERT_TRUE(chunks.ok()) << chunks.status();
    imagined.push_back(*std::move(chunks));
  }
  ExpectSameChunks(imagined[0], imagined[1]);
  EXPECT_EQ(original->Status().val_loss, resumed->Status().val_loss);
}

// A checkpoint of one ensemble size does not restore into another, and
// says which sizes; the server keeps its state.
// TrainFresh: the checkpoint's buffer, and a model of this server's own
// options trained on it now; a checkpoint with an empty buffer is refused
// and changes nothing.
TEST_F(ModelServerTest, TrainFreshTrainsItsOwnModelOnTheCheckpointsBuffer) {
  auto single = MakeServer(hopper_, SmallOptions(5));
  AddAll(*single, data_);
  for (int i = 0; i <= 5; ++i) ASSERT_TRUE(single->OnPolicyIteration(i).ok());
  proto::Checkpoint c;
  single->ToCheckpoint(&c);
  auto ensemble = MakeServer(hopper_, EnsembleOptions(5));
  ASSERT_TRUE(ensemble->TrainFresh(c).ok());
  const ModelServerStatus s = ensemble->Status();
  EXPECT_TRUE(s.has_model);
  EXPECT_EQ(s.model_version, 1);
  EXPECT_EQ(s.buffer_size, single->Status().buffer_size);
  EXPECT_EQ(s.last_iteration, 5);
  proto::Checkpoint trained;
  ensemble->ToCheckpoint(&trained);
  EXPECT_EQ(
      trained.dynamics_ensembles().at("model_server/train_model/").members(),
      3);

  auto empty = MakeServer(hopper_, SmallOptions(5));
  proto::Checkpoint nothing;
  empty->ToCheckpoint(&nothing);
  EXPECT_EQ(ensemble->TrainFresh(nothing).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(ensemble->Status().buffer_size, s.buffer_size);
  EXPECT_EQ(ensemble->Status().model_version, 1);
}

TEST_F(ModelServerTest, EnsembleCheckpointOfAnotherSizeIsRejected) {
  auto ensemble = MakeServer(hopper_, EnsembleOptions());
  AddAll(*ensemble, data_);
  ASSERT_TRUE(ensemble->OnPolicyIteration(0).ok());
  proto::Checkpoint c;
  ensemble->ToCheckpoint(&c);
  ModelServerOptions single = SmallOptions();
  single.model.gaussian = true;
  auto server = MakeServer(hopper_, single);
  const absl::Status s = server->FromCheckpoint(c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(),
              ::testing::HasSubstr("has 3 ensemble members, expected 1"));
  EXPECT_FALSE(server->Status().has_model);

  proto::Checkpoint bad_elites = c;
  (*bad_elites.mutable_dynamics_ensembles())["model_server/train_model/"]
      .set_elites(0, 0);
  (*bad_elites.mutable_dynamics_ensembles())["model_server/train_model/"]
      .set_elites(1, 7);
  auto other = MakeServer(hopper_, EnsembleOptions());
  EXPECT_THAT(other->FromCheckpoint(bad_elites).message(),
              ::testing::HasSubstr("has elites 0,7"));
  EXPECT_FALSE(other->Status().has_model);
}

}  // namespace
}  // namespace shrinkrl
