// `shrinkrl-model-server`: the model server process of docs/design.md §1.
// Serves proto::ModelServer (and gRPC health) on --listen for one task, keeps
// its snapshots in --state-dir, and exits 0 on SIGTERM/SIGINT after a graceful
// shutdown. At start it restores the newest snapshot in --state-dir (a
// restart in the middle of a run). Usage errors exit 2, run-time failures 1.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "common/checkpoint.h"
#include "common/envs/env.h"
#include "common/file_util.h"
#include "common/gemm.h"
#include "common/random.h"
#include "common/rpc/rpc.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/process_flags.h"
#include "model_server/model_server.h"
#include "model_server/model_server_metrics.h"
#include "model_server/rpc/model_service.h"

namespace shrinkrl::cli {
namespace {

using Flags = ModelServerFlags;

// Creates the state directory and proves it writable now rather than at
// the first snapshot, hours into a run.
absl::Status PrepareStateDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--state-dir '", dir, "': cannot create the directory",
                     ec ? absl::StrCat(" (", ec.message(), ")") : ""));
  }
  const std::string probe =
      (std::filesystem::path(dir) / ".write-test").string();
  if (absl::Status s = WriteFileAtomically(probe, "ok\n"); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--state-dir '", dir, "': not writable (", s.message(), ")"));
  }
  std::filesystem::remove(probe, ec);
  return absl::OkStatus();
}

int Run(const Flags& f) {
  auto fail = [](const absl::Status& status, int code) {
    rpc::Log("%s", std::string(status.message()));
    return code;
  };
  if (absl::Status s = rpc::CheckAddress("--listen", f.listen, true); !s.ok()) {
    return fail(s, kExitUsage);
  }
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(f.env, f.task_file);
  if (!task.ok()) {
    return fail(absl::InvalidArgumentError(
                    absl::StrCat("--env: ", task.status().message())),
                kExitUsage);
  }
  absl::StatusOr<rpc::Security> security = rpc::LoadSecurity(f.security);
  if (!security.ok()) return fail(security.status(), kExitUsage);
  if (absl::Status s = PrepareStateDir(f.state_dir); !s.ok()) {
    return fail(s, kExitUsage);
  }
  for (const char* kind : {"model", "buffer"}) {  // Snapshots, segments.
    for (const std::string& file : RemoveUnfinishedWrites(f.state_dir, kind)) {
      rpc::Log("removed %s/%s (an unfinished snapshot write)", f.state_dir,
               file);
    }
  }
  ModelServerOptions options;
  options.sync_model = f.sync_model;
  options.ensemble = {.members = f.dynamics_ensemble,
                      .elites = f.dynamics_elites};
  options.model.gaussian = f.dynamics_head == "gaussian";
  // The stream `shrinkrl train --in-process` gives its model server, so a
  // distributed run with the same --seed trains the same models.
  options.seed = Rng(f.seed).Fork(0x5E4).Next();
  absl::StatusOr<std::unique_ptr<ModelServer>> core =
      ModelServer::Create(*task, options);
  if (!core.ok()) return fail(core.status(), kExitFailure);

  rpc::InstallStopHandler();
  metrics::Registry registry;  // --metrics-listen
  AddModelServerMetrics(&registry, core->get());
  rpc::ServerCallMetrics call_metrics;  // Outlives the server.
  call_metrics.AddTo(&registry);
  // Declared before the server: the service must outlive it.
  ModelService service(*task, *std::move(core), f.state_dir, security->token,
                       f.keep_checkpoint_every);
  // A server restarted in the middle of a run serves its last model again.
  absl::StatusOr<std::string> restored = service.RestoreNewest();
  if (!restored.ok()) return fail(restored.status(), kExitUsage);
  if (!restored->empty()) {
    const ModelServerStatus s = service.core().Status();
    rpc::Log(
        "restored %s from %s: buffer %d, model version %d, last iteration %d",
        *restored, f.state_dir, s.buffer_size, s.model_version,
        s.last_iteration);
  }
  registry.AddCounter(
      "shrinkrl_model_server_refused_calls_total",
      "Calls answered with an error other than CANCELLED.",
      [&service] { return static_cast<double>(service.refused_calls()); });
  registry.AddGauge("shrinkrl_model_server_imagine_in_progress",
                    "Imagine calls queued or running.", [&service] {
                      return static_cast<double>(service.imagine_in_progress());
                    });
  absl::StatusOr<std::unique_ptr<metrics::HttpServer>> metrics_server =
      StartMetrics(f.metrics_listen, "model-server", &registry);
  if (!metrics_server.ok()) return fail(metrics_server.status(), kExitFailure);
  absl::StatusOr<rpc::StartedServer> server =
      rpc::StartServer(f.listen, {&service}, *security, &call_metrics);
  if (!server.ok()) {
    return fail(server.status(), absl::IsFailedPrecondition(server.status())
                                     ? kExitUsage
                                     : kExitFailure);
  }
  if (!f.port_file.empty()) {
    if (absl::Status s = rpc::WritePortFile(f.port_file, server->port);
        !s.ok()) {
      server->server->Shutdown(rpc::Deadline(absl::Seconds(1)));
      return fail(s, kExitFailure);
    }
  }
  const std::string host = f.listen.substr(0, f.listen.rfind(':'));
  if (const std::string advice = BlasKernelAdvice(); !advice.empty()) {
    rpc::Log("%s", advice);
  }
  const std::string dynamics =
      f.dynamics_ensemble == 1
          ? absl::StrCat("one ", f.dynamics_head, " dynamics model")
          : absl::StrCat("an ensemble of ", f.dynamics_ensemble, " ",
                         f.dynamics_head, " dynamics models, ",
                         f.dynamics_elites, " elites");
  rpc::Log("serving %s on %s:%d (%s; state in %s, %s training of %s, seed %d)",
           (*task)->spec().id, host, server->port, Describe(*security),
           f.state_dir, f.sync_model ? "sync" : "background", dynamics, f.seed);
  while (!rpc::SleepUnlessStopped(absl::Seconds(1))) {
  }
  rpc::Log("stop requested; shutting down");
  // Calls still running after the deadline are cancelled; a sync training
  // in progress still has to finish before the last reactor is done.
  server->server->Shutdown(rpc::Deadline(absl::Seconds(3)));
  server->server->Wait();
  rpc::Log("stopped");
  return kExitOk;
}

}  // namespace
}  // namespace shrinkrl::cli

int main(int argc, char** argv) {
  using shrinkrl::cli::kExitOk;
  using shrinkrl::cli::kExitUsage;
  shrinkrl::rpc::SetLogName("model-server");
  shrinkrl::cli::ModelServerFlags flags;
  CLI::App app{
      "shrinkrl-model-server: replay buffer, dynamics model and imaginary "
      "rollouts for PPO-MBS learners"};
  flags.Register(&app);
  if (const std::optional<int> code =
          shrinkrl::cli::ParseCommandLine(app, argc, argv)) {
    return *code;
  }
  return shrinkrl::cli::Run(flags);
}
