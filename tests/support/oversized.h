// Messages at the transport's size limit (common/rpc/rpc.h kMaxMessageBytes),
// for the tests that send one just under and one just over it. Header-only:
// only the rpc tests, which link gRPC, include it.
#ifndef SHRINKRL_TESTS_SUPPORT_OVERSIZED_H_
#define SHRINKRL_TESTS_SUPPORT_OVERSIZED_H_

#include <grpcpp/grpcpp.h>

#include <cstddef>
#include <memory>
#include <string>

#include "common/check.h"

namespace shrinkrl::testing {

// Fills the string `*field` of `*message` with 'x' until the message
// serializes to exactly `bytes` bytes.
template <typename Message>
void PadToSize(Message* message, std::string* field, size_t bytes) {
  field->clear();
  const size_t base = message->ByteSizeLong();
  SHRINKRL_CHECK(bytes > base + 8, "the message is already too large");
  // The field's length prefix grows with it; settle it in a few rounds.
  field->assign(bytes - base, 'x');
  for (int round = 0; round < 4 && message->ByteSizeLong() != bytes; ++round) {
    const auto off = static_cast<std::ptrdiff_t>(message->ByteSizeLong()) -
                     static_cast<std::ptrdiff_t>(bytes);
    field->resize(
        static_cast<size_t>(static_cast<std::ptrdiff_t>(field->size()) - off));
  }
  SHRINKRL_CHECK(message->ByteSizeLong() == bytes, "cannot pad the message");
}

// A plaintext channel to `address` that sends messages of any size, so
// that the server's own receive limit is what a test meets.
inline std::shared_ptr<grpc::Channel> ChannelWithoutSendLimit(
    const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(),
                                   args);
}

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_OVERSIZED_H_
