// `shrinkrl render`: a video of a trained policy's deterministic actions
// (--run), or of a bare task under random or zero actions (--task, --env),
// rendered headless (deploy/render/) and encoded by ffmpeg.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "actor/evaluate.h"
#include "common/envs/env.h"
#include "common/random.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/inputs.h"
#include "deploy/cli/process_flags.h"
#include "deploy/render/eval_video.h"
#include "deploy/render/frame_renderer.h"
#include "deploy/render/video_writer.h"

namespace shrinkrl::cli {
namespace {

struct RenderCommandOptions {
  std::string run;
  int checkpoint = -1;  // An iteration; -1: the newest.
  std::string env;
  std::string task_file;
  std::string actions = "random";  // Of a bare task: random or zero.
  int episodes = 1;
  uint64_t seed = 0;
  std::string camera = "track";
  std::string size = "480x360";
  double fps = 30.0;
  int max_steps = 0;  // 0: the task's episode limit.
  std::string out;
};

absl::Status ParseSize(const std::string& text, RenderOptions* options) {
  const std::vector<std::string> parts = absl::StrSplit(text, 'x');
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &options->width) ||
      !absl::SimpleAtoi(parts[1], &options->height)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--size '", text, "': expected WIDTHxHEIGHT, e.g. 480x360"));
  }
  return absl::OkStatus();
}

// Episodes of a bare task under uniform random actions in the action range
// (from `seed`) or zero actions.
absl::Status RunBareTask(std::shared_ptr<const LoadedTask> task,
                         const RenderCommandOptions& o,
                         EpisodeRecorder& recorder) {
  const TaskSpec& spec = task->spec();
  Env env(task, o.seed, 1.0);
  Rng rng(o.seed ^ 0x5eed);
  std::vector<double> s(spec.model_state_dim());
  std::vector<double> a(spec.act_dim, 0.0);
  for (int episode = 0; episode < o.episodes; ++episode) {
    env.Reset(s);
    recorder.See(env, episode, 0, 0.0);
    double episode_return = 0.0;
    for (int t = 1; o.max_steps == 0 || t <= o.max_steps; ++t) {
      if (o.actions == "random") {
        for (int j = 0; j < spec.act_dim; ++j) {
          a[j] = rng.Uniform(spec.act_low[j], spec.act_high[j]);
        }
      }
      const StepResult r = env.Step(a, s);
      if (!r.status.ok()) break;
      episode_return += r.reward;
      recorder.See(env, episode, t, episode_return);
      if (r.terminated || r.truncated) break;
    }
  }
  return recorder.status();
}

int RunRender(const RenderCommandOptions& o) {
  const auto fail = [](const absl::Status& status, int code) {
    std::fprintf(stderr, "shrinkrl render: %s\n",
                 std::string(status.message()).c_str());
    return code;
  };
  const int given = !o.run.empty() + !o.env.empty() + !o.task_file.empty();
  if (given != 1) {
    return fail(absl::InvalidArgumentError(
                    "give one of --run DIR, --task FILE or --env ID"),
                kExitUsage);
  }
  RenderOptions options;
  options.camera = o.camera;
  if (absl::Status s = ParseSize(o.size, &options); !s.ok()) {
    return fail(s, kExitUsage);
  }
  std::shared_ptr<const LoadedTask> task;
  std::optional<RunPolicy> policy;
  if (!o.run.empty()) {
    const std::string path =
        o.checkpoint < 0 ? o.run
                         : absl::StrFormat("%s/checkpoints/ckpt-%06d.ckpt",
                                           o.run, o.checkpoint);
    absl::StatusOr<RunPolicy> run = LoadRunPolicy(path, "");
    if (!run.ok()) {
      return fail(run.status(),
                  absl::IsInternal(run.status()) ? kExitFailure : kExitUsage);
    }
    if (!run->warning.empty()) {
      std::fprintf(stderr, "shrinkrl render: warning: %s\n",
                   run->warning.c_str());
    }
    task = run->task;
    policy = *std::move(run);
  } else {
    absl::StatusOr<std::shared_ptr<const LoadedTask>> loaded =
        LoadedTask::LoadEnvOrFile(o.env, o.task_file);
    if (!loaded.ok()) return fail(loaded.status(), kExitUsage);
    task = *std::move(loaded);
  }
  absl::StatusOr<std::unique_ptr<FrameRenderer>> renderer =
      FrameRenderer::Create(task->model(), options);
  if (!renderer.ok()) {
    return fail(renderer.status(), absl::IsInvalidArgument(renderer.status())
                                       ? kExitUsage
                                       : kExitFailure);
  }
  // A frame every `stride` steps keeps the video near real time at --fps.
  const int stride = FrameStride(*task, o.fps);
  absl::StatusOr<std::unique_ptr<VideoWriter>> video =
      VideoWriter::Open(o.out, options.width, options.height, o.fps);
  if (!video.ok()) {
    return fail(video.status(), absl::IsInvalidArgument(video.status())
                                    ? kExitUsage
                                    : kExitFailure);
  }
  EpisodeRecorder recorder(**renderer, **video, stride);
  absl::Status status;
  if (policy.has_value()) {
    const absl::StatusOr<EvalResult> result = EvaluateEpisodes(
        task, policy->snapshot, o.episodes, o.seed, o.max_steps,
        [&recorder](const Env& env, int episode, int step, double r) {
          recorder.See(env, episode, step, r);
        });
    status = result.ok() ? recorder.status() : result.status();
  } else {
    status = RunBareTask(task, o, recorder);
  }
  if (status.ok()) status = (*video)->Close();
  if (!status.ok()) return fail(status, kExitFailure);
  std::printf(
      "wrote %s: %d frames of %dx%d at %g fps (a frame every %d "
      "steps), %d episode(s) of %s\n",
      o.out.c_str(), recorder.frames(), options.width, options.height, o.fps,
      stride, o.episodes, task->spec().id.c_str());
  return kExitOk;
}

}  // namespace

void AddRenderCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<RenderCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render episodes headless into FILE.mp4, FILE.gif or DIR/ (PNG frames): "
      "a run's policy (its deterministic actions, as `shrinkrl eval`), or a "
      "bare task under random or zero actions");
  cmd->add_option("--run", o->run,
                  "Run directory (its newest checkpoint) or checkpoint file");
  cmd->add_option("--checkpoint", o->checkpoint,
                  "The checkpoint of this iteration of --run (default: the "
                  "newest)")
      ->check(CLI::NonNegativeNumber);
  AddTaskFlags(cmd, &o->env, &o->task_file);
  cmd->add_option("--actions", o->actions, "Of a bare task: random or zero")
      ->check(CLI::IsMember({"random", "zero"}))
      ->capture_default_str();
  cmd->add_option("--episodes", o->episodes, "Episodes, one after another")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the resets (and actions)")
      ->capture_default_str();
  cmd->add_option("--camera", o->camera,
                  "track (follows the body from the side) or fixed")
      ->capture_default_str();
  cmd->add_option("--size", o->size, "WIDTHxHEIGHT, even numbers")
      ->capture_default_str();
  cmd->add_option("--fps", o->fps,
                  "Frames per second of the video; a frame every "
                  "round(1 / (dt fps)) steps, so it plays near real time")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--max-steps", o->max_steps,
                  "Steps per episode at most (0: the task's limit)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--out", o->out, "FILE.mp4, FILE.gif or DIR/")->required();
  cmd->callback([o, exit_code] { *exit_code = RunRender(*o); });
}

}  // namespace shrinkrl::cli
