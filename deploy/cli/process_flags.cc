#include "deploy/cli/process_flags.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

namespace {

// Appends `flag value` unless the value is empty.
void Add(std::vector<std::string>& args, const char* flag,
         const std::string& value) {
  if (value.empty()) return;
  args.push_back(flag);
  args.push_back(value);
}

std::string Exact(double v) { return absl::StrFormat("%.17g", v); }

}  // namespace

std::vector<std::string> SecurityArgs(const rpc::SecurityFiles& files) {
  std::vector<std::string> args;
  Add(args, "--tls-cert", files.tls_cert);
  Add(args, "--tls-key", files.tls_key);
  Add(args, "--tls-ca", files.tls_ca);
  Add(args, "--tls-server-name", files.tls_server_name);
  Add(args, "--tls-client-ca", files.tls_client_ca);
  Add(args, "--auth-token-file", files.auth_token_file);
  if (files.refuse_insecure) args.push_back("--refuse-insecure");
  return args;
}

void AddTaskFlags(CLI::App* app, std::string* env, std::string* task_file) {
  app->add_option("--env", *env, "Built-in task id (see `shrinkrl envs`)");
  app->add_option("--task", *task_file,
                  "Task file (docs/tasks.md) instead of --env (given both, "
                  "--env must name the file's task)");
}

void ActorFlags::Register(CLI::App* app) {
  AddTaskFlags(app, &env, &task_file);
  app->add_option("--learner", learner, "HOST:PORT of the learner")
      ->capture_default_str();
  app->add_option("--actor-id", actor_id,
                  "This actor's id (-1: the learner assigns one)")
      ->check(CLI::Range(-1, 1 << 20))
      ->capture_default_str();
  app->add_option("--envs-per-actor", envs_per_actor, "Environments")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app->add_option("--seed", seed, "Seed of the environment streams")
      ->capture_default_str();
  app->add_option("--reset-noise", reset_noise,
                  "Scale of the reset distribution")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--chunk-length", chunk_length,
                  "Steps per trajectory chunk at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app->add_option("--give-up-after", give_up_after_s,
                  "Exit 1 after this many seconds without a learner (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddSecurityFlags(app, &security, false, true);
  AddMetricsFlag(app, &metrics_listen);
}

std::vector<std::string> ActorFlags::ToArgs() const {
  std::vector<std::string> args;
  Add(args, task_file.empty() ? "--env" : "--task",
      task_file.empty() ? env : task_file);
  Add(args, "--learner", learner);
  Add(args, "--actor-id", absl::StrCat(actor_id));
  Add(args, "--envs-per-actor", absl::StrCat(envs_per_actor));
  Add(args, "--seed", absl::StrCat(seed));
  Add(args, "--reset-noise", Exact(reset_noise));
  Add(args, "--chunk-length", absl::StrCat(chunk_length));
  Add(args, "--give-up-after", Exact(give_up_after_s));
  for (std::string& a : SecurityArgs(security)) args.push_back(std::move(a));
  Add(args, "--metrics-listen", metrics_listen);
  return args;
}

void ModelServerFlags::Register(CLI::App* app) {
  AddTaskFlags(app, &env, &task_file);
  app->add_option("--listen", listen,
                  "HOST:PORT to serve on (port 0 picks a free one)")
      ->capture_default_str();
  app->add_option("--port-file", port_file,
                  "Write the bound port to this file (for --listen HOST:0)");
  app->add_option("--state-dir", state_dir,
                  "Folder of the server's snapshots (created); the newest "
                  "is restored at start, so a new run needs an empty one")
      ->capture_default_str();
  app->add_option("--seed", seed,
                  "Run seed (as `shrinkrl train --seed`; the server derives "
                  "its own stream)")
      ->capture_default_str();
  app->add_flag("--sync-model", sync_model,
                "Train inside AddTransitions (deterministic runs)");
  app->add_option("--dynamics-ensemble", dynamics_ensemble,
                  "Dynamics models in the ensemble (1: the single model)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app->add_option("--dynamics-elites", dynamics_elites,
                  "Ensemble members that imagine (at most "
                  "--dynamics-ensemble)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app->add_option("--dynamics-head", dynamics_head, "mse | gaussian")
      ->check(CLI::IsMember({"mse", "gaussian"}))
      ->capture_default_str();
  app->add_option("--keep-checkpoint-every", keep_checkpoint_every,
                  "Besides the newest three, keep the snapshots of every "
                  "N-th iteration (as `shrinkrl train`'s flag); 0 = none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddSecurityFlags(app, &security, true, false);
  AddMetricsFlag(app, &metrics_listen);
}

std::vector<std::string> ModelServerFlags::ToArgs() const {
  std::vector<std::string> args;
  Add(args, task_file.empty() ? "--env" : "--task",
      task_file.empty() ? env : task_file);
  Add(args, "--listen", listen);
  Add(args, "--port-file", port_file);
  Add(args, "--state-dir", state_dir);
  Add(args, "--seed", absl::StrCat(seed));
  if (sync_model) args.push_back("--sync-model");
  Add(args, "--dynamics-ensemble", absl::StrCat(dynamics_ensemble));
  Add(args, "--dynamics-elites", absl::StrCat(dynamics_elites));
  Add(args, "--dynamics-head", dynamics_head);
  Add(args, "--keep-checkpoint-every", absl::StrCat(keep_checkpoint_every));
  for (std::string& a : SecurityArgs(security)) args.push_back(std::move(a));
  Add(args, "--metrics-listen", metrics_listen);
  return args;
}

}  // namespace shrinkrl::cli
