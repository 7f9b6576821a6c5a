// `shrinkrl render` with the real built binary, headless: the frames of a
// Hopper episode change and show the body, MP4 and GIF files hold the
// frames and size asked for (by ffprobe), a trained run's policy renders,
// `train --video-every` records without changing the run, and bad input is
// exit 2 naming what was wrong.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::RunResult;
using testing::RunShrinkrl;

constexpr int kWidth = 160;
constexpr int kHeight = 120;

// The stdout of a shell command.
std::string Capture(const std::string& command) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  char buffer[65536];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0)
    out.append(buffer, n);
  pclose(pipe);
  return out;
}

// A PNG frame as RGB bytes (decoded by ffmpeg).
std::string Pixels(const std::string& png) {
  return Capture(absl::StrCat("ffmpeg -v error -i ", png,
                              " -f rawvideo -pix_fmt rgb24 -"));
}

// ffprobe's frame count, width and height of a video file.
std::vector<int> Probe(const std::string& file) {
  const std::string out = Capture(absl::StrCat(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=nb_read_frames,width,height -of csv=p=0 ",
      file));
  std::vector<int> fields;
  for (absl::string_view f :
       absl::StrSplit(absl::StripAsciiWhitespace(out), ',')) {
    int v = 0;
    if (absl::SimpleAtoi(f, &v)) fields.push_back(v);
  }
  return fields;  // width, height, frames.
}

std::string RenderHopper(const std::string& out, const std::string& extra) {
  return absl::StrFormat(
      "render --env hopper --actions random --seed 1 --max-steps 20 "
      "--size %dx%d --fps 125 --out %s %s",
      kWidth, kHeight, out, extra);
}

TEST(RenderTest, HopperFramesChangeAndShowTheBody) {
  const std::string dir = testing::MakeTempDir("render_test");
  const RunResult r = RunShrinkrl(RenderHopper(dir + "/frames/", ""));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string first = Pixels(dir + "/frames/frame-00000.png");
  const std::string last = Pixels(dir + "/frames/frame-00020.png");
  ASSERT_EQ(first.size(), 3u * kWidth * kHeight);
  ASSERT_EQ(last.size(), first.size());
  // Frames are not all alike: the mean absolute change per channel.
  double change = 0.0;
  for (size_t i = 0; i < first.size(); ++i) {
    change += std::abs(static_cast<unsigned char>(first[i]) -
                       static_cast<unsigned char>(last[i]));
  }
  change /= first.size();
  EXPECT_GT(change, 1.0);
  // The body is in view: its brown (red well above blue) against the blue
  // sky and floor, in the middle third of the frame.
  int body = 0;
  int middle = 0;
  for (int y = kHeight / 3; y < 2 * kHeight / 3; ++y) {
    for (int x = kWidth / 3; x < 2 * kWidth / 3; ++x) {
      const unsigned char* p =
          reinterpret_cast<const unsigned char*>(last.data()) +
          3 * (y * kWidth + x);
      body += p[0] > p[2] + 40;
      ++middle;
    }
  }
  EXPECT_GT(body, middle / 50) << body << " of " << middle;
}

TEST(RenderTest, Mp4AndGifHoldTheFramesAndSizeAskedFor) {
  const std::string dir = testing::MakeTempDir("render_test");
  for (const char* name : {"/hopper.mp4", "/hopper.gif"}) {
    SCOPED_TRACE(name);
    const RunResult r = RunShrinkrl(RenderHopper(dir + name, ""));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // The first state and 20 steps, a frame each at 125 fps.
    EXPECT_EQ(Probe(dir + name), (std::vector<int>{kWidth, kHeight, 21}));
  }
}

