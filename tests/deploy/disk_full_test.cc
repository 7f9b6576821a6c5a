// A full disk, for real (issue 10): runs whose run directory is a small
// tmpfs this test mounts (root only; skipped otherwise) stop with an error
// naming the path and "No space left", exit non-zero, and leave the
// checkpoints written before intact, loadable and resumable, with no
// half-written file that --resume would trust.
#include <sys/mount.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::RunShrinkrl;

// A tmpfs of `size` at <dir>/small for the test's lifetime.
class SmallDisk {
 public:
  SmallDisk(const std::string& dir, const std::string& size)
      : path_(dir + "/small") {
    std::filesystem::create_directories(path_);
    mounted_ = geteuid() == 0 && mount("tmpfs", path_.c_str(), "tmpfs", 0,
                                       ("size=" + size).c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) umount(path_.c_str());
  }
  bool mounted() const { return mounted_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool mounted_ = false;
};

// The files of a checkpoints folder that are not finished checkpoints.
std::vector<std::string> Unfinished(const std::string& checkpoints) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(checkpoints)) {
    const std::string name = e.path().filename().string();
    if (!name.ends_with(".ckpt") || name.starts_with(".")) {
      names.push_back(name);
    }
  }
  return names;
}

// In one process: 285 KB checkpoints fill 1 MiB at the fourth.
TEST(DiskFullTest, InProcessRunStopsNamingThePathAndKeepsItsCheckpoints) {
  const std::string dir = testing::MakeTempDir("disk_full");
  SmallDisk disk(dir, "1m");
  if (!disk.mounted()) GTEST_SKIP() << "mounting a tmpfs needs root";
  const std::string flags =
      "train --in-process --env hopper --algo ppo --steps 20000 "
      "--batch-steps 1000 --eval-steps 0 --name p";
  const testing::RunResult full = RunShrinkrl(flags + " --out small", "", dir);
  EXPECT_EQ(full.exit_code, 1) << full.err;
  EXPECT_THAT(full.err, HasSubstr("small/p/checkpoints/"));
  EXPECT_THAT(full.err, HasSubstr("No space left on device"));
  const std::string checkpoints = disk.path() + "/p/checkpoints";
  EXPECT_THAT(Unfinished(checkpoints), ::testing::IsEmpty());
  const testing::RunResult eval =
      RunShrinkrl("eval small/p --episodes 1", "", dir);
  EXPECT_EQ(eval.exit_code, 0) << eval.err;
  // Moved to a disk with room, the run continues from its newest
  // checkpoint to the end.
  std::filesystem::create_directories(dir + "/roomy");
  std::filesystem::copy(disk.path() + "/p", dir + "/roomy/p",
                        std::filesystem::copy_options::recursive);
  const testing::RunResult resumed =
      RunShrinkrl(flags + " --out roomy --resume", "", dir);
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(testing::ReadCsv(dir + "/roomy/p/metrics.csv").size(), 20u);
}

// The model server's --state-dir on a full disk (PPO-MBS snapshots hold
// the replay buffer, so they fill 2 MiB within a few iterations): the run
// ends naming the model server's path, and every snapshot left is whole.
TEST(DiskFullTest, ModelServerSnapshotOnAFullDiskEndsTheRunClearly) {
  const std::string dir = testing::MakeTempDir("disk_full_ms");
  SmallDisk disk(dir, "2m");
  if (!disk.mounted()) GTEST_SKIP() << "mounting a tmpfs needs root";
  const testing::RunResult full = RunShrinkrl(
      "train --env hopper --algo ppo-mbs --steps 50000 --batch-steps 1000 "
      "--actors 1 --eval-steps 0 --sync-model --out small --name m",
      "", dir);
  EXPECT_EQ(full.exit_code, 1) << full.err;
  EXPECT_THAT(full.err, HasSubstr("see small/m/logs/learner.log"));
  const std::string learner_log =
      testing::ReadTextFile(disk.path() + "/m/logs/learner.log");
  EXPECT_THAT(learner_log, HasSubstr("Snapshot: cannot write "
                                     "'small/m/checkpoints/.model-"));
  EXPECT_THAT(learner_log, HasSubstr("No space left on device"));
  EXPECT_THAT(Unfinished(disk.path() + "/m/checkpoints"), ::testing::IsEmpty());
}

}  // namespace
}  // namespace shrinkrl
