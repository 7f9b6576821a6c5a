#include "common/adam.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl {

Adam::Adam(int dim, AdamOptions options)
    : options_(options),
      m_(Eigen::VectorXd::Zero(dim)),
      v_(Eigen::VectorXd::Zero(dim)) {}

template <typename Param, typename Grad>
void Adam::StepImpl(Param* params, const Grad* grad, int n) {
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
  const double lr = options_.learning_rate, eps = options_.epsilon;
  // Three vectorized passes over maps, no temporaries (the moments stay in
  // double, as checkpointed).
  const auto g =
      scale * Eigen::Map<const Eigen::Array<Grad, Eigen::Dynamic, 1>>(grad, n)
                  .template cast<double>();
  m_.array() = b1 * m_.array() + (1.0 - b1) * g;
  v_.array() = b2 * v_.array() + (1.0 - b2) * g.square();
  // lr m_hat / (sqrt(v_hat) + eps), with the bias corrections as factors
  // (one division per element, not three).
  const double step = lr / correction1, v_factor = 1.0 / correction2;
  Eigen::Map<Eigen::Array<Param, Eigen::Dynamic, 1>>(params, n) -=
      (step * m_.array() / ((v_factor * v_.array()).sqrt() + eps))
          .template cast<Param>();
}

template <typename Scalar>
void Adam::Step(Eigen::Ref<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> params,
                const Eigen::VectorXd& grad) {
  SHRINKRL_CHECK(params.size() == grad.size(), "Adam dimension mismatch");
  StepImpl(params.data(), grad.data(), static_cast<int>(params.size()));
}

void Adam::Step(Eigen::Ref<Eigen::VectorXf> params,
                const Eigen::Ref<const Eigen::VectorXf>& grad) {
  SHRINKRL_CHECK(params.size() == grad.size(), "Adam dimension mismatch");
  StepImpl(params.data(), grad.data(), static_cast<int>(params.size()));
}

template void Adam::Step<float>(Eigen::Ref<Eigen::VectorXf>,
                                const Eigen::VectorXd&);
template void Adam::Step<double>(Eigen::Ref<Eigen::VectorXd>,
                                 const Eigen::VectorXd&);

proto::AdamState Adam::ToProto(const std::string& name) const {
  proto::AdamState state;
  state.set_step(t_);
  for (auto [tensor, values, suffix] :
       {std::tuple{state.mutable_m(), &m_, "/m"},
        std::tuple{state.mutable_v(), &v_, "/v"}}) {
    tensor->set_name(name + suffix);
    tensor->add_shape(values->size());
    tensor->mutable_values()->Assign(values->data(),
                                     values->data() + values->size());
  }
  return state;
}

absl::Status Adam::FromProto(const proto::AdamState& state) {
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
  m_ = Eigen::Map<const Eigen::VectorXd>(state.m().values().data(), dim());
  v_ = Eigen::Map<const Eigen::VectorXd>(state.v().values().data(), dim());
  return absl::OkStatus();
}

}  // namespace shrinkrl
