// Videos of episodes: EpisodeRecorder turns an EpisodeObserver's calls into
// frames of a VideoWriter, and MakeEvalVideoRecorder serves `shrinkrl train
// --video-every`. Thread-compatible.
#ifndef SHRINKRL_DEPLOY_RENDER_EVAL_VIDEO_H_
#define SHRINKRL_DEPLOY_RENDER_EVAL_VIDEO_H_

#include <memory>

#include "absl/status/status.h"
#include "common/envs/env.h"
#include "deploy/render/frame_renderer.h"
#include "deploy/render/video_writer.h"
#include "learner/config.h"
#include "learner/evaluator.h"

namespace shrinkrl {

// Renders the first state of every episode and every `stride`-th step after
// it, each frame with the episode, the step and the return so far. After a
// failed write it renders nothing more and status() says why.
class EpisodeRecorder {
 public:
  EpisodeRecorder(FrameRenderer& renderer, VideoWriter& video, int stride)
      : renderer_(renderer), video_(video), stride_(stride) {}
  void See(const Env& env, int episode, int step, double episode_return);
  const absl::Status& status() const { return status_; }
  int frames() const { return frames_; }

 private:
  FrameRenderer& renderer_;
  VideoWriter& video_;
  int stride_;
  absl::Status status_;
  int frames_ = 0;
};

// A frame every round(1 / (dt fps)) steps (at least 1): near real time.
int FrameStride(const LoadedTask& task, double fps);

// --video-every N (null when N is 0 or there is no evaluation): one episode
// of the policy of every N-th evaluation — the one at env_steps k *
// eval_every_steps, k a multiple of N — with its seed, into
// <run>/videos/iter-<iteration>.mp4, 480x360 at 30 fps. It runs on the
// evaluator's thread after that evaluation; a failure is one line on stderr
// and the run goes on.
EvalRecorder MakeEvalVideoRecorder(std::shared_ptr<const LoadedTask> task,
                                   const TrainConfig& config);

}  // namespace shrinkrl

#endif  // SHRINKRL_DEPLOY_RENDER_EVAL_VIDEO_H_
