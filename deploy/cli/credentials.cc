// `shrinkrl credentials DIR`: writes the throwaway CA, loopback certificate
// and token that `shrinkrl train --secure` uses (common/rpc/security.h) into
// DIR, for processes started by hand or by compose on one machine, and
// prints the flags each side takes.
#include <cstdio>
#include <memory>
#include <string>

#include "common/rpc/security.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddCredentialsCommand(CLI::App& app, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "credentials",
      "Write a throwaway CA, a certificate for 127.0.0.1/::1/localhost and "
      "a token into DIR (0600; replaces earlier ones) and print the flags "
      "for servers and clients (mutual TLS and the token, loopback only)");
  cmd->add_option("dir", *dir, "Folder to write (created 0700)")->required();
  cmd->callback([dir, exit_code] {
    absl::StatusOr<rpc::SecurityFiles> f = rpc::WriteLoopbackCredentials(*dir);
    if (!f.ok()) {
      std::fprintf(stderr, "shrinkrl credentials: %s\n",
                   std::string(f.status().message()).c_str());
      *exit_code = kExitFailure;
      return;
    }
    // One line per compose variable (deploy/compose.yaml).
    std::printf(
        "every process (SHRINKRL_TLS_FLAGS): --tls-cert=%s --tls-key=%s "
        "--auth-token-file=%s\nservers also (SHRINKRL_SERVER_TLS_FLAGS): "
        "--tls-client-ca=%s\nclients also (SHRINKRL_CLIENT_TLS_FLAGS): "
        "--tls-ca=%s\n",
        f->tls_cert.c_str(), f->tls_key.c_str(), f->auth_token_file.c_str(),
        f->tls_client_ca.c_str(), f->tls_ca.c_str());
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
