#include "common/rpc/security.h"

#include <arpa/inet.h>
#include <openssl/bn.h>
#include <openssl/crypto.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/file_util.h"
#include "common/rpc/rpc.h"
#include "common/status_macros.h"

namespace shrinkrl::rpc {
namespace {

constexpr char kAuthHeader[] = "authorization";
constexpr char kBearer[] = "Bearer ";

// OpenSSL frees its global state (providers, cipher caches, each thread's
// random generator) in an exit handler unless told otherwise, and exit()
// does not wait for gRPC's threads, which can still be in a TLS handshake:
// they could run on freed state, and one that ends afterwards leaks its
// generator (LeakSanitizer saw that at the end of a SecurityTest). The
// first initialization decides, so this asks before main, before gRPC or
// this file use OpenSSL: its state lives until the process ends.
const bool kOpenSslKeptUntilExit =
    OPENSSL_init_crypto(OPENSSL_INIT_NO_ATEXIT, nullptr) == 1;

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Cert = std::unique_ptr<X509, X509Free>;
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;

// Puts the bearer header into every call's initial metadata.
class BearerInterceptor : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string* header) : header_(header) {}
  void Intercept(
      grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::
                PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({kAuthHeader, *header_});
    }
    methods->Proceed();
  }

 private:
  const std::string* header_;  // Owned by the factory (the channel's).
};

class BearerInterceptorFactory
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerInterceptorFactory(std::string header)
      : header_(std::move(header)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new BearerInterceptor(&header_);
  }

 private:
  const std::string header_;
};

// OpenSSL's reason for the last failure, and clears its error queue.
std::string OpenSslError() {
  std::vector<std::string> reasons;
  while (const unsigned long e = ERR_get_error()) {
    const char* reason = ERR_reason_error_string(e);
    reasons.push_back(reason != nullptr ? reason : "unknown error");
  }
  return reasons.empty() ? "no detail" : absl::StrJoin(reasons, "; ");
}

Bio ReadBio(const std::string& pem) {
  return Bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
}

// Refuses to ask for a pass phrase: keys must be unencrypted.
int NoPassword(char*, int, int, void*) { return 0; }

absl::Status Bad(const std::string& flag, const std::string& path,
                 const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat(flag, " '", path, "': ", why));
}

absl::StatusOr<std::string> ReadFlagFile(const std::string& flag,
                                         const std::string& path) {
  absl::StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return Bad(flag, path, std::string(text.status().message()));
  return text;
}

// The certificates of a PEM file (at least one).
absl::StatusOr<std::vector<Cert>> ParseCerts(const std::string& flag,
                                             const std::string& path,
                                             const std::string& pem) {
  Bio bio = ReadBio(pem);
  std::vector<Cert> certs;
  while (X509* x = PEM_read_bio_X509(bio.get(), nullptr, NoPassword, nullptr)) {
    certs.emplace_back(x);
  }
  ERR_clear_error();  // The end of the file reads as an error.
  if (certs.empty()) {
    return Bad(flag, path,
               "no PEM certificate in it (expected -----BEGIN "
               "CERTIFICATE-----)");
  }
  return certs;
}

absl::StatusOr<std::string> LoadCerts(const std::string& flag,
                                      const std::string& path) {
  ASSIGN_OR_RETURN(std::string pem, ReadFlagFile(flag, path));
  RETURN_IF_ERROR(ParseCerts(flag, path, pem).status());
  return pem;
}

// A bearer token goes into an HTTP/2 header: printable ASCII, no spaces.
absl::StatusOr<std::string> LoadToken(const std::string& path) {
  constexpr char kFlag[] = "--auth-token-file";
  ASSIGN_OR_RETURN(std::string text, ReadFlagFile(kFlag, path));
  const std::string token(absl::StripTrailingAsciiWhitespace(text));
  if (token.size() < 16 || token.size() > 4096) {
    return Bad(kFlag, path,
               absl::StrCat("the token has ", token.size(),
                            " characters; expected one line of 16 to 4096"));
  }
  for (const char c : token) {
    if (c <= ' ' || c > '~') {
      return Bad(kFlag, path,
                 "the token must be one line of printable characters "
                 "without spaces");
    }
  }
  return token;
}

// True when the times of the comparison depend on the lengths only.
bool SameSecret(std::string_view given, std::string_view expected) {
  unsigned char diff = given.size() == expected.size() ? 0 : 1;
  for (size_t i = 0; i < expected.size(); ++i) {
    diff |= static_cast<unsigned char>((i < given.size() ? given[i] : 0) ^
                                       expected[i]);
  }
  return diff == 0;
}

