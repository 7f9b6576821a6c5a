// `shrinkrl health HOST:PORT [--timeout S]`: asks a shrinkrl server (any of
// the three) for its gRPC health status; exit 0 when SERVING, 1 otherwise.
// Compose health checks and the tests use it.
#include <cstdio>
#include <memory>
#include <string>

#include "common/rpc/rpc.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddHealthCommand(CLI::App& app, int* exit_code) {
  struct Flags {
    std::string address;
    double timeout_s = 5.0;
    rpc::SecurityFiles security;
  };
  auto flags = std::make_shared<Flags>();
  CLI::App* cmd =
      app.add_subcommand("health", "Check a server's gRPC health service");
  cmd->add_option("address", flags->address, "HOST:PORT of the server")
      ->required();
  cmd->add_option("--timeout", flags->timeout_s, "Seconds to wait")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  AddSecurityFlags(cmd, &flags->security, false, true);
  cmd->callback([flags, exit_code] {
    absl::StatusOr<rpc::Security> security = rpc::LoadSecurity(flags->security);
    const absl::Status s =
        security.ok()
            ? rpc::CheckHealth(flags->address, absl::Seconds(flags->timeout_s),
                               *security)
            : security.status();
    if (!s.ok()) {
      std::fprintf(stderr, "shrinkrl health: %s\n",
                   std::string(s.message()).c_str());
      // A malformed address is the user's error; no answer is the server's.
      *exit_code = absl::IsInvalidArgument(s) ? kExitUsage : kExitFailure;
      return;
    }
    std::printf("%s SERVING\n", flags->address.c_str());
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
