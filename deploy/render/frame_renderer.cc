#include "deploy/render/frame_renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <algorithm>
#include <cstring>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace shrinkrl {

struct FrameRenderer::Egl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  ~Egl() {
    if (display == EGL_NO_DISPLAY) return;
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    eglTerminate(display);
  }
};

namespace {

constexpr char kPackages[] =
    " (headless rendering needs EGL with Mesa: Debian's libegl1, "
    "libegl-mesa0 and libgl1-mesa-dri, which deploy/install-deps.sh "
    "installs)";

absl::Status EglError(const char* what) {
  return absl::UnavailableError(absl::StrCat(
      what, " failed (EGL error 0x", absl::Hex(eglGetError()), ")", kPackages));
}

}  // namespace

absl::StatusOr<std::unique_ptr<FrameRenderer>> FrameRenderer::Create(
    const mjModel* model, const RenderOptions& options) {
  if (options.width < 16 || options.height < 16 || options.width > 4096 ||
      options.height > 4096 || options.width % 2 != 0 ||
      options.height % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--size ", options.width, "x", options.height,
                     ": expected even width and height between 16 and 4096"));
  }
  if (options.camera != "track" && options.camera != "fixed") {
    return absl::InvalidArgumentError(absl::StrCat(
        "--camera '", options.camera, "': expected track or fixed"));
  }
  std::unique_ptr<FrameRenderer> r(new FrameRenderer);
  r->egl_ = std::make_unique<Egl>();
  Egl& egl = *r->egl_;
  const auto platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
          eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (platform_display == nullptr) return EglError("eglGetPlatformDisplayEXT");
  egl.display = platform_display(EGL_PLATFORM_SURFACELESS_MESA,
                                 EGL_DEFAULT_DISPLAY, nullptr);
  if (egl.display == EGL_NO_DISPLAY) return EglError("eglGetPlatformDisplay");
  EGLint major = 0;
  EGLint minor = 0;
  if (!eglInitialize(egl.display, &major, &minor)) {
    egl.display = EGL_NO_DISPLAY;
    return EglError("eglInitialize");
  }
  // Mesa's surfaceless platform offers its configs as pbuffer ones.
  const EGLint config_attributes[] = {EGL_SURFACE_TYPE,
                                      EGL_PBUFFER_BIT,
                                      EGL_RED_SIZE,
                                      8,
                                      EGL_GREEN_SIZE,
                                      8,
                                      EGL_BLUE_SIZE,
                                      8,
                                      EGL_DEPTH_SIZE,
                                      24,
                                      EGL_RENDERABLE_TYPE,
                                      EGL_OPENGL_BIT,
                                      EGL_NONE};
  EGLConfig config;
  EGLint configs = 0;
  if (!eglChooseConfig(egl.display, config_attributes, &config, 1, &configs) ||
      configs < 1) {
    return EglError("eglChooseConfig");
  }
  if (!eglBindAPI(EGL_OPENGL_API)) return EglError("eglBindAPI");
  egl.context = eglCreateContext(egl.display, config, EGL_NO_CONTEXT, nullptr);
  if (egl.context == EGL_NO_CONTEXT) return EglError("eglCreateContext");
  if (!eglMakeCurrent(egl.display, EGL_NO_SURFACE, EGL_NO_SURFACE,
                      egl.context)) {
    return EglError("eglMakeCurrent");
  }

  r->width_ = options.width;
  r->height_ = options.height;
  r->model_ = mj_copyModel(nullptr, model);
  r->model_->vis.global.offwidth =
      std::max(r->model_->vis.global.offwidth, options.width);
  r->model_->vis.global.offheight =
      std::max(r->model_->vis.global.offheight, options.height);
  mjv_defaultScene(&r->scene_);
  mjv_defaultCamera(&r->camera_);
  mjv_defaultOption(&r->option_);
  mjr_defaultContext(&r->context_);
  mjv_makeScene(r->model_, &r->scene_, 2000);
  mjr_makeContext(r->model_, &r->context_,
                  options.width >= 640 ? mjFONTSCALE_150 : mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &r->context_);
  if (r->context_.currentBuffer != mjFB_OFFSCREEN) {
    return absl::UnavailableError(
        absl::StrCat("MuJoCo has no offscreen buffer", kPackages));
  }

  const mjModel* m = r->model_;
  mjvCamera& cam = r->camera_;
  const int track = mj_name2id(m, mjOBJ_CAMERA, "track");
  if (options.camera == "track" && track >= 0) {
    cam.type = mjCAMERA_FIXED;
    cam.fixedcamid = track;
  } else if (options.camera == "track" && m->nbody > 1) {
    // From the side (-y), a little above, at a distance that shows the
    // whole body.
    cam.type = mjCAMERA_TRACKING;
    cam.trackbodyid = 1;
    cam.distance = 1.1 * m->stat.extent;
    cam.azimuth = 90.0;
    cam.elevation = -10.0;
  } else {
    cam.type = mjCAMERA_FREE;
    for (int k = 0; k < 3; ++k) cam.lookat[k] = m->stat.center[k];
    cam.distance = 1.2 * m->stat.extent;
    cam.azimuth = 90.0;
    cam.elevation = -35.0;
  }
  const size_t bytes = 3 * static_cast<size_t>(r->width_) * r->height_;
  r->flipped_.resize(bytes);
  r->frame_.resize(bytes);
  return r;
}

FrameRenderer::~FrameRenderer() {
  if (model_ != nullptr) {
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
    mj_deleteModel(model_);
  }
}

const std::vector<uint8_t>& FrameRenderer::Render(const mjData* data,
                                                  const std::string& overlay) {
  // mjv_updateScene takes a non-const mjData but only reads it.
  mjv_updateScene(model_, const_cast<mjData*>(data), &option_, nullptr,
                  &camera_, mjCAT_ALL, &scene_);
  const mjrRect viewport = {0, 0, width_, height_};
  mjr_render(viewport, &scene_, &context_);
  if (!overlay.empty()) {
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, overlay.c_str(),
                nullptr, &context_);
  }
  mjr_readPixels(flipped_.data(), nullptr, viewport, &context_);
  // OpenGL's rows run bottom to top.
  const size_t row = 3 * static_cast<size_t>(width_);
  for (int y = 0; y < height_; ++y) {
    std::memcpy(frame_.data() + row * y,
                flipped_.data() + row * (height_ - 1 - y), row);
  }
  return frame_;
}

}  // namespace shrinkrl