bool IsLoopbackHost(std::string host) {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  if (host == "localhost") return true;
  in_addr v4;
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6;
  return inet_pton(AF_INET6, host.c_str(), &v6) == 1 &&
         IN6_IS_ADDR_LOOPBACK(&v6);
}

// Adds the extension `nid` = `value` (OpenSSL's config syntax) to `cert`,
// issued by `issuer`.
absl::Status AddExtension(X509* cert, X509* issuer, int nid,
                          const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (ext == nullptr || X509_add_ext(cert, ext, -1) != 1) {
    X509_EXTENSION_free(ext);
    return absl::InternalError(absl::StrCat("cannot add certificate extension ",
                                            value, ": ", OpenSslError()));
  }
  X509_EXTENSION_free(ext);
  return absl::OkStatus();
}

// A certificate for `key` named `cn`, valid from an hour ago for 30 days,
// signed by `issuer_key` (self-signed when `issuer` is null). A leaf
// certificate holds the subjectAltName `alt_names` (OpenSSL's syntax).
absl::StatusOr<Cert> MakeCert(EVP_PKEY* key, const char* cn, X509* issuer,
                              EVP_PKEY* issuer_key, bool ca,
                              const std::string& alt_names = "") {
  Cert cert(X509_new());
  BIGNUM* serial = BN_new();
  bool ok =
      cert != nullptr && serial != nullptr &&
      X509_set_version(cert.get(), 2) == 1 &&
      BN_rand(serial, 127, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY) == 1 &&
      BN_to_ASN1_INTEGER(serial, X509_get_serialNumber(cert.get())) !=
          nullptr &&
      X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600) != nullptr &&
      X509_gmtime_adj(X509_getm_notAfter(cert.get()), 30L * 86400) != nullptr &&
      X509_set_pubkey(cert.get(), key) == 1;
  BN_free(serial);
  X509_NAME* name = ok ? X509_get_subject_name(cert.get()) : nullptr;
  ok = ok && X509_NAME_add_entry_by_txt(
                 name, "CN", MBSTRING_ASC,
                 reinterpret_cast<const unsigned char*>(cn), -1, -1, 0) == 1;
  X509* signer = issuer != nullptr ? issuer : cert.get();
  ok = ok && X509_set_issuer_name(cert.get(), X509_get_subject_name(signer));
  if (!ok) {
    return absl::InternalError(
        absl::StrCat("cannot make a certificate: ", OpenSslError()));
  }
  if (ca) {
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_basic_constraints,
                                 "critical,CA:TRUE,pathlen:0"));
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_key_usage,
                                 "critical,keyCertSign,cRLSign"));
    RETURN_IF_ERROR(
        AddExtension(cert.get(), signer, NID_subject_key_identifier, "hash"));
  } else {
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_basic_constraints,
                                 "critical,CA:FALSE"));
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_key_usage,
                                 "critical,digitalSignature"));
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_ext_key_usage,
                                 "serverAuth,clientAuth"));
    RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_subject_alt_name,
                                 alt_names.c_str()));
    RETURN_IF_ERROR(AddExtension(cert.get(), signer,
                                 NID_authority_key_identifier, "keyid"));
  }
  if (X509_sign(cert.get(), issuer_key != nullptr ? issuer_key : key,
                EVP_sha256()) == 0) {
    return absl::InternalError(
        absl::StrCat("cannot sign a certificate: ", OpenSslError()));
  }
  return cert;
}

absl::StatusOr<Key> MakeKey() {
  Key key(EVP_EC_gen("P-256"));
  if (key == nullptr) {
    return absl::InternalError(
        absl::StrCat("cannot make a P-256 key: ", OpenSslError()));
  }
  return key;
}

// The PEM text that `write` puts into a memory BIO.
template <typename Write>
absl::StatusOr<std::string> ToPem(Write write) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (bio == nullptr || write(bio.get()) != 1) {
    return absl::InternalError(
        absl::StrCat("cannot write PEM: ", OpenSslError()));
  }
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

}  // namespace

