// Frames to a video file through Debian's ffmpeg, which runs as a child
// process reading raw RGB frames on a pipe: FILE.mp4 (H.264), FILE.gif
// (one palette for the clip), or DIR/ (PNG frames DIR/frame-00000.png, ...).
// Thread-compatible.
#ifndef SHRINKRL_DEPLOY_RENDER_VIDEO_WRITER_H_
#define SHRINKRL_DEPLOY_RENDER_VIDEO_WRITER_H_

#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace shrinkrl {

class VideoWriter {
 public:
  // INVALID_ARGUMENT for an output of another kind (the message names the
  // three); UNAVAILABLE when ffmpeg cannot be started.
  static absl::StatusOr<std::unique_ptr<VideoWriter>> Open(
      const std::string& out, int width, int height, double fps);
  // Kills ffmpeg if Close was not called.
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One frame, width * height * 3 bytes, rows top to bottom.
  absl::Status Write(const std::vector<uint8_t>& rgb);
  // Ends the stream and waits for ffmpeg: INTERNAL with its last message
  // when it failed.
  absl::Status Close();

 private:
  VideoWriter() = default;
  std::string out_;
  std::string log_;  // ffmpeg's stderr.
  size_t frame_bytes_ = 0;
  pid_t pid_ = -1;
  int pipe_ = -1;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_DEPLOY_RENDER_VIDEO_WRITER_H_
