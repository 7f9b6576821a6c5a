#include "common/adam.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl {

template <typename Moment>
BasicAdam<Moment>::BasicAdam(int dim, AdamOptions options)
    : options_(options),
      m_(MomentVector::Zero(dim)),
      v_(MomentVector::Zero(dim)) {}

template <typename Moment>
template <typename Param, typename Grad>
void BasicAdam<Moment>::StepImpl(Param* params, const Grad* grad, int n) {
  SHRINKRL_CHECK(n == dim(), "Adam dimension mismatch");
  double scale = 1.0;
  if (options_.max_grad_norm > 0.0) {
    double squares = 0.0;
    for (int i = 0; i < n; ++i) {
      squares += static_cast<double>(grad[i]) * static_cast<double>(grad[i]);
    }
    const double norm = std::sqrt(squares);
    if (norm > options_.max_grad_norm) scale = options_.max_grad_norm / norm;
  }
  ++t_;
  const double b1 = options_.beta1, b2 = options_.beta2;
  const double correction1 = 1.0 - std::pow(b1, static_cast<double>(t_));
  const double correction2 = 1.0 - std::pow(b2, static_cast<double>(t_));
  // lr m_hat / (sqrt(v_hat) + eps), with the bias corrections as factors
  // (one division per element, not three), in the moments' precision.
  // Blocks small enough for the first-level cache make the three
  // vectorized passes one pass over memory.
  const Moment s = static_cast<Moment>(scale);
  const Moment beta1 = static_cast<Moment>(b1), beta2 = static_cast<Moment>(b2);
  const Moment step = static_cast<Moment>(options_.learning_rate / correction1);
  const Moment v_factor = static_cast<Moment>(1.0 / correction2);
  const Moment eps = static_cast<Moment>(options_.epsilon);
  constexpr int kBlock = 1024;
  for (int begin = 0; begin < n; begin += kBlock) {
    const int len = std::min(kBlock, n - begin);
    using Array = Eigen::Array<Moment, Eigen::Dynamic, 1>;
    const auto g = s * Eigen::Map<const Eigen::Array<Grad, Eigen::Dynamic, 1>>(
                           grad + begin, len)
                           .template cast<Moment>();
    Eigen::Map<Array> m(m_.data() + begin, len), v(v_.data() + begin, len);
    m = beta1 * m + (Moment(1) - beta1) * g;
    v = beta2 * v + (Moment(1) - beta2) * g.square();
    Eigen::Map<Eigen::Array<Param, Eigen::Dynamic, 1>>(params + begin, len) -=
        (step * m / ((v_factor * v).sqrt() + eps)).template cast<Param>();
  }
}

template <typename Moment>
template <typename Scalar>
void BasicAdam<Moment>::Step(
    Eigen::Ref<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> params,
    const Eigen::VectorXd& grad) {
  SHRINKRL_CHECK(params.size() == grad.size(), "Adam dimension mismatch");
  StepImpl(params.data(), grad.data(), static_cast<int>(params.size()));
}

template <typename Moment>
void BasicAdam<Moment>::Step(Eigen::Ref<Eigen::VectorXf> params,
                             const Eigen::Ref<const Eigen::VectorXf>& grad) {
  SHRINKRL_CHECK(params.size() == grad.size(), "Adam dimension mismatch");
  StepImpl(params.data(), grad.data(), static_cast<int>(params.size()));
}

template <typename Moment>
proto::AdamState BasicAdam<Moment>::ToProto(const std::string& name) const {
  proto::AdamState state;
  state.set_step(t_);
  for (auto [tensor, values, suffix] :
       {std::tuple{state.mutable_m(), &m_, "/m"},
        std::tuple{state.mutable_v(), &v_, "/v"}}) {
    tensor->set_name(name + suffix);
    tensor->add_shape(values->size());
    tensor->mutable_values()->Assign(values->begin(), values->end());
  }
  return state;
}

template <typename Moment>
absl::Status BasicAdam<Moment>::FromProto(const proto::AdamState& state) {
  if (state.m().values_size() != dim() || state.v().values_size() != dim()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Adam state '", state.m().name(), "' has ",
                     state.m().values_size(), " entries, expected ", dim()));
  }
  if (state.step() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("Adam state has step ", state.step()));
  }
  t_ = state.step();
  m_ = Eigen::Map<const Eigen::VectorXd>(state.m().values().data(), dim())
           .template cast<Moment>();
  v_ = Eigen::Map<const Eigen::VectorXd>(state.v().values().data(), dim())
           .template cast<Moment>();
  return absl::OkStatus();
}

template <typename Moment>
bool BasicAdam<Moment>::SameState(const BasicAdam& other) const {
  const AdamOptions& a = options_;
  const AdamOptions& b = other.options_;
  return a.learning_rate == b.learning_rate && a.beta1 == b.beta1 &&
         a.beta2 == b.beta2 && a.epsilon == b.epsilon &&
         a.max_grad_norm == b.max_grad_norm && t_ == other.t_ &&
         m_.size() == other.m_.size() && m_ == other.m_ && v_ == other.v_;
}

template class BasicAdam<double>;
template class BasicAdam<float>;
template void BasicAdam<double>::Step<float>(Eigen::Ref<Eigen::VectorXf>,
                                             const Eigen::VectorXd&);
template void BasicAdam<double>::Step<double>(Eigen::Ref<Eigen::VectorXd>,
                                              const Eigen::VectorXd&);
template void BasicAdam<float>::Step<float>(Eigen::Ref<Eigen::VectorXf>,
                                            const Eigen::VectorXd&);
template void BasicAdam<float>::Step<double>(Eigen::Ref<Eigen::VectorXd>,
                                             const Eigen::VectorXd&);

}  // namespace shrinkrl
