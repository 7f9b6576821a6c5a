// Who may talk to a shrinkrl server (docs/deploy.md, "Security"):
//
// - TLS: a server with --tls-cert/--tls-key serves TLS only; a client with
//   --tls-ca connects with TLS and checks the server's certificate against
//   that CA (and the name in --tls-server-name, else the address's host).
// - Mutual TLS: a server with --tls-client-ca requires a client certificate
//   signed by that CA; clients present their --tls-cert/--tls-key.
// - A shared bearer token (--auth-token-file; never on the command line):
//   clients send "authorization: Bearer <token>" on every call, and every
//   RPC handler of the Learner and ModelServer services checks it first
//   (Authorize), in constant time, before it reads the request. The gRPC
//   health service is deliberately left open: it tells only whether the
//   server is SERVING, and probes (compose, Kubernetes) need no secret.
//   Under TLS a probe still needs the TLS handshake (and a client
//   certificate with mutual TLS).
//
// Thread-safety: Security is immutable once loaded; Authorize is called from
// any gRPC thread (its refusal counter is atomic).
#ifndef SHRINKRL_COMMON_RPC_SECURITY_H_
#define SHRINKRL_COMMON_RPC_SECURITY_H_

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/client_interceptor.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace shrinkrl::rpc {

// The files (paths as given on the command line).
struct SecurityFiles {
  std::string tls_cert;          // This process's certificate chain (PEM).
  std::string tls_key;           // Its private key (PEM).
  std::string tls_ca;            // Clients: the CA that signs servers.
  std::string tls_client_ca;     // Servers: the CA that signs clients.
  std::string tls_server_name;   // Clients: the name the server's cert holds.
  std::string auth_token_file;   // The shared token, one line.
  bool refuse_insecure = false;  // Servers: no non-loopback plaintext.
};

// Their checked contents. The default is plaintext without a token.
struct Security {
  std::string cert_pem, key_pem, ca_pem, client_ca_pem, server_name, token;
  bool refuse_insecure = false;

  bool server_tls() const { return !cert_pem.empty(); }
  bool client_tls() const { return !ca_pem.empty(); }
};

// "mutual TLS, token", "TLS, no token", "plaintext, no token": for the
// start-up log line of a server.
std::string Describe(const Security& security);

// Reads and checks the files: each must be readable and hold what its flag
// expects (certificates parse, the key is the certificate's, the token is
// one line of 16..4096 printable characters); errors name the flag and file
// (INVALID_ARGUMENT).
absl::StatusOr<Security> LoadSecurity(const SecurityFiles& files);

std::shared_ptr<grpc::ServerCredentials> ServerCredentialsFor(
    const Security& security);
// The channel's credentials; TLS channels also get the expected server name
// in `args` when one is set.
std::shared_ptr<grpc::ChannelCredentials> ChannelCredentialsFor(
    const Security& security, grpc::ChannelArguments* args);

// The client side of the token: the factory of a channel's interceptor
// that adds "authorization: Bearer <token>" to every call (it works on
// plaintext channels too, where gRPC refuses call credentials).
std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>
TokenInterceptorFactory(const std::string& token);

// OK when `token` is empty or the call carries it; UNAUTHENTICATED (logged
// with the peer, at the 1st, 10th, 100th... refusal) otherwise.
grpc::Status Authorize(const grpc::CallbackServerContext& context,
                       const std::string& token);

// Reactors that only end a call with `status` (a refused call).
inline grpc::ServerUnaryReactor* RefusedUnary(
    grpc::CallbackServerContext* context, const grpc::Status& status) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(status);
  return reactor;
}
template <typename T>
grpc::ServerWriteReactor<T>* RefusedWriter(const grpc::Status& status) {
  class Refused : public grpc::ServerWriteReactor<T> {
   public:
    explicit Refused(const grpc::Status& s) { this->Finish(s); }
    void OnDone() override { delete this; }
  };
  return new Refused(status);
}
template <typename T>
grpc::ServerReadReactor<T>* RefusedReader(const grpc::Status& status) {
  class Refused : public grpc::ServerReadReactor<T> {
   public:
    explicit Refused(const grpc::Status& s) { this->Finish(s); }
    void OnDone() override { delete this; }
  };
  return new Refused(status);
}

// Empty when `listen` is loopback-only or has TLS and a token; otherwise the
// warning a server prints once at start (or the error, refuse_insecure).
std::string InsecureExposure(const std::string& listen,
                             const Security& security);

// Writes a throwaway CA, one certificate for 127.0.0.1, ::1 and localhost
// (server and client use) signed by it, its key and a random token into
// `dir` (created 0700; files 0600), replacing earlier ones; returns the
// files for both sides of a loopback run with mutual TLS and the token.
// `extra_names` (IP addresses or DNS host names, e.g. Kubernetes Service
// names) are added to the certificate; INVALID_ARGUMENT names one that is
// neither, before anything is written.
absl::StatusOr<SecurityFiles> WriteLoopbackCredentials(
    const std::string& dir, const std::vector<std::string>& extra_names = {});

}  // namespace shrinkrl::rpc

#endif  // SHRINKRL_COMMON_RPC_SECURITY_H_
