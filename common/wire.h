// Conversions between the in-memory types and their wire messages
// (proto/messages.proto). Exact: doubles and floats round-trip bit for bit,
// so a chunk or policy that crossed the wire equals the one sent.
#ifndef SHRINKRL_COMMON_WIRE_H_
#define SHRINKRL_COMMON_WIRE_H_

#include "common/policy_snapshot.h"
#include "common/trajectory.h"
#include "proto/messages.pb.h"

namespace shrinkrl {

void ToProto(const TrajectoryChunk& chunk, proto::TrajectoryChunk* out);
// Copies the fields; sizes are checked by ValidateChunk, not here.
TrajectoryChunk FromProto(const proto::TrajectoryChunk& chunk);

void ToProto(const PolicySnapshot& snapshot, proto::Policy* out);
PolicySnapshot FromProto(const proto::Policy& policy);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_WIRE_H_
