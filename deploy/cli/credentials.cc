// `shrinkrl credentials DIR`: writes the throwaway CA, loopback certificate
// and token that `shrinkrl train --secure` uses (common/rpc/security.h) into
// DIR, for processes started by hand or by compose on one machine, and
// prints the flags each side takes. `--host NAME` adds names to the
// certificate, e.g. the Kubernetes Services of deploy/k8s/.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/rpc/security.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddCredentialsCommand(CLI::App& app, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  auto hosts = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand(
      "credentials",
      "Write a throwaway CA, a certificate for 127.0.0.1/::1/localhost and "
      "a token into DIR (0600; replaces earlier ones) and print the flags "
      "for servers and clients (mutual TLS and the token; loopback, plus "
      "the --host names)");
  cmd->add_option("dir", *dir, "Folder to write (created 0700)")->required();
  cmd->add_option("--host", *hosts,
                  "Another name the certificate holds besides the loopback "
                  "ones: an IP address or a DNS host name (repeatable; e.g. "
                  "the Kubernetes Service names, docs/deploy.md)")
      ->allow_extra_args(false);
  cmd->callback([dir, hosts, exit_code] {
    absl::StatusOr<rpc::SecurityFiles> f =
        rpc::WriteLoopbackCredentials(*dir, *hosts);
    if (!f.ok()) {
      const bool bad_host = absl::IsInvalidArgument(f.status());
      std::fprintf(stderr, "shrinkrl credentials: %s%s\n",
                   bad_host ? "--host " : "",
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