absl::StatusOr<Security> LoadSecurity(const SecurityFiles& files) {
  Security s;
  s.refuse_insecure = files.refuse_insecure;
  if (files.tls_cert.empty() != files.tls_key.empty()) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key go together: give both or neither");
  }
  if (!files.tls_cert.empty()) {
    ASSIGN_OR_RETURN(s.cert_pem, ReadFlagFile("--tls-cert", files.tls_cert));
    ASSIGN_OR_RETURN(std::vector<Cert> chain,
                     ParseCerts("--tls-cert", files.tls_cert, s.cert_pem));
    ASSIGN_OR_RETURN(s.key_pem, ReadFlagFile("--tls-key", files.tls_key));
    Bio bio = ReadBio(s.key_pem);
    Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, NoPassword, nullptr));
    if (key == nullptr) {
      return Bad("--tls-key", files.tls_key,
                 absl::StrCat("not an unencrypted PEM private key (",
                              OpenSslError(), ")"));
    }
    if (X509_check_private_key(chain.front().get(), key.get()) != 1) {
      ERR_clear_error();
      return Bad("--tls-key", files.tls_key,
                 absl::StrCat("not the key of the certificate in --tls-cert '",
                              files.tls_cert, "'"));
    }
  }
  if (!files.tls_ca.empty()) {
    ASSIGN_OR_RETURN(s.ca_pem, LoadCerts("--tls-ca", files.tls_ca));
  }
  if (!files.tls_client_ca.empty()) {
    if (files.tls_cert.empty()) {
      return absl::InvalidArgumentError(
          "--tls-client-ca (mutual TLS) needs the server's own --tls-cert and "
          "--tls-key");
    }
    ASSIGN_OR_RETURN(s.client_ca_pem,
                     LoadCerts("--tls-client-ca", files.tls_client_ca));
  }
  if (!files.tls_server_name.empty() && files.tls_ca.empty()) {
    return absl::InvalidArgumentError(
        "--tls-server-name applies to TLS connections: give --tls-ca too");
  }
  s.server_name = files.tls_server_name;
  if (!files.auth_token_file.empty()) {
    ASSIGN_OR_RETURN(s.token, LoadToken(files.auth_token_file));
  }
  return s;
}

std::string Describe(const Security& security) {
  return absl::StrCat(!security.server_tls()           ? "plaintext"
                      : security.client_ca_pem.empty() ? "TLS"
                                                       : "mutual TLS",
                      security.token.empty() ? ", no token" : ", token");
}

std::shared_ptr<grpc::ServerCredentials> ServerCredentialsFor(
    const Security& security) {
  if (!security.server_tls()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options(
      security.client_ca_pem.empty()
          ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
          : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  options.pem_root_certs = security.client_ca_pem;
  options.pem_key_cert_pairs.push_back({security.key_pem, security.cert_pem});
  return grpc::SslServerCredentials(options);
}

std::shared_ptr<grpc::ChannelCredentials> ChannelCredentialsFor(
    const Security& security, grpc::ChannelArguments* args) {
  if (!security.client_tls()) return grpc::InsecureChannelCredentials();
  if (!security.server_name.empty()) {
    args->SetSslTargetNameOverride(security.server_name);
  }
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = security.ca_pem;
  options.pem_private_key = security.key_pem;
  options.pem_cert_chain = security.cert_pem;
  return grpc::SslCredentials(options);
}

std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>
TokenInterceptorFactory(const std::string& token) {
  return std::make_unique<BearerInterceptorFactory>(
      absl::StrCat(kBearer, token));
}

grpc::Status Authorize(const grpc::CallbackServerContext& context,
                       const std::string& token) {
  if (token.empty()) return grpc::Status::OK;
  const std::string expected = absl::StrCat(kBearer, token);
  const auto& metadata = context.client_metadata();
  const auto [begin, end] = metadata.equal_range(kAuthHeader);
  // Exactly one header, so that the answer does not depend on which of
  // several a proxy forwards.
  if (begin != end && std::next(begin) == end &&
      SameSecret(std::string_view(begin->second.data(), begin->second.size()),
                 expected)) {
    return grpc::Status::OK;
  }
  static std::atomic<int64_t> refused{0};
  const int64_t n = ++refused;
  bool power_of_ten = true;
  for (int64_t m = n; m > 1; m /= 10)
    power_of_ten = power_of_ten && m % 10 == 0;
  if (power_of_ten) {
    Log("refused a call without the right token from %s (%d so far)",
        context.peer(), n);
  }
  return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                      "this server needs the run's token (--auth-token-file)");
}

std::string InsecureExposure(const std::string& listen,
                             const Security& security) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  if (IsLoopbackHost(host)) return "";
  std::vector<std::string> missing;
  if (!security.server_tls()) missing.push_back("TLS (--tls-cert/--tls-key)");
  if (security.token.empty()) missing.push_back("token (--auth-token-file)");
  if (missing.empty()) return "";
  return absl::StrCat(
      "--listen '", listen, "' is reachable from other machines and has no ",
      absl::StrJoin(missing, " and no "),
      ": any peer that reaches the port can send it training data, read what "
      "it serves, and stall or end the run (see docs/deploy.md, Security)");
}

