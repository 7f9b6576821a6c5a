// Model server files of commit e699389, whose state is untyped blobs
// (tests/data/model-server-e699389, written by that commit; its README says
// how): they restore to the state that server had, and a malformed blob is
// an error that changes nothing.
#include "model_server/legacy_checkpoint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>

#include "common/checkpoint.h"
#include "google/protobuf/util/message_differencer.h"
#include "model_server/model_server.h"
#include "model_server/model_state_files.h"
#include "tests/model_server/test_data.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using google::protobuf::util::MessageDifferencer;

class LegacyCheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    task_ = *LoadedTask::Load("inverted_pendulum");
    // A copy: a Write beside the files prunes what it does not name.
    dir_ = testing::MakeTempDir("legacy");
    std::filesystem::copy(testing::TestDataDir() + "/model-server-e699389",
                          dir_);
  }

  // The options that commit wrote the files with.
  std::unique_ptr<ModelServer> NewServer() const {
    ModelServerOptions o;
    o.buffer_capacity = 3000;
    o.train_subset = 1000;
    o.epochs = 2;
    o.batch_size = 64;
    o.model.hidden = {16, 16};
    o.sync_model = true;
    o.seed = 99;  // Restored from the files.
    o.train_every = 1;
    o.reset_every = 2;
    return *ModelServer::Create(task_, o);
  }

  // Iteration 2 as that commit ran it after writing snapshot 1, in the
  // form of next.txt.
  std::map<std::string, double> Next(ModelServer& server) const {
    for (const TrajectoryChunk& c : testing::RandomActionChunks(task_, 80, 3)) {
      EXPECT_TRUE(server.AddTransitions(c).ok());
    }
    EXPECT_TRUE(server.OnPolicyIteration(2).ok());
    const ModelServerStatus s = server.Status();
    proto::Checkpoint c;
    server.ToCheckpoint(&c);
    double sum = 0;
    for (const proto::Tensor& t : c.tensors()) {
      if (t.name() != "model_server/train_model/params") continue;
      for (double v : t.values()) sum += v;
    }
    return {{"model_version", s.model_version},
            {"buffer_size", s.buffer_size},
            {"transitions_added", s.transitions_added},
            {"train_loss", s.train_loss},
            {"val_loss", s.val_loss},
            {"params_sum", sum}};
  }

  std::map<std::string, double> Recorded() const {
    std::ifstream in(dir_ + "/next.txt");
    std::map<std::string, double> fields;
    std::string key;
    double value = 0;
    while (in >> key >> value) fields[key] = value;
    return fields;
  }

  std::shared_ptr<const LoadedTask> task_;
  std::string dir_;
};

TEST_F(LegacyCheckpointTest, ASnapshotOfThatCommitRestoresToTheStateItHad) {
  absl::StatusOr<proto::Checkpoint> c =
      ModelStateFiles::Read(dir_ + "/model-000001.ckpt");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_TRUE(c->blobs().empty());
  std::unique_ptr<ModelServer> server = NewServer();
  ASSERT_TRUE(server->Restore(*c).ok());
  EXPECT_EQ(server->Status().last_iteration, 1);
  const std::map<std::string, double> recorded = Recorded();
  ASSERT_EQ(recorded.size(), 6u);
  // Exact in a gcc Release build like that commit's; the sanitizer tree's
  // clang -O1 rounds the float training differently in the last bits. A
  // state not restored (an RNG, the buffer, Adam) is off by far more.
  for (const auto& [name, value] : Next(*server)) {
    EXPECT_NEAR(value, recorded.at(name), 1e-6 * std::abs(recorded.at(name)))
        << name;
  }
}

TEST_F(LegacyCheckpointTest, ASnapshotAfterOneOfThatCommitKeepsItsSegments) {
  ModelStateFiles files(dir_, 0);
  absl::StatusOr<proto::Checkpoint> c = ModelStateFiles::Read(files.PathOf(1));
  ASSERT_TRUE(c.ok()) << c.status();
  std::unique_ptr<ModelServer> server = NewServer();
  ASSERT_TRUE(server->Restore(*c).ok());
  files.Restored(*c);
  EXPECT_EQ(files.BufferFrom(), 163);  // Its two segments hold 0..162.
  proto::Checkpoint next;
  server->ToCheckpoint(&next, files.BufferFrom());
  ASSERT_TRUE(files.Write(2, std::move(next)).ok());
  // The old snapshots still read: their segments were kept.
  EXPECT_TRUE(ModelStateFiles::Read(files.PathOf(0)).ok());
  EXPECT_TRUE(ModelStateFiles::Read(files.PathOf(1)).ok());
  absl::StatusOr<proto::Checkpoint> again =
      ModelStateFiles::Read(files.PathOf(2));
  ASSERT_TRUE(again.ok()) << again.status();
  std::unique_ptr<ModelServer> restored = NewServer();
  ASSERT_TRUE(restored->Restore(*again).ok());
  EXPECT_EQ(restored->Status().buffer_size, 163);
}

TEST_F(LegacyCheckpointTest, AMalformedBlobIsNamedAndChangesNothing) {
  absl::StatusOr<proto::Checkpoint> raw =
      ReadCheckpoint(dir_ + "/model-000001.ckpt");
  ASSERT_TRUE(raw.ok()) << raw.status();
  ASSERT_TRUE(raw->blobs().contains("model_server/counters"));
  (*raw->mutable_blobs())["model_server/counters"] = "short";
  const proto::Checkpoint before = *raw;
  const absl::Status s = UpgradeLegacyModelServerCheckpoint(&*raw);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("model_server/counters"));
  EXPECT_TRUE(MessageDifferencer::Equals(*raw, before));
}

TEST_F(LegacyCheckpointTest, ATypedCheckpointIsLeftAsItIs) {
  std::unique_ptr<ModelServer> server = NewServer();
  proto::Checkpoint typed;
  server->ToCheckpoint(&typed);
  const proto::Checkpoint before = typed;
  ASSERT_TRUE(UpgradeLegacyModelServerCheckpoint(&typed).ok());
  EXPECT_TRUE(MessageDifferencer::Equals(typed, before));
}

TEST_F(LegacyCheckpointTest, UntypedStateIsRefusedUnread) {
  absl::StatusOr<proto::Checkpoint> raw =
      ReadCheckpoint(dir_ + "/model-000001.ckpt");
  ASSERT_TRUE(raw.ok()) << raw.status();
  const absl::Status s = NewServer()->FromCheckpoint(*raw);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("e699389"));
}

}  // namespace
}  // namespace shrinkrl
