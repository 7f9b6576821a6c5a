// Headless frames of a MuJoCo model: an EGL context on Mesa's surfaceless
// platform (its software rasterizer: no display, no GPU) and MuJoCo's own
// renderer (mjr_*) drawing into its offscreen buffer. The OpenGL context is
// current on the creating thread: use an instance from that thread only.
#ifndef SHRINKRL_DEPLOY_RENDER_FRAME_RENDERER_H_
#define SHRINKRL_DEPLOY_RENDER_FRAME_RENDERER_H_

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace shrinkrl {

struct RenderOptions {
  int width = 480;
  int height = 360;
  // "track": follows the model's first body from the side (locomotion);
  // "fixed": looks at the whole model from a fixed point. A camera the MJCF
  // defines named "track" is used for "track" when present.
  std::string camera = "track";
};

class FrameRenderer {
 public:
  // INVALID_ARGUMENT for a bad size or camera; UNAVAILABLE when no EGL
  // display or OpenGL context can be had (the message says which packages
  // provide them).
  static absl::StatusOr<std::unique_ptr<FrameRenderer>> Create(
      const mjModel* model, const RenderOptions& options);
  ~FrameRenderer();
  FrameRenderer(const FrameRenderer&) = delete;
  FrameRenderer& operator=(const FrameRenderer&) = delete;

  // The frame of `data`, RGB, rows top to bottom (width * height * 3
  // bytes), with `overlay` (e.g. "step 12  return 3.4") in its top-left
  // corner when not empty.
  const std::vector<uint8_t>& Render(const mjData* data,
                                     const std::string& overlay);

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  FrameRenderer() = default;
  struct Egl;
  std::unique_ptr<Egl> egl_;
  mjModel* model_ = nullptr;  // A copy with an offscreen buffer of our size.
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
  int width_ = 0;
  int height_ = 0;
  std::vector<uint8_t> flipped_;
  std::vector<uint8_t> frame_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_DEPLOY_RENDER_FRAME_RENDERER_H_
