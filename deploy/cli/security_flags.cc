// The TLS and token flags every process shares (common/rpc/security.h).
#include "common/rpc/security.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddSecurityFlags(CLI::App* app, rpc::SecurityFiles* files, bool server,
                      bool client) {
  const std::string group = "Security (docs/deploy.md)";
  const char* role = server && client ? "presented to clients and, with "
                                        "mutual TLS, to the servers it uses"
                     : server         ? "presented to clients"
                                      : "presented to a server that asks "
                                        "(mutual TLS)";
  app->add_option(
         "--tls-cert", files->tls_cert,
         std::string("This process's TLS certificate chain (PEM), ") + role)
      ->group(group);
  app->add_option("--tls-key", files->tls_key,
                  "The private key of --tls-cert (PEM, unencrypted)")
      ->group(group);
  if (client) {
    app->add_option("--tls-ca", files->tls_ca,
                    "Connect with TLS, trusting servers signed by this CA "
                    "(PEM)")
        ->group(group);
    app->add_option("--tls-server-name", files->tls_server_name,
                    "The name the server's certificate must hold (default: "
                    "the host of the address)")
        ->group(group);
  }
  if (server) {
    app->add_option("--tls-client-ca", files->tls_client_ca,
                    "Mutual TLS: require client certificates signed by this "
                    "CA (PEM)")
        ->group(group);
    app->add_flag("--refuse-insecure", files->refuse_insecure,
                  "Refuse to listen beyond loopback without TLS and a token "
                  "(default: warn)")
        ->group(group);
  }
  app->add_option("--auth-token-file", files->auth_token_file,
                  !server  ? "Send the shared token in this file on every call"
                  : client ? "Require the shared token in this file on every "
                             "call (the health check excepted) and send it to "
                             "the servers this process uses"
                           : "Require the shared token in this file on every "
                             "call (the health check excepted)")
      ->group(group);
}

}  // namespace shrinkrl::cli
