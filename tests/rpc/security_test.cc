// Who gets in (common/rpc/security.h), through real gRPC on loopback with
// certificates this test makes with Debian's openssl: the checks of the
// files, TLS, mutual TLS, the throwaway loopback credentials, and the
// warning (or refusal) for plaintext beyond loopback. The health check is
// the probe: it needs the TLS handshake but no token. The token checks of
// each service are in learner_service_test.cc and model_service_test.cc.
#include "common/rpc/security.h"

#include <openssl/crypto.h>
#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "common/file_util.h"
#include "common/rpc/rpc.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "learner/rpc/learner_service.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/test_paths.h"

namespace shrinkrl::rpc {
namespace {

using ::testing::HasSubstr;

// Two CAs ("ca", "other"); a server certificate for 127.0.0.1 and a client
// certificate signed by "ca"; a "stranger" client certificate signed by
// "other". Each NAME has NAME.pem and NAME.key in dir().
class Certificates {
 public:
  Certificates() : dir_(testing::MakeTempDir("certs")) {
    const std::string script = absl::StrCat(R"(set -e; cd ')", dir_, R"(';
ca() { openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 \
  -nodes -keyout $1.key -out $1.pem -subj /CN=$1 -days 2; }
leaf() {
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout $1.key -out $1.csr -subj /CN=$1
  printf 'subjectAltName=%s\n' "$3" > $1.ext
  openssl x509 -req -in $1.csr -CA $2.pem -CAkey $2.key -CAcreateserial \
    -out $1.pem -days 2 -extfile $1.ext
}
ca ca; ca other
leaf server ca IP:127.0.0.1
leaf client ca DNS:client
leaf stranger other DNS:stranger
)");
    ok_ = std::system(absl::StrCat("bash -c ", Quote(script), " > '", dir_,
                                   "/openssl.log' 2>&1")
                          .c_str()) == 0;
  }
  bool ok() const { return ok_; }
  std::string pem(const std::string& name) const {
    return absl::StrCat(dir_, "/", name, ".pem");
  }
  std::string key(const std::string& name) const {
    return absl::StrCat(dir_, "/", name, ".key");
  }
  const std::string& dir() const { return dir_; }

 private:
  static std::string Quote(const std::string& s) {
    std::string out = "'";
    for (char c : s)
      out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
  }
  std::string dir_;
  bool ok_ = false;
};

Security Load(const SecurityFiles& files) {
  absl::StatusOr<Security> s = LoadSecurity(files);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : Security();
}

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// A learner service (gRPC needs a service besides health) on a free
// loopback port; the tests ask its health service.
class HealthServer {
 public:
  explicit HealthServer(const Security& security)
      : service_(*LoadedTask::Load("hopper"), {.run_id = "security-test"}) {
    absl::StatusOr<StartedServer> started =
        StartServer("127.0.0.1:0", {&service_}, security);
    EXPECT_TRUE(started.ok()) << started.status();
    if (started.ok()) server_ = std::move(*started);
  }
  ~HealthServer() {
    service_.Stop();
    if (server_.server) server_.server->Shutdown(Deadline(absl::Seconds(1)));
  }
  std::string address() const {
    return absl::StrCat("127.0.0.1:", server_.port);
  }
  absl::Status Check(const Security& client) const {
    return CheckHealth(address(), absl::Seconds(2), client);
  }

 private:
  LearnerService service_;
  StartedServer server_;
};

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(certs_.ok()) << "openssl failed"; }
  SecurityFiles ServerFiles() const {
    SecurityFiles f;
    f.tls_cert = certs_.pem("server");
    f.tls_key = certs_.key("server");
    return f;
  }
  SecurityFiles ClientFiles(const std::string& ca,
                            const std::string& cert = "") const {
    SecurityFiles f;
    f.tls_ca = certs_.pem(ca);
    if (!cert.empty()) {
      f.tls_cert = certs_.pem(cert);
      f.tls_key = certs_.key(cert);
    }
    return f;
  }
  Certificates certs_;
};

