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
  proto::SmootherState state;
  state.set_count(
      static_cast<int64_t>(std::min<uint64_t>(header[2], uint64_t{INT64_MAX})));
  state.set_weight_sum(weights[0]);
  state.set_oldest_weight(weights[1]);
  state.mutable_numerator()->Resize(static_cast<int>(numerator_.size()), 0.0);
  if (numerator_.size() > 0) {
    std::memcpy(state.mutable_numerator()->mutable_data(),
                bytes.data() + kHeaderSize, numerator_.size() * sizeof(double));
  }
  return FromProto(state);
}

proto::SmootherState GradientSmoother::ToProto() const {
  proto::SmootherState state;
  state.set_count(count_);
  state.set_weight_sum(weight_sum_);
  state.set_oldest_weight(oldest_weight_);
  state.mutable_numerator()->Add(numerator_.data(),
                                 numerator_.data() + numerator_.size());
  return state;
}

absl::Status GradientSmoother::FromProto(const proto::SmootherState& state) {
  if (state.numerator_size() != numerator_.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "gradient smoother state is for dim ", state.numerator_size(),
        "; this smoother has dim ", dim()));
  }
  const int64_t count = state.count();
  const double weight_sum = state.weight_sum(), oldest = state.oldest_weight();
  // Empty: both weights 0. Non-empty: the newest entry alone gives sum >= 1,
  // and the oldest weight is a product of decays in [0, 1].
  const bool consistent =
      count == 0
          ? weight_sum == 0.0 && oldest == 0.0
          : count > 0 && count <= INT32_MAX && std::isfinite(weight_sum) &&
                weight_sum >= 1.0 && weight_sum <= static_cast<double>(count) &&
                oldest >= 0.0 && oldest <= 1.0;
  if (!consistent) {
    return absl::InvalidArgumentError(absl::StrCat(
        "gradient smoother state is inconsistent (count ", count,
        ", weight sum ", weight_sum, ", oldest weight ", oldest, ")"));
  }
  const Eigen::Map<const Eigen::VectorXd> numerator(state.numerator().data(),
                                                    state.numerator_size());
  if (count == 0 && !numerator.isZero(0.0)) {
    return absl::InvalidArgumentError(
        "gradient smoother state is empty but has a non-zero numerator");
  }
  numerator_ = numerator;
  weight_sum_ = weight_sum;
  oldest_weight_ = oldest;
  count_ = count;
  return absl::OkStatus();
}

}  // namespace shrinkrl
