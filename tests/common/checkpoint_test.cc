#include "common/checkpoint.h"

#include <Eigen/Dense>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "common/state_codec.h"
#include "gtest/gtest.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

// <dir>/<kind>-<iteration, 6 digits>.ckpt, as the run directory names them.
std::string CheckpointFile(const std::string& dir, const std::string& kind,
                           int iteration) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s-%06d.ckpt", kind.c_str(), iteration);
  return dir + "/" + name;
}

proto::Checkpoint Example() {
  proto::Checkpoint c;
  c.set_kind("test");
  c.set_iteration(7);
  Eigen::VectorXf w(3);
  w << 0.1f, -2.5e-7f, 3.4e38f;
  internal::PutTensor<float>("policy", {w.data(), 3}, &c);
  (*c.mutable_blobs())["rng"] = std::string("\x00\x01\xff", 3);
  return c;
}

TEST(CheckpointTest, RoundTripIsBitExact) {
  const std::string dir = testing::MakeTempDir("ckpt");
  const std::string path = dir + "/a.ckpt";
  const proto::Checkpoint c = Example();
  ASSERT_TRUE(WriteCheckpoint(path, c).ok());
  absl::StatusOr<proto::Checkpoint> back = ReadCheckpoint(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->SerializeAsString(), c.SerializeAsString());
  absl::StatusOr<std::span<const double>> w =
      internal::GetTensor(*back, "policy", 3);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(static_cast<float>((*w)[1]), -2.5e-7f);
}

// WriteCheckpoint streams the payload in pieces; the file holds exactly
// EncodeCheckpoint's bytes, for a payload of several pieces and for an
// empty one.
TEST(CheckpointTest, WrittenFileHoldsTheEncodedBytes) {
  const std::string dir = testing::MakeTempDir("ckpt");
  proto::Checkpoint large = Example();
  std::vector<float> values(700'000);  // 5.6 MB as doubles: six pieces.
  for (size_t i = 0; i < values.size(); ++i) values[i] = 0.25f * i;
  internal::PutTensor<float>("replay", {values.data(), values.size()}, &large);
  for (const proto::Checkpoint& c : {large, proto::Checkpoint()}) {
    const std::string path = dir + "/c.ckpt";
    ASSERT_TRUE(WriteCheckpoint(path, c).ok());
    absl::StatusOr<std::string> bytes = ReadFile(path);
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    EXPECT_EQ(*bytes, EncodeCheckpoint(c)) << c.ByteSizeLong() << " bytes";
    absl::StatusOr<proto::Checkpoint> back = ReadCheckpoint(path);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->SerializeAsString(), c.SerializeAsString());
  }
}

TEST(CheckpointTest, FlippedByteIsRejectedNamingTheFile) {
  const std::string path = testing::MakeTempDir("ckpt") + "/b.ckpt";
  std::string bytes = EncodeCheckpoint(Example());
  bytes[bytes.size() - 5] ^= 0x20;
  ASSERT_TRUE(WriteFileAtomically(path, bytes).ok());
  const absl::Status status = ReadCheckpoint(path).status();
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find(path), std::string::npos) << status;
}

TEST(CheckpointTest, EveryTruncationIsRejected) {
  const std::string bytes = EncodeCheckpoint(Example());
  for (size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(DecodeCheckpoint(bytes.substr(0, n), "x").ok()) << n;
  }
}

TEST(CheckpointTest, ForeignFileIsRejected) {
  EXPECT_EQ(DecodeCheckpoint("hello, world", "x").status().code(),
            absl::StatusCode::kDataLoss);
}

TEST(CheckpointTest, UnknownFormatVersionIsRejected) {
  proto::CheckpointFile file;
  file.ParseFromString(EncodeCheckpoint(Example()));
  file.set_format_version(kCheckpointFormatVersion + 1);
  EXPECT_EQ(DecodeCheckpoint(file.SerializeAsString(), "x").status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(CheckpointTest, MissingFileIsNotFound) {
  EXPECT_EQ(ReadCheckpoint("/nonexistent/dir/c.ckpt").status().code(),
            absl::StatusCode::kNotFound);
}

TEST(CheckpointTest, TensorOfWrongSizeIsAnError) {
  EXPECT_EQ(internal::GetTensor(Example(), "policy", 4).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(internal::GetTensor(Example(), "value", 3).status().code(),
            absl::StatusCode::kNotFound);
}

// Issue 10, item 6: a write killed mid-way leaves ".<name>.tmp.XXXXXX";
// the next start of the same kind removes its own and nothing else (the
// model server may be writing its snapshots in the same folder).
TEST(CheckpointTest, UnfinishedWritesOfOneKindAreRemoved) {
  const std::string dir = testing::MakeTempDir("ckpt");
  for (const char* name :
       {".ckpt-000003.ckpt.tmp.AbC123", ".model-000003.ckpt.tmp.XyZ789",
        "ckpt-000002.ckpt", "notes.txt"}) {
    std::ofstream(dir + "/" + name) << "x";
  }
  EXPECT_EQ(RemoveUnfinishedWrites(dir, "ckpt"),
            std::vector<std::string>{".ckpt-000003.ckpt.tmp.AbC123"});
  EXPECT_FALSE(std::filesystem::exists(dir + "/.ckpt-000003.ckpt.tmp.AbC123"));
  for (const char* kept :
       {".model-000003.ckpt.tmp.XyZ789", "ckpt-000002.ckpt", "notes.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + kept)) << kept;
  }
  EXPECT_TRUE(RemoveUnfinishedWrites(dir, "ckpt").empty());
}

TEST(CheckpointTest, PruningKeepsTheNewestAndEveryNthIterationOfItsKind) {
  const std::string dir = testing::MakeTempDir("ckpt");
  for (int i = 0; i <= 10; ++i) {
    std::ofstream(CheckpointFile(dir, "ckpt", i)) << "x";
  }
  std::ofstream(CheckpointFile(dir, "model", 1)) << "x";
  PruneCheckpoints(dir, "ckpt", 3, /*keep_every=*/4);
  EXPECT_EQ(CheckpointFiles(dir, "ckpt"),
            (std::vector<std::string>{
                CheckpointFile(dir, "ckpt", 10), CheckpointFile(dir, "ckpt", 9),
                CheckpointFile(dir, "ckpt", 8), CheckpointFile(dir, "ckpt", 4),
                CheckpointFile(dir, "ckpt", 0)}));
  EXPECT_EQ(CheckpointFiles(dir, "model").size(), 1u) << "another kind";
  PruneCheckpoints(dir, "ckpt", 3);
  EXPECT_EQ(CheckpointFiles(dir, "ckpt").size(), 3u);
}

}  // namespace
}  // namespace shrinkrl
