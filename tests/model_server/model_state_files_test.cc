#include "model_server/model_state_files.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "common/checkpoint.h"
#include "google/protobuf/util/message_differencer.h"
#include "model_server/model_server.h"
#include "tests/model_server/test_data.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

constexpr char kBuffer[] = "model_server/buffer/";

class ModelStateFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto task = LoadedTask::Load("hopper");
    ASSERT_TRUE(task.ok());
    task_ = *task;
    dir_ = testing::MakeTempDir("model_state_files");
    server_ = NewServer();
  }

  std::unique_ptr<ModelServer> NewServer() const {
    ModelServerOptions o;
    o.buffer_capacity = 3000;
    o.sync_model = true;
    auto server = ModelServer::Create(task_, o);
    SHRINKRL_CHECK(server.ok(), "cannot create the model server");
    return *std::move(server);
  }

  // About `steps` more random-action transitions into `server`.
  void Add(ModelServer& server, int steps) {
    for (const TrajectoryChunk& c :
         testing::RandomActionChunks(task_, steps, ++seed_)) {
      ASSERT_TRUE(server.AddTransitions(c).ok());
    }
  }

  // A snapshot of `server` the way the model server takes one.
  void Snapshot(ModelStateFiles& files, ModelServer& server,
                int64_t iteration) {
    proto::Checkpoint c;
    server.ToCheckpoint(&c, files.BufferFrom());
    ASSERT_TRUE(files.Write(iteration, std::move(c)).ok());
  }

  // The whole state, buffer inline.
  static proto::Checkpoint Whole(ModelServer& server) {
    proto::Checkpoint c;
    server.ToCheckpoint(&c);
    return c;
  }

  // The state of a fresh server restored from `path`.
  proto::Checkpoint Restored(const std::string& path) const {
    absl::StatusOr<proto::Checkpoint> read = ModelStateFiles::Read(path);
    SHRINKRL_CHECK(read.ok(), "cannot read the checkpoint");
    std::unique_ptr<ModelServer> server = NewServer();
    SHRINKRL_CHECK(server->FromCheckpoint(*read).ok(), "cannot restore");
    return Whole(*server);
  }

  std::vector<ModelStateFiles::Segment> Named(int64_t iteration) const {
    absl::StatusOr<proto::Checkpoint> c =
        ReadCheckpoint(ModelStateFiles(dir_, 0).PathOf(iteration));
    SHRINKRL_CHECK(c.ok(), "cannot read the checkpoint");
    std::vector<ModelStateFiles::Segment> list;
    for (const proto::BufferSegment& s :
         c->replay_buffers().at(kBuffer).segments()) {
      list.push_back({s.name(), s.first(), s.count()});
    }
    return list;
  }

  std::set<std::string> SegmentFiles() const {
    std::set<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (absl::StrContains(name, "buffer-")) names.insert(name);
    }
    return names;
  }

  static bool Equal(const proto::Checkpoint& a, const proto::Checkpoint& b) {
    return google::protobuf::util::MessageDifferencer::Equals(a, b);
  }

  std::shared_ptr<const LoadedTask> task_;
  std::string dir_;
  std::unique_ptr<ModelServer> server_;
  uint64_t seed_ = 0;
};

TEST_F(ModelStateFilesTest,
       ASnapshotWritesOnlyTheTransitionsAddedSinceTheLast) {
  ModelStateFiles files(dir_, 0);
  Add(*server_, 1000);
  Snapshot(files, *server_, 0);
  const int64_t after_first = server_->Status().transitions_added;
  Add(*server_, 500);
  Snapshot(files, *server_, 1);
  const std::vector<ModelStateFiles::Segment> named = Named(1);
  ASSERT_EQ(named.size(), 2u);
  EXPECT_EQ(named[0].name, Named(0)[0].name) << "the first one is reused";
  EXPECT_EQ(named[1].first, after_first);
  EXPECT_EQ(named[1].first + named[1].count,
            server_->Status().transitions_added);
  EXPECT_EQ(SegmentFiles(),
            (std::set<std::string>{named[0].name, named[1].name}));
}

TEST_F(ModelStateFilesTest, ASnapshotWithNothingNewNamesTheSameSegments) {
  ModelStateFiles files(dir_, 0);
  Add(*server_, 500);
  Snapshot(files, *server_, 0);
  Snapshot(files, *server_, 1);
  ASSERT_EQ(Named(1).size(), 1u);
  EXPECT_EQ(Named(1)[0].name, Named(0)[0].name);
  EXPECT_TRUE(Equal(Restored(files.PathOf(1)), Whole(*server_)));
}

TEST_F(ModelStateFilesTest, ReadGivesBackTheWholeStateAfterEvictions) {
  ModelStateFiles files(dir_, 0);
  for (int i = 0; i < 6; ++i) {
    Add(*server_, 900);  // Six times 900 into a buffer of 3000.
    Snapshot(files, *server_, i);
    EXPECT_TRUE(Equal(Restored(files.PathOf(i)), Whole(*server_)))
        << "iteration " << i;
  }
  EXPECT_LT(Named(5).front().first, server_->Status().transitions_added - 3000)
      << "the oldest segment named is partly evicted";
}

