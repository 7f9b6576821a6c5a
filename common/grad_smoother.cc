#include "common/grad_smoother.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl {
namespace {

// Serialized layout (raw bytes): tag, dim, count (uint64 each), weight_sum,
// oldest_weight, then dim doubles of the numerator.
constexpr uint64_t kTag = 0x31534D5347524453ull;  // "SDRGSMS1"
constexpr size_t kHeaderSize = 3 * sizeof(uint64_t) + 2 * sizeof(double);

}  // namespace

GradientSmoother::GradientSmoother(int dim) {
  SHRINKRL_CHECK(dim >= 0, "dim must be >= 0");
  numerator_ = Eigen::VectorXd::Zero(dim);
}

void GradientSmoother::Add(const Eigen::VectorXd& g, double decay) {
  SHRINKRL_CHECK(g.size() == numerator_.size(), "gradient size != dim");
  SHRINKRL_CHECK(std::isfinite(decay) && decay >= 0.0 && decay <= 1.0,
                 "decay must be in [0, 1]");
  if (count_ == 0) {
    numerator_ = g;
    weight_sum_ = 1.0;
    oldest_weight_ = 1.0;
  } else {
    numerator_ = decay * numerator_ + g;
    weight_sum_ = decay * weight_sum_ + 1.0;
    oldest_weight_ *= decay;
  }
  ++count_;
}

void GradientSmoother::Clear() {
  numerator_.setZero();
  weight_sum_ = 0.0;
  oldest_weight_ = 0.0;
  count_ = 0;
}

Eigen::VectorXd GradientSmoother::Target() const {
  SHRINKRL_CHECK(!empty(), "Target() of an empty GradientSmoother");
  // weight_sum_ >= 1 (the newest entry), so the division is safe.
  return numerator_ / weight_sum_;
}

std::string GradientSmoother::Serialize() const {
  const uint64_t header[3] = {kTag, static_cast<uint64_t>(numerator_.size()),
                              static_cast<uint64_t>(count_)};
  const double weights[2] = {weight_sum_, oldest_weight_};
  std::string out(kHeaderSize + numerator_.size() * sizeof(double), '\0');
  char* p = out.data();
  std::memcpy(p, header, sizeof(header));
  std::memcpy(p + sizeof(header), weights, sizeof(weights));
  if (numerator_.size() > 0) {
    std::memcpy(p + kHeaderSize, numerator_.data(),
                numerator_.size() * sizeof(double));
  }
  return out;
}

absl::Status GradientSmoother::Deserialize(const std::string& bytes) {
  const size_t expected = kHeaderSize + numerator_.size() * sizeof(double);
  if (bytes.size() != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("gradient smoother state has ", bytes.size(),
                     " bytes; expected ", expected, " for dim ", dim()));
  }
  uint64_t header[3];
  double weights[2];
  std::memcpy(header, bytes.data(), sizeof(header));
  std::memcpy(weights, bytes.data() + sizeof(header), sizeof(weights));
  if (header[0] != kTag) {
    return absl::InvalidArgumentError(
        "gradient smoother state has a bad tag (not a smoother state)");
  }
  if (header[1] != static_cast<uint64_t>(numerator_.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("gradient smoother state is for dim ", header[1],
                     "; this smoother has dim ", dim()));
  }
  const uint64_t count = header[2];
  const double weight_sum = weights[0], oldest = weights[1];
  // Empty: both weights 0. Non-empty: the newest entry alone gives sum >= 1,
  // and the oldest weight is a product of decays in [0, 1].
  const bool consistent =
      count == 0 ? weight_sum == 0.0 && oldest == 0.0
                 : count <= static_cast<uint64_t>(INT32_MAX) &&
                       std::isfinite(weight_sum) && weight_sum >= 1.0 &&
                       weight_sum <= static_cast<double>(count) &&
                       oldest >= 0.0 && oldest <= 1.0;
  if (!consistent) {
    return absl::InvalidArgumentError(absl::StrCat(
        "gradient smoother state is inconsistent (count ", count,
        ", weight sum ", weight_sum, ", oldest weight ", oldest, ")"));
  }
  Eigen::VectorXd numerator(numerator_.size());
  if (numerator.size() > 0) {
    std::memcpy(numerator.data(), bytes.data() + kHeaderSize,
                numerator.size() * sizeof(double));
  }
  if (count == 0 && !numerator.isZero(0.0)) {
    return absl::InvalidArgumentError(
        "gradient smoother state is empty but has a non-zero numerator");
  }
  numerator_ = std::move(numerator);
  weight_sum_ = weight_sum;
  oldest_weight_ = oldest;
  count_ = static_cast<int64_t>(count);
  return absl::OkStatus();
}

}  // namespace shrinkrl
