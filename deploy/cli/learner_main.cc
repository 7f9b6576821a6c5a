// `shrinkrl-learner`: the learner process (docs/design.md §1). Serves the
// Learner service to actors, uses the model server at --model-server (PPO-MBS),
// and writes the run directory exactly as `shrinkrl train --in-process` does.
// Takes the training flags of `shrinkrl train`.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/envs/env.h"
#include "common/random.h"
#include "common/rpc/rpc.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/train_flags.h"
#include "deploy/render/eval_video.h"
#include "learner/live_stats.h"
#include "learner/rpc/learner_metrics.h"
#include "learner/rpc/learner_service.h"
#include "learner/rpc/remote_model.h"
#include "learner/training_loop.h"

namespace shrinkrl::cli {
namespace {

struct LearnerFlags {
  TrainFlags train;
  std::string listen = "127.0.0.1:50051";
  std::string port_file;
  std::string model_server = "127.0.0.1:50052";
  double model_server_wait_s = 30.0;
  rpc::SecurityFiles security;
  std::string metrics_listen;
};

int Run(LearnerFlags& f) {
  auto fail = [](const absl::Status& s) {
    std::fprintf(stderr, "shrinkrl-learner: %s\n",
                 std::string(s.message()).c_str());
    return ExitCodeFor(s);
  };
  absl::StatusOr<TrainConfig> config = ResolveTrainFlags(f.train);
  if (!config.ok()) return fail(config.status());
  if (absl::Status s = rpc::CheckAddress("--listen", f.listen, true); !s.ok()) {
    return fail(s);
  }
  const bool mbs = config->algo() == TrainConfig::ppo_mbs;
  if (mbs) {
    if (absl::Status s =
            rpc::CheckAddress("--model-server", f.model_server, false);
        !s.ok()) {
      return fail(s);
    }
  }
  absl::StatusOr<rpc::Security> security = rpc::LoadSecurity(f.security);
  if (!security.ok()) return fail(security.status());
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(config->env(), config->task_file());
  if (!task.ok()) return fail(task.status());
  rpc::SetLogName("learner");
  rpc::InstallStopHandler();

  // A fresh id per process, so actors notice a restart.
  const std::string run_id = absl::StrCat(
      config->name().empty() ? DefaultRunName(*config) : config->name(), "-",
      absl::ToUnixMillis(absl::Now()), "-", getpid());
  LearnerService service(
      *task, {.run_id = run_id,
              .batch_steps = config->batch_steps(),
              .max_policy_lag = config->max_policy_lag(),
              .min_actors = config->actors(),
              .grant_timeout = absl::Seconds(f.train.grant_timeout_s),
              .auth_token = security->token});
  rpc::ServerCallMetrics call_metrics;  // Outlives the server.
  absl::StatusOr<rpc::StartedServer> server =
      rpc::StartServer(f.listen, {&service}, *security, &call_metrics);
  if (!server.ok()) return fail(server.status());
  const std::string bound =
      absl::StrCat(f.listen.substr(0, f.listen.rfind(':')), ":", server->port);
  rpc::Log("listening on %s (%s; run %s)", bound, Describe(*security), run_id);
  if (!f.port_file.empty()) {
    if (absl::Status s = rpc::WritePortFile(f.port_file, server->port);
        !s.ok()) {
      return fail(s);
    }
  }
  std::unique_ptr<RemoteModel> model;
  if (mbs) {
    absl::StatusOr<std::unique_ptr<RemoteModel>> remote =
        RemoteModel::Create(f.model_server, config->env(), absl::Minutes(5),
                            *security, absl::Seconds(f.model_server_wait_s));
    if (!remote.ok()) return fail(remote.status());
    model = std::move(*remote);
  }
  // --metrics-listen: declared after what it reads, so it stops first.
  metrics::Registry registry;
  LiveTrainingStats live;
  AddTrainingMetrics(&registry, &live);
  AddLearnerServiceMetrics(&registry, &service);
  call_metrics.AddTo(&registry);
  std::unique_ptr<TimedModelClient> timed;
  if (model != nullptr) {
    timed = std::make_unique<TimedModelClient>(model.get());
    timed->AddMetrics(&registry);
  }
  absl::StatusOr<std::unique_ptr<metrics::HttpServer>> metrics_server =
      StartMetrics(f.metrics_listen, "learner", &registry);
  if (!metrics_server.ok()) return fail(metrics_server.status());
  absl::Status status =
      RunTraining(*config, *task, service, timed.get(), stdout, &live,
                  MakeEvalVideoRecorder(*task, *config));
  std::fflush(stdout);
  rpc::Log("%s", service.Summary());
  service.Stop();
  server->server->Shutdown(rpc::Deadline(absl::Seconds(5)));
  if (absl::IsCancelled(status)) {
    rpc::Log("stopped; the run continues with --resume");
    return kExitOk;
  }
  if (!status.ok()) return fail(status);
  rpc::Log("run finished");
  return kExitOk;
}

}  // namespace
}  // namespace shrinkrl::cli

int main(int argc, char** argv) {
  using namespace shrinkrl::cli;
  CLI::App app{
      "shrinkrl-learner: the learner process. Actors connect to --listen; "
      "PPO-MBS uses the model server at --model-server. Training flags as "
      "`shrinkrl train`."};
  LearnerFlags flags;
  AddTrainFlags(&app, &flags.train);
  app.add_option("--listen", flags.listen,
                 "HOST:PORT to serve actors on (port 0: any free port)")
      ->capture_default_str();
  app.add_option("--port-file", flags.port_file,
                 "Write the bound port to this file");
  app.add_option("--model-server", flags.model_server,
                 "HOST:PORT of the model server (PPO-MBS)")
      ->capture_default_str();
  app.add_option("--model-server-wait", flags.model_server_wait_s,
                 "Seconds a call retries a model server that does not "
                 "answer; after that the learner trains with PPO (and "
                 "tries once per call) until it answers again")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  AddSecurityFlags(&app, &flags.security, true, true);
  AddMetricsFlag(&app, &flags.metrics_listen);
  if (const std::optional<int> code = ParseCommandLine(app, argc, argv)) {
    return *code;
  }
  return Run(flags);
}