TEST_F(ModelStateFilesTest, OnlySegmentsAKeptCheckpointNamesAreKept) {
  ModelStateFiles files(dir_, 0);
  for (int i = 0; i < 8; ++i) {
    Add(*server_, 700);
    Snapshot(files, *server_, i);
  }
  Add(*server_, 700);
  Snapshot(files, *server_, 8);
  std::set<std::string> named;
  for (int i : {6, 7, 8}) {
    for (const ModelStateFiles::Segment& s : Named(i)) named.insert(s.name);
  }
  EXPECT_EQ(SegmentFiles(), named);
  EXPECT_EQ(CheckpointFiles(dir_, "model").size(), 3u);
}

TEST_F(ModelStateFilesTest, KeptEveryNthCheckpointsKeepTheirSegments) {
  ModelStateFiles files(dir_, /*keep_every=*/2);
  for (int i = 0; i < 8; ++i) {
    Add(*server_, 700);
    Snapshot(files, *server_, i);
  }
  const proto::Checkpoint at_7 = Whole(*server_);
  EXPECT_EQ(CheckpointFiles(dir_, "model").size(), 6u);  // 0 2 4 5 6 7
  EXPECT_TRUE(Equal(Restored(files.PathOf(7)), at_7));
  EXPECT_NO_FATAL_FAILURE(Restored(files.PathOf(0)));
}

TEST_F(ModelStateFilesTest, AResumedRunLeavesTheOlderCheckpointsReadable) {
  ModelStateFiles first(dir_, 0);
  std::vector<proto::Checkpoint> states;
  for (int i = 0; i < 3; ++i) {
    Add(*server_, 800);
    Snapshot(first, *server_, i);
    states.push_back(Whole(*server_));
  }
  // A new process resumes from iteration 1 and goes another way.
  ModelStateFiles second(dir_, 0);
  std::unique_ptr<ModelServer> resumed = NewServer();
  absl::StatusOr<proto::Checkpoint> read =
      ModelStateFiles::Read(second.PathOf(1));
  ASSERT_TRUE(read.ok());
  ASSERT_TRUE(resumed->FromCheckpoint(*read).ok());
  second.Restored(*read);
  seed_ = 100;
  Add(*resumed, 800);
  Snapshot(second, *resumed, 2);
  EXPECT_TRUE(Equal(Restored(second.PathOf(2)), Whole(*resumed)));
  EXPECT_FALSE(Equal(Whole(*resumed), states[2]));
  EXPECT_TRUE(Equal(Restored(second.PathOf(1)), states[1]));
  EXPECT_TRUE(Equal(Restored(second.PathOf(0)), states[0]));
  // The old iteration 2's own segment is named by no file now: removed (the
  // new process read the older files for what they name).
  std::set<std::string> named;
  for (int i : {0, 1, 2}) {
    for (const ModelStateFiles::Segment& s : Named(i)) named.insert(s.name);
  }
  EXPECT_EQ(SegmentFiles(), named);
  EXPECT_EQ(named.size(), 3u);
}

TEST_F(ModelStateFilesTest, ManySmallSegmentsAreMergedIntoOne) {
  ModelStateFiles files(dir_, 0);
  size_t most = 0;
  bool merged = false;
  for (int i = 0; i < 24; ++i) {
    Add(*server_, 100);
    Snapshot(files, *server_, i);
    const size_t n = Named(i).size();
    merged |= i > 0 && n == 1;
    most = std::max(most, n);
  }
  EXPECT_TRUE(merged);
  EXPECT_LE(most, 16u);
  EXPECT_TRUE(Equal(Restored(files.PathOf(23)), Whole(*server_)));
}

TEST_F(ModelStateFilesTest, AMissingSegmentIsAnErrorNamingIt) {
  ModelStateFiles files(dir_, 0);
  Add(*server_, 500);
  Snapshot(files, *server_, 0);
  const std::string name = Named(0)[0].name;
  std::filesystem::remove(dir_ + "/" + name);
  const absl::Status s = ModelStateFiles::Read(files.PathOf(0)).status();
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), ::testing::HasSubstr(name));
  EXPECT_THAT(s.message(), ::testing::HasSubstr("model-000000.ckpt"));
}

TEST_F(ModelStateFilesTest, ASegmentEntryOutsideTheFolderIsRefused) {
  ModelStateFiles files(dir_, 0);
  Add(*server_, 500);
  Snapshot(files, *server_, 0);
  absl::StatusOr<proto::Checkpoint> c = ReadCheckpoint(files.PathOf(0));
  ASSERT_TRUE(c.ok());
  proto::BufferSegment& entry =
      *(*c->mutable_replay_buffers())[kBuffer].mutable_segments(0);
  entry.set_name("../model-000000.ckpt");
  ASSERT_TRUE(WriteCheckpoint(files.PathOf(0), *c).ok());
  const absl::Status s = ModelStateFiles::Read(files.PathOf(0)).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("malformed buffer segment"));
}

TEST_F(ModelStateFilesTest, APartialBufferCannotBeRestoredWithoutItsSegments) {
  ModelStateFiles files(dir_, 0);
  Add(*server_, 500);
  Snapshot(files, *server_, 0);
  Add(*server_, 500);
  proto::Checkpoint partial;
  server_->ToCheckpoint(&partial, files.BufferFrom());
  const absl::Status s = NewServer()->FromCheckpoint(partial);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("segment files"));
}

}  // namespace
}  // namespace shrinkrl
