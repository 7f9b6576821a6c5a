#include "common/normalizer.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl {

RunningNormalizer::RunningNormalizer(int dim, double clip, double epsilon)
    : clip_(clip),
      epsilon_(epsilon),
      mean_(Eigen::VectorXd::Zero(dim)),
      m2_(Eigen::VectorXd::Zero(dim)) {}

Eigen::VectorXd RunningNormalizer::variance() const {
  if (count_ <= 0.0) return Eigen::VectorXd::Ones(dim());
  return m2_ / count_;
}

void RunningNormalizer::AddMoments(double count, const Eigen::VectorXd& mean,
                                   const Eigen::VectorXd& m2) {
  if (count <= 0.0) return;
  const double total = count_ + count;
  const Eigen::VectorXd delta = mean - mean_;
  mean_ += delta * (count / total);
  m2_ += m2 + delta.cwiseAbs2() * (count_ * count / total);
  count_ = total;
}

void RunningNormalizer::Update(std::span<const double> batch) {
  const int d = dim();
  SHRINKRL_CHECK(batch.size() % d == 0, "batch is not whole rows");
  const int n = static_cast<int>(batch.size() / d);
  if (n == 0) return;
  Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                 Eigen::RowMajor>>
      rows(batch.data(), n, d);
  const Eigen::VectorXd mean = rows.colwise().mean().transpose();
  const Eigen::VectorXd m2 =
      (rows.rowwise() - mean.transpose()).array().square().colwise().sum();
  AddMoments(n, mean, m2);
}

void RunningNormalizer::Merge(const RunningNormalizer& other) {
  SHRINKRL_CHECK(other.dim() == dim(), "normalizer dimension mismatch");
  AddMoments(other.count_, other.mean_, other.m2_);
}

template <typename Scalar>
void RunningNormalizer::Normalize(std::span<Scalar> rows) const {
  const int d = dim();
  SHRINKRL_CHECK(rows.size() % d == 0, "rows are not whole");
  if (count_ <= 0.0) return;
  const Eigen::VectorXd inv_std =
      (variance().array() + epsilon_).sqrt().inverse();
  for (size_t i = 0; i < rows.size(); ++i) {
    const int j = static_cast<int>(i % d);
    const double z = (static_cast<double>(rows[i]) - mean_(j)) * inv_std(j);
    rows[i] = static_cast<Scalar>(std::clamp(z, -clip_, clip_));
  }
}

template void RunningNormalizer::Normalize<float>(std::span<float>) const;
template void RunningNormalizer::Normalize<double>(std::span<double>) const;

proto::NormalizerState RunningNormalizer::ToProto() const {
  proto::NormalizerState state;
  state.set_count(count_);
  state.mutable_mean()->Assign(mean_.data(), mean_.data() + mean_.size());
  state.mutable_m2()->Assign(m2_.data(), m2_.data() + m2_.size());
  return state;
}

absl::Status RunningNormalizer::FromProto(const proto::NormalizerState& state) {
  if (state.mean_size() != dim() || state.m2_size() != dim()) {
    return absl::InvalidArgumentError(
        absl::StrCat("normalizer state has dimension ", state.mean_size(), "/",
                     state.m2_size(), ", expected ", dim()));
  }
  if (!(state.count() >= 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("normalizer state has count ", state.count()));
  }
  count_ = state.count();
  mean_ = Eigen::Map<const Eigen::VectorXd>(state.mean().data(), dim());
  m2_ = Eigen::Map<const Eigen::VectorXd>(state.m2().data(), dim());
  return absl::OkStatus();
}

}  // namespace shrinkrl
