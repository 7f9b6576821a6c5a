// The flags of shrinkrl-actor and shrinkrl-model-server as structs that
// register themselves on the process's CLI11 app and write themselves back
// as its arguments (what `shrinkrl train`'s launcher starts the process
// with), so that a flag is declared once for both sides.
#ifndef SHRINKRL_DEPLOY_CLI_PROCESS_FLAGS_H_
#define SHRINKRL_DEPLOY_CLI_PROCESS_FLAGS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "common/rpc/security.h"

namespace shrinkrl::cli {

// --env ID or --task FILE, as every process takes the task;
// LoadedTask::LoadEnvOrFile refuses neither, and both naming different
// tasks.
void AddTaskFlags(CLI::App* app, std::string* env, std::string* task_file);

struct ActorFlags {
  std::string env;
  std::string task_file;
  std::string learner = "127.0.0.1:50051";
  int actor_id = -1;  // -1: the learner assigns one.
  int envs_per_actor = 1;
  uint64_t seed = 0;
  double reset_noise = 1.0;
  int chunk_length = 128;
  double give_up_after_s = 0.0;  // 0: never.
  rpc::SecurityFiles security;   // The client side's flags.
  std::string metrics_listen;

  void Register(CLI::App* app);
  // Every flag with its value (doubles exact); empty strings left out.
  std::vector<std::string> ToArgs() const;
};

struct ModelServerFlags {
  std::string env;
  std::string task_file;
  std::string listen = "127.0.0.1:50052";
  std::string port_file;
  std::string state_dir = "model-server-state";
  uint64_t seed = 0;
  bool sync_model = false;
  int dynamics_ensemble = 1;  // As `shrinkrl train`'s --dynamics-* flags.
  int dynamics_elites = 1;
  std::string dynamics_head = "mse";
  int64_t keep_checkpoint_every = 0;
  rpc::SecurityFiles security;  // The server side's flags.
  std::string metrics_listen;

  void Register(CLI::App* app);
  std::vector<std::string> ToArgs() const;
};

// The security flags of `files` that are set, as AddSecurityFlags names
// them.
std::vector<std::string> SecurityArgs(const rpc::SecurityFiles& files);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_PROCESS_FLAGS_H_
