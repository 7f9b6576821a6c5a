// A loopback HTTP client for tests of --metrics-listen: one request on a
// fresh connection, the whole answer read until the server closes. Plain
// blocking POSIX sockets with 10 s timeouts; safe from any thread.
#ifndef SHRINKRL_TESTS_SUPPORT_HTTP_CLIENT_H_
#define SHRINKRL_TESTS_SUPPORT_HTTP_CLIENT_H_

#include <string>

namespace shrinkrl::testing {

// Sends `request` as is to 127.0.0.1:port; what the server answered ("" when
// it could not connect).
std::string HttpExchange(int port, const std::string& request);
// GET `path` (HTTP/1.1, Host: localhost).
std::string HttpGet(int port, const std::string& path);
// The body of an answer (after the blank line), "" without one.
std::string HttpBody(const std::string& answer);

// A port p such that p .. p + count - 1 could all be bound on 127.0.0.1 a
// moment ago (for processes given fixed ports); 0 when none was found.
int FreeLoopbackPorts(int count);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_HTTP_CLIENT_H_
