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

int main(int argc, char** argv) {
  using namespace shrinkrl;
  CLI::App app{
      "shrinkrl-actor: steps environments and streams trajectories to a "
      "learner"};
  std::string env;
  ActorClientOptions options;
  double give_up_s = 0.0;
  rpc::SecurityFiles security;
  std::string metrics_listen;
  app.add_option("--env", env, "Task id (see `shrinkrl envs`)")->required();
  app.add_option("--learner", options.learner, "HOST:PORT of the learner")
      ->capture_default_str();
  app.add_option("--actor-id", options.actor_id,
                 "This actor's id (-1: the learner assigns one)")
      ->check(CLI::Range(-1, 1 << 20))
      ->capture_default_str();
  app.add_option("--envs-per-actor", options.num_envs, "Environments")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--seed", options.seed, "Seed of the environment streams")
      ->capture_default_str();
  app.add_option("--reset-noise", options.reset_noise_scale,
                 "Scale of the reset distribution")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--chunk-length", options.chunk_length,
                 "Steps per trajectory chunk at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--give-up-after", give_up_s,
                 "Exit 1 after this many seconds without a learner (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cli::AddSecurityFlags(&app, &security, false, true);
  cli::AddMetricsFlag(&app, &metrics_listen);
  if (const std::optional<int> code = cli::ParseCommandLine(app, argc, argv)) {
    return *code;
  }
  auto fail = [](const absl::Status& s, int code) {
    std::fprintf(stderr, "shrinkrl-actor: %s\n",
                 std::string(s.message()).c_str());
    return code;
  };
  if (absl::Status s = rpc::CheckAddress("--learner", options.learner, false);
      !s.ok()) {
    return fail(s, cli::kExitUsage);
  }
  absl::StatusOr<rpc::Security> loaded = rpc::LoadSecurity(security);
  if (!loaded.ok()) return fail(loaded.status(), cli::kExitUsage);
  options.security = *std::move(loaded);
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::Load(env);
  if (!task.ok()) return fail(task.status(), cli::kExitUsage);
  options.give_up_after = absl::Seconds(give_up_s);
  rpc::SetLogName(options.actor_id >= 0
                      ? absl::StrCat("actor-", options.actor_id)
                      : std::string("actor"));
  rpc::InstallStopHandler();
  ActorClient client(*task, options);
  metrics::Registry registry;
  AddActorMetrics(&registry, &client);
  absl::StatusOr<std::unique_ptr<metrics::HttpServer>> metrics_server =
      cli::StartMetrics(metrics_listen, "actor", &registry);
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
