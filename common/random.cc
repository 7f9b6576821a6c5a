#include "common/random.h"

#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace shrinkrl {
namespace {

uint64_t SplitMix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

// Serialized layout: 4 state words, seed, has_spare, spare (all raw bytes).
constexpr size_t kSerializedSize = 6 * sizeof(uint64_t) + sizeof(double);

}  // namespace

Rng::Rng(uint64_t seed) : seed_(seed) {
  uint64_t x = seed;
  for (auto& word : s_) word = SplitMix64(x);
}

uint64_t Rng::Next() {
  const uint64_t result = Rotl(s_[0] + s_[3], 23) + s_[0];
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

double Rng::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u, v, s;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

uint64_t Rng::UniformInt(uint64_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do {
    x = Next();
  } while (x >= limit);
  return x % n;
}

Rng Rng::Fork(uint64_t stream) const {
  uint64_t x = seed_ ^ (0xD1B54A32D192ED03ull * (stream + 1));
  return Rng(SplitMix64(x));
}

std::string Rng::Serialize() const {
  std::string out(kSerializedSize, '\0');
  char* p = out.data();
  std::memcpy(p, s_.data(), 4 * sizeof(uint64_t));
  std::memcpy(p + 32, &seed_, sizeof(uint64_t));
  const uint64_t spare_flag = has_spare_ ? 1 : 0;
  std::memcpy(p + 40, &spare_flag, sizeof(uint64_t));
  std::memcpy(p + 48, &spare_, sizeof(double));
  return out;
}

absl::Status Rng::Deserialize(const std::string& bytes) {
  if (bytes.size() != kSerializedSize) {
    return absl::InvalidArgumentError(absl::StrCat(
        "RNG state has ", bytes.size(), " bytes, expected ", kSerializedSize));
  }
  const char* p = bytes.data();
  std::memcpy(s_.data(), p, 4 * sizeof(uint64_t));
  std::memcpy(&seed_, p + 32, sizeof(uint64_t));
  uint64_t spare_flag;
  std::memcpy(&spare_flag, p + 40, sizeof(uint64_t));
  has_spare_ = spare_flag != 0;
  std::memcpy(&spare_, p + 48, sizeof(double));
  return absl::OkStatus();
}

proto::RngState Rng::ToProto() const {
  proto::RngState state;
  for (uint64_t word : s_) state.add_words(word);
  state.set_seed(seed_);
  state.set_has_spare(has_spare_);
  state.set_spare(spare_);
  return state;
}

absl::Status Rng::FromProto(const proto::RngState& state) {
  if (state.words_size() != static_cast<int>(s_.size())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "RNG state has ", state.words_size(), " words, expected ", s_.size()));
  }
  for (size_t i = 0; i < s_.size(); ++i) s_[i] = state.words(i);
  seed_ = state.seed();
  has_spare_ = state.has_spare();
  spare_ = state.spare();
  return absl::OkStatus();
}

}  // namespace shrinkrl
