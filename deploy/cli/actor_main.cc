// `shrinkrl-actor`: the actor process (docs/design.md §1): N environments of
// one task with local policy inference, streaming chunks to the learner at
// --learner. Exits 0 when the learner finishes the run or on SIGTERM/SIGINT.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "actor/rpc/actor_client.h"
#include "actor/rpc/actor_metrics.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "common/rpc/rpc.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/process_flags.h"

int main(int argc, char** argv) {
  using namespace shrinkrl;
  CLI::App app{
      "shrinkrl-actor: steps environments and streams trajectories to a "
      "learner"};
  cli::ActorFlags flags;
  flags.Register(&app);
  if (const std::optional<int> code = cli::ParseCommandLine(app, argc, argv)) {
    return *code;
  }
  auto fail = [](const absl::Status& s, int code) {
    std::fprintf(stderr, "shrinkrl-actor: %s\n",
                 std::string(s.message()).c_str());
    return code;
  };
  ActorClientOptions options;
  options.learner = flags.learner;
  options.actor_id = flags.actor_id;
  options.num_envs = flags.envs_per_actor;
  options.seed = flags.seed;
  options.reset_noise_scale = flags.reset_noise;
  options.chunk_length = flags.chunk_length;
  if (absl::Status s = rpc::CheckAddress("--learner", options.learner, false);
      !s.ok()) {
    return fail(s, cli::kExitUsage);
  }
  absl::StatusOr<rpc::Security> loaded = rpc::LoadSecurity(flags.security);
  if (!loaded.ok()) return fail(loaded.status(), cli::kExitUsage);
  options.security = *std::move(loaded);
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(flags.env, flags.task_file);
  if (!task.ok()) return fail(task.status(), cli::kExitUsage);
  options.give_up_after = absl::Seconds(flags.give_up_after_s);
  rpc::SetLogName(options.actor_id >= 0
                      ? absl::StrCat("actor-", options.actor_id)
                      : std::string("actor"));
  rpc::InstallStopHandler();
  ActorClient client(*task, options);
  metrics::Registry registry;
  AddActorMetrics(&registry, &client);
  absl::StatusOr<std::unique_ptr<metrics::HttpServer>> metrics_server =
      cli::StartMetrics(flags.metrics_listen, "actor", &registry);
  if (!metrics_server.ok()) {
    return fail(metrics_server.status(), cli::kExitFailure);
  }
  const absl::Status status = client.Run();
  if (!status.ok()) {
    const bool refused =
        absl::IsInvalidArgument(status) || absl::IsAlreadyExists(status);
    return fail(status, refused ? cli::kExitUsage : cli::kExitFailure);
  }
  return cli::kExitOk;
}