namespace {

// "IP:..." for an IPv4 or IPv6 address, "DNS:..." for a host name (letters,
// digits, '-' and '.', at most 253 characters); an error naming `name`
// otherwise.
absl::StatusOr<std::string> AltName(const std::string& name) {
  unsigned char address[sizeof(in6_addr)];
  if (inet_pton(AF_INET, name.c_str(), address) == 1 ||
      inet_pton(AF_INET6, name.c_str(), address) == 1) {
    return "IP:" + name;
  }
  const bool dns = !name.empty() && name.size() <= 253 && name.front() != '-' &&
                   name.front() != '.' && name.back() != '.' &&
                   std::all_of(name.begin(), name.end(), [](char c) {
                     return absl::ascii_isalnum(c) || c == '-' || c == '.';
                   });
  if (!dns) {
    return absl::InvalidArgumentError(absl::StrCat(
        "'", name, "' is neither an IP address nor a DNS host name"));
  }
  return "DNS:" + name;
}

}  // namespace

absl::StatusOr<SecurityFiles> WriteLoopbackCredentials(
    const std::string& dir, const std::vector<std::string>& extra_names) {
  std::string alt_names = "IP:127.0.0.1,IP:::1,DNS:localhost";
  for (const std::string& name : extra_names) {
    ASSIGN_OR_RETURN(const std::string alt, AltName(name));
    absl::StrAppend(&alt_names, ",", alt);
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || ::chmod(dir.c_str(), 0700) != 0) {
    return absl::InternalError(
        absl::StrCat("cannot create '", dir, "' (mode 0700): ",
                     ec ? ec.message() : std::string(std::strerror(errno))));
  }
  ASSIGN_OR_RETURN(Key ca_key, MakeKey());
  ASSIGN_OR_RETURN(Cert ca, MakeCert(ca_key.get(), "shrinkrl throwaway CA",
                                     nullptr, nullptr, true));
  ASSIGN_OR_RETURN(Key key, MakeKey());
  ASSIGN_OR_RETURN(Cert cert, MakeCert(key.get(), "shrinkrl loopback", ca.get(),
                                       ca_key.get(), false, alt_names));
  unsigned char random[32];
  if (RAND_bytes(random, sizeof(random)) != 1) {
    return absl::InternalError(
        absl::StrCat("cannot draw a token: ", OpenSslError()));
  }
  const std::string token = absl::BytesToHexString(
      absl::string_view(reinterpret_cast<const char*>(random), sizeof(random)));

  SecurityFiles files;
  files.tls_cert = dir + "/cert.pem";
  files.tls_key = dir + "/key.pem";
  files.tls_ca = files.tls_client_ca = dir + "/ca.pem";
  files.auth_token_file = dir + "/token";
  ASSIGN_OR_RETURN(const std::string ca_pem, ToPem([&](BIO* b) {
                     return PEM_write_bio_X509(b, ca.get());
                   }));
  ASSIGN_OR_RETURN(const std::string cert_pem, ToPem([&](BIO* b) {
                     return PEM_write_bio_X509(b, cert.get());
                   }));
  ASSIGN_OR_RETURN(const std::string key_pem, ToPem([&](BIO* b) {
                     return PEM_write_bio_PrivateKey(
                         b, key.get(), nullptr, nullptr, 0, nullptr, nullptr);
                   }));
  // WriteFileAtomically's temporary file is created 0600 (mkstemp) and
  // renamed, so no reader ever sees a wider mode.
  RETURN_IF_ERROR(WriteFileAtomically(files.tls_ca, ca_pem));
  RETURN_IF_ERROR(WriteFileAtomically(files.tls_cert, cert_pem));
  RETURN_IF_ERROR(WriteFileAtomically(files.tls_key, key_pem));
  RETURN_IF_ERROR(WriteFileAtomically(files.auth_token_file, token + "\n"));
  return files;
}

}  // namespace shrinkrl::rpc