TEST_F(SecurityTest, LoadNamesTheFlagAndFileOfWhatIsWrong) {
  const std::string junk = certs_.dir() + "/junk.pem";
  ASSERT_TRUE(WriteFileAtomically(junk, "not a certificate\n").ok());
  struct Case {
    SecurityFiles files;
    std::string expected;
  };
  SecurityFiles missing = ServerFiles();
  missing.tls_cert = certs_.dir() + "/none.pem";
  SecurityFiles malformed = ServerFiles();
  malformed.tls_cert = junk;
  SecurityFiles wrong_key = ServerFiles();
  wrong_key.tls_key = certs_.key("client");
  SecurityFiles key_only;
  key_only.tls_key = certs_.key("server");
  SecurityFiles bad_ca = ClientFiles("ca");
  bad_ca.tls_ca = junk;
  SecurityFiles short_token;
  short_token.auth_token_file = certs_.dir() + "/short";
  ASSERT_TRUE(WriteFileAtomically(short_token.auth_token_file, "abc\n").ok());
  SecurityFiles client_ca_alone;
  client_ca_alone.tls_client_ca = certs_.pem("ca");
  for (const Case& c : {
           Case{missing, "--tls-cert '" + missing.tls_cert + "'"},
           Case{malformed, "--tls-cert '" + junk + "': no PEM certificate"},
           Case{wrong_key, "not the key of the certificate in --tls-cert"},
           Case{key_only, "--tls-cert and --tls-key go together"},
           Case{bad_ca, "--tls-ca '" + junk + "': no PEM certificate"},
           Case{short_token, "--auth-token-file '" +
                                 short_token.auth_token_file +
                                 "': the token has 3 characters"},
           Case{client_ca_alone, "--tls-client-ca (mutual TLS) needs"},
       }) {
    const absl::StatusOr<Security> s = LoadSecurity(c.files);
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument)
        << c.expected;
    EXPECT_THAT(std::string(s.status().message()), HasSubstr(c.expected));
  }
}

TEST_F(SecurityTest, TlsClientConnectsOnlyToAServerItsCaSigned) {
  HealthServer server(Load(ServerFiles()));
  EXPECT_TRUE(server.Check(Load(ClientFiles("ca"))).ok());
  EXPECT_FALSE(server.Check(Load(ClientFiles("other"))).ok());
  EXPECT_FALSE(server.Check(Security()).ok()) << "plaintext got in";
}

TEST_F(SecurityTest, TlsClientChecksTheServerName) {
  HealthServer server(Load(ServerFiles()));
  SecurityFiles files = ClientFiles("ca");
  files.tls_server_name = "somebody-else";
  EXPECT_FALSE(server.Check(Load(files)).ok());
}

// A process can end while gRPC's threads are still in a TLS handshake:
// exit() does not wait for them. OpenSSL must not free its state under them
// in an exit handler: they could run on freed state, and a thread that ends
// afterwards leaks its random generator (LeakSanitizer saw that at the end
// of TlsClientChecksTheServerName). A handler registered before the first
// TLS use runs after any that OpenSSL registers; OpenSSL must be up there.
TEST_F(SecurityTest, OpenSslOutlivesTheExitHandlers) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // A fresh process.
  EXPECT_EXIT(
      {
        std::atexit([] {
          // It fails once OPENSSL_cleanup has run (OPENSSL_init_crypto(3)).
          std::_Exit(OPENSSL_init_crypto(0, nullptr) == 1 ? 0 : 3);
        });
        HealthServer server(Load(ServerFiles()));
        if (!server.Check(Load(ClientFiles("ca"))).ok()) std::_Exit(4);
        std::exit(0);  // With the server's threads still running.
      },
      ::testing::ExitedWithCode(0), "");
}

TEST_F(SecurityTest, MutualTlsRefusesClientsWithoutATrustedCertificate) {
  SecurityFiles files = ServerFiles();
  files.tls_client_ca = certs_.pem("ca");
  HealthServer server(Load(files));
  EXPECT_TRUE(server.Check(Load(ClientFiles("ca", "client"))).ok());
  EXPECT_FALSE(server.Check(Load(ClientFiles("ca"))).ok())
      << "a client without a certificate got in";
  EXPECT_FALSE(server.Check(Load(ClientFiles("ca", "stranger"))).ok())
      << "a certificate of another CA got in";
}

