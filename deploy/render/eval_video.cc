#include "deploy/render/eval_video.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "absl/strings/str_format.h"
#include "actor/evaluate.h"
#include "learner/training_loop.h"

namespace shrinkrl {

void EpisodeRecorder::See(const Env& env, int episode, int step,
                          double episode_return) {
  if (!status_.ok() || step % stride_ != 0) return;
  const std::string overlay = absl::StrFormat(
      "episode %d  step %d  return %.1f", episode, step, episode_return);
  status_ = video_.Write(renderer_.Render(env.data(), overlay));
  if (status_.ok()) ++frames_;
}

int FrameStride(const LoadedTask& task, double fps) {
  return std::max(1, static_cast<int>(std::lround(1.0 / (task.dt() * fps))));
}

EvalRecorder MakeEvalVideoRecorder(std::shared_ptr<const LoadedTask> task,
                                   const TrainConfig& config) {
  const int every = config.video_every();
  const int64_t period = config.eval_every_steps();
  if (every <= 0 || period <= 0 || config.eval_steps() <= 0) return nullptr;
  const std::string dir = RunDirectory(config) + "/videos";
  return [task, every, period, dir](const EvalJob& job) {
    if ((job.env_steps / period) % every != 0) return;
    constexpr double kFps = 30.0;
    const std::string file =
        absl::StrFormat("%s/iter-%06d.mp4", dir, job.iteration);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    absl::Status status = absl::OkStatus();
    absl::StatusOr<std::unique_ptr<FrameRenderer>> renderer =
        FrameRenderer::Create(task->model(), RenderOptions{});
    absl::StatusOr<std::unique_ptr<VideoWriter>> video =
        renderer.ok() ? VideoWriter::Open(file, (*renderer)->width(),
                                          (*renderer)->height(), kFps)
                      : renderer.status();
    if (video.ok()) {
      EpisodeRecorder recorder(**renderer, **video, FrameStride(*task, kFps));
      const absl::StatusOr<EvalResult> result = EvaluateEpisodes(
          task, job.policy, 1, job.seed, 0,
          [&recorder](const Env& env, int episode, int step, double r) {
            recorder.See(env, episode, step, r);
          });
      status = !result.ok() ? result.status() : recorder.status();
      if (status.ok()) status = (*video)->Close();
    } else {
      status = video.status();
    }
    if (!status.ok()) {
      std::fprintf(stderr, "--video-every: no video %s: %s\n", file.c_str(),
                   std::string(status.message()).c_str());
    }
  };
}

}  // namespace shrinkrl
