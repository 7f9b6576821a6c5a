// Seeded, portable random numbers: xoshiro256++ with our own uniform and
// normal transforms, so a seed gives the same stream on every platform and
// standard library (std:: distributions are implementation-defined).
// An Rng is not thread-safe; give each thread/environment its own.
#ifndef SHRINKRL_COMMON_RANDOM_H_
#define SHRINKRL_COMMON_RANDOM_H_

#include <array>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  // Uniform 64-bit word.
  uint64_t Next();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (Marsaglia polar method, spare value cached).
  double Normal();
  // Uniform integer in [0, n), n > 0, without modulo bias.
  uint64_t UniformInt(uint64_t n);

  // An independent stream derived from this one's seed and `stream`
  // (e.g. one per environment), without advancing this generator.
  Rng Fork(uint64_t stream) const;

  // Exact state round-trip, for checkpoints.
  std::string Serialize() const;
  absl::Status Deserialize(const std::string& bytes);
  // The same state as a message; FromProto refuses one without four words.
  proto::RngState ToProto() const;
  absl::Status FromProto(const proto::RngState& state);

 private:
  std::array<uint64_t, 4> s_;
  uint64_t seed_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_RANDOM_H_