// What `shrinkrl train --secure` writes serves both sides of mutual TLS,
// and only its owner can read it.
TEST_F(SecurityTest, LoopbackCredentialsServeBothSidesAndArePrivate) {
  const std::string dir = certs_.dir() + "/tls";
  absl::StatusOr<SecurityFiles> files = WriteLoopbackCredentials(dir);
  ASSERT_TRUE(files.ok()) << files.status();
  const Security security = Load(*files);
  EXPECT_EQ(security.token.size(), 64u);
  EXPECT_EQ(Describe(security), "mutual TLS, token");
  HealthServer server(security);
  EXPECT_TRUE(server.Check(security).ok());
  EXPECT_FALSE(server.Check(Load(ClientFiles("ca", "client"))).ok());
  struct stat st;
  ASSERT_EQ(stat(dir.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  for (const std::string& f : {files->tls_cert, files->tls_key, files->tls_ca,
                               files->auth_token_file}) {
    ASSERT_EQ(stat(f.c_str(), &st), 0) << f;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << f;
  }
  // Written again at the next start: a fresh CA and token.
  absl::StatusOr<SecurityFiles> again = WriteLoopbackCredentials(dir);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_NE(Load(*again).token, security.token);
}

// `shrinkrl credentials --host NAME` (a Kubernetes Service name): a client
// that expects that name accepts the certificate, one that expects another
// does not; a name that is neither an address nor a host name is refused
// before anything is written.
TEST_F(SecurityTest, ExtraCredentialNamesAreInTheCertificate) {
  const std::string dir = certs_.dir() + "/k8s";
  absl::StatusOr<SecurityFiles> files =
      WriteLoopbackCredentials(dir, {"shrinkrl-learner", "10.1.2.3"});
  ASSERT_TRUE(files.ok()) << files.status();
  HealthServer server(Load(*files));
  SecurityFiles client = *files;
  client.tls_server_name = "shrinkrl-learner";
  EXPECT_TRUE(server.Check(Load(client)).ok());
  client.tls_server_name = "shrinkrl-model-server";
  EXPECT_FALSE(server.Check(Load(client)).ok());

  const std::string bad = certs_.dir() + "/bad";
  absl::StatusOr<SecurityFiles> refused =
      WriteLoopbackCredentials(bad, {"not a host"});
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.status().message(), HasSubstr("'not a host'"));
  EXPECT_FALSE(std::filesystem::exists(bad));
}

TEST(InsecureExposureTest, PlaintextBeyondLoopbackIsNamedWithWhatIsMissing) {
  Security none;
  EXPECT_EQ(InsecureExposure("127.0.0.1:50051", none), "");
  EXPECT_EQ(InsecureExposure("127.3.4.5:50051", none), "");
  EXPECT_EQ(InsecureExposure("[::1]:50051", none), "");
  EXPECT_EQ(InsecureExposure("localhost:50051", none), "");
  const std::string risk = InsecureExposure("0.0.0.0:50051", none);
  EXPECT_THAT(risk, HasSubstr("--listen '0.0.0.0:50051' is reachable"));
  EXPECT_THAT(risk, HasSubstr("no TLS (--tls-cert/--tls-key) and no token"
                              " (--auth-token-file)"));
  Security tls;
  tls.cert_pem = "x";
  EXPECT_THAT(InsecureExposure("[::]:1", tls), HasSubstr("--auth-token-file"));
  tls.token = "0123456789abcdef";
  EXPECT_EQ(InsecureExposure("10.1.2.3:1", tls), "");
}

TEST(InsecureExposureTest, RefuseInsecureNeverBinds) {
  Security security;
  security.refuse_insecure = true;
  absl::StatusOr<StartedServer> s = StartServer("0.0.0.0:0", {}, security);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(s.status().message()),
              HasSubstr("refused (--refuse-insecure)"));
}

}  // namespace
}  // namespace shrinkrl::rpc