TEST(RenderTest, RendersATrainedRunsPolicyOnATaskFile) {
  const std::string dir = testing::MakeTempDir("render_test");
  const std::string task = std::string(SHRINKRL_TEST_DATA_DIR) +
                           "/../../deploy/examples/point_reach/"
                           "point_reach.textproto";
  ASSERT_EQ(RunShrinkrl(absl::StrCat("train --in-process --task ", task,
                                     " --steps 2000 --batch-steps 1000 "
                                     "--eval-steps 0 --out ",
                                     dir, " --name reach"))
                .exit_code,
            0);
  const RunResult r = RunShrinkrl(
      absl::StrCat("render --run ", dir, "/reach --checkpoint 1 --episodes 2 ",
                   "--size 96x64 --fps 25 --out ", dir, "/reach.mp4"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Two 200-step episodes, a frame every 2 steps (dt 0.02 s at 25 fps),
  // each with its first state: 2 x 101.
  EXPECT_EQ(Probe(dir + "/reach.mp4"), (std::vector<int>{96, 64, 202}));
}

TEST(RenderTest, VideoEveryRecordsWithoutChangingWhatTheRunComputes) {
  const std::string dir = testing::MakeTempDir("render_test");
  const std::string task = std::string(SHRINKRL_TEST_DATA_DIR) +
                           "/../../deploy/examples/point_reach/"
                           "point_reach.textproto";
  const std::string flags =
      absl::StrCat("train --in-process --task ", task,
                   " --steps 4000 --batch-steps 1000 --eval-every-steps 1000 "
                   "--eval-steps 400 --seed 0 --out ",
                   dir);
  ASSERT_EQ(RunShrinkrl(flags + " --name plain").exit_code, 0);
  const RunResult r = RunShrinkrl(flags + " --name video --video-every 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* csv : {"/metrics.csv", "/eval.csv", "/inner.csv"}) {
    EXPECT_EQ(
        testing::WithoutWallClock(testing::ReadTextFile(dir + "/plain" + csv)),
        testing::WithoutWallClock(testing::ReadTextFile(dir + "/video" + csv)))
        << csv;
  }
  // Evaluations 2 and 4 (after iterations 1 and 3) of four; one 200-step
  // episode each, a frame every 2 steps (dt 0.02 s at 30 fps) and the first.
  EXPECT_FALSE(std::filesystem::exists(dir + "/plain/videos"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/video/videos/iter-000000.mp4"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/video/videos/iter-000002.mp4"));
  for (const char* file : {"/iter-000001.mp4", "/iter-000003.mp4"}) {
    EXPECT_EQ(Probe(dir + "/video/videos" + file),
              (std::vector<int>{480, 360, 101}))
        << file;
  }
}

TEST(RenderTest, ABadSizeIsExitTwo) {
  const std::string dir = testing::MakeTempDir("render_test");
  for (const char* size : {"480", "0x0", "481x360", "axb"}) {
    const RunResult r = RunShrinkrl(absl::StrCat(
        "render --env hopper --size ", size, " --out ", dir, "/a.mp4"));
    EXPECT_EQ(r.exit_code, 2) << size;
    EXPECT_THAT(r.err, HasSubstr("--size")) << size;
  }
}

TEST(RenderTest, AnUnknownCameraIsExitTwo) {
  const std::string dir = testing::MakeTempDir("render_test");
  const RunResult r = RunShrinkrl(
      absl::StrCat("render --env hopper --camera top --out ", dir, "/a.mp4"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--camera 'top': expected track or fixed"));
}

TEST(RenderTest, ARunWithoutACheckpointIsExitTwo) {
  const std::string dir = testing::MakeTempDir("render_test");
  const RunResult r =
      RunShrinkrl(absl::StrCat("render --run ", dir, " --out ", dir, "/a.mp4"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("without checkpoints"));
}

TEST(RenderTest, AnOutputOfAnotherKindIsExitTwo) {
  const std::string dir = testing::MakeTempDir("render_test");
  const RunResult r =
      RunShrinkrl(absl::StrCat("render --env hopper --out ", dir, "/a.avi"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("expected FILE.mp4, FILE.gif or a folder"));
}

}  // namespace
}  // namespace shrinkrl
