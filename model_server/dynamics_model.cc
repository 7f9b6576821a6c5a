#include "model_server/dynamics_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <type_traits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/check.h"
#include "common/state_codec.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

// An input that hardly varies in the training data would be blown up by
// its tiny std when it does vary later; the floor bounds that.
constexpr double kInputStdFloor = 1e-3;
// Targets only weight the loss, so their floor merely avoids 0/0.
constexpr double kTargetStdFloor = 1e-6;
// Rows per block when evaluating a loss without the gradient.
constexpr int kLossBlockRows = 4096;

std::vector<int> Sizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> sizes{in};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(out);
  return sizes;
}

std::vector<int> InputIndices(int state_dim,
                              const std::vector<int>& translation_indices) {
  std::vector<int> indices;
  for (int i = 0; i < state_dim; ++i) {
    if (std::find(translation_indices.begin(), translation_indices.end(), i) ==
        translation_indices.end()) {
      indices.push_back(i);
    }
  }
  return indices;
}

void MeanStd(const RowMatrix<double>& rows, double floor, Eigen::VectorXd* mean,
             Eigen::VectorXd* std) {
  *mean = rows.colwise().mean().transpose();
  const Eigen::VectorXd var =
      (rows.rowwise() - mean->transpose()).array().square().colwise().mean();
  *std = var.array().sqrt().max(floor);
}

}  // namespace

template <typename Scalar>
DynamicsModel<Scalar>::DynamicsModel(
    int state_dim, int act_dim, const std::vector<int>& translation_indices,
    const DynamicsModelOptions& options)
    : state_dim_(state_dim),
      act_dim_(act_dim),
      gaussian_(options.gaussian),
      input_state_indices_(InputIndices(state_dim, translation_indices)),
      net_(Sizes(static_cast<int>(input_state_indices_.size()) + act_dim,
                 options.hidden, options.gaussian ? 2 * state_dim : state_dim),
           Activation::kRelu),
      adam_(net_.num_params(),
            AdamOptions{.learning_rate = options.learning_rate}),
      input_mean_(Eigen::VectorXd::Zero(net_.input_dim())),
      input_std_(Eigen::VectorXd::Ones(net_.input_dim())),
      target_mean_(Eigen::VectorXd::Zero(state_dim)),
      target_std_(Eigen::VectorXd::Ones(state_dim)) {
  for (int i : translation_indices) {
    SHRINKRL_CHECK(i >= 0 && i < state_dim, "translation index out of range");
  }
}

template <typename Scalar>
void DynamicsModel<Scalar>::Reset(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions,
    const Eigen::Ref<const DoubleMatrix>& next_states, Rng& rng) {
  const Eigen::Index n = states.rows();
  SHRINKRL_CHECK(n > 0 && actions.rows() == n && next_states.rows() == n,
                 "Reset needs matching, non-empty transition rows");
  DoubleMatrix raw_inputs(n, input_dim());
  const int k = static_cast<int>(input_state_indices_.size());
  for (int j = 0; j < k; ++j) {
    raw_inputs.col(j) = states.col(input_state_indices_[j]);
  }
  raw_inputs.rightCols(act_dim_) = actions;
  MeanStd(raw_inputs, kInputStdFloor, &input_mean_, &input_std_);
  const DoubleMatrix deltas = next_states - states;
  MeanStd(deltas, kTargetStdFloor, &target_mean_, &target_std_);
  net_.OrthogonalInit(rng, std::sqrt(2.0), 1.0);
  adam_ = BasicAdam<Scalar>(net_.num_params(), adam_.options());
}

template <typename Scalar>
void DynamicsModel<Scalar>::MakeInputs(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions, Matrix* inputs) const {
  SHRINKRL_CHECK(states.cols() == state_dim_ && actions.cols() == act_dim_ &&
                     states.rows() == actions.rows(),
                 "MakeInputs: shapes");
  const Eigen::Index n = states.rows();
  const int k = static_cast<int>(input_state_indices_.size());
  inputs->resize(n, input_dim());
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < k; ++j) {
      (*inputs)(i, j) = static_cast<Scalar>(
          (states(i, input_state_indices_[j]) - input_mean_(j)) /
          input_std_(j));
    }
    for (int j = 0; j < act_dim_; ++j) {
      (*inputs)(i, k + j) = static_cast<Scalar>(
          (actions(i, j) - input_mean_(k + j)) / input_std_(k + j));
    }
  }
}

template <typename Scalar>
void DynamicsModel<Scalar>::MakeTargets(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& next_states, Matrix* targets) const {
  SHRINKRL_CHECK(states.cols() == state_dim_ &&
                     next_states.cols() == state_dim_ &&
                     states.rows() == next_states.rows(),
                 "MakeTargets: shapes");
  const Eigen::Index n = states.rows();
  targets->resize(n, state_dim_);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < state_dim_; ++j) {
      (*targets)(i, j) = static_cast<Scalar>(
          (next_states(i, j) - states(i, j) - target_mean_(j)) /
          target_std_(j));
    }
  }
}

namespace {

double Softplus(double x) {
  return x > 0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
}
double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// The bounded log-variance of a raw head output, and d lv / d raw.
double BoundedLogVar(double raw, double* slope) {
  const double upper = kMaxLogVar - Softplus(kMaxLogVar - raw);
  if (slope != nullptr) {
    *slope = Sigmoid(kMaxLogVar - raw) * Sigmoid(upper - kMinLogVar);
  }
  return kMinLogVar + Softplus(upper - kMinLogVar);
}

// Sum over the rows and targets of ((mean - y)^2 exp(-lv) + lv) / 2 of the
// Gaussian head's `output` (means, then raw log-variances); with
// `grad_output`, d sum / d output there.
template <typename Scalar>
double GaussianNll(const RowMatrix<Scalar>& output,
                   const Eigen::Ref<const RowMatrix<Scalar>>& targets,
                   RowMatrix<Scalar>* grad_output) {
  const Eigen::Index d = targets.cols();
  if (grad_output != nullptr) grad_output->resize(output.rows(), 2 * d);
  double sum = 0.0;
  for (Eigen::Index i = 0; i < output.rows(); ++i) {
    for (Eigen::Index j = 0; j < d; ++j) {
      double slope = 0.0;
      const double lv = BoundedLogVar(static_cast<double>(output(i, d + j)),
                                      grad_output ? &slope : nullptr);
      const double err = static_cast<double>(output(i, j)) -
                         static_cast<double>(targets(i, j));
      const double precision = std::exp(-lv);
      sum += 0.5 * (err * err * precision + lv);
      if (grad_output != nullptr) {
        (*grad_output)(i, j) = static_cast<Scalar>(err * precision);
        (*grad_output)(i, d + j) =
            static_cast<Scalar>(0.5 * (1.0 - err * err * precision) * slope);
      }
    }
  }
  return sum;
}

}  // namespace

template <typename Scalar>
double DynamicsModel<Scalar>::LossAndGradient(
    const Eigen::Ref<const Matrix>& inputs,
    const Eigen::Ref<const Matrix>& targets, Workspace* ws) const {
  const Eigen::Index n = inputs.rows();
  SHRINKRL_CHECK(n > 0 && targets.rows() == n && targets.cols() == state_dim_,
                 "LossAndGradient: shapes");
  net_.Forward(inputs, &ws->mlp);
  const double count = static_cast<double>(n) * state_dim_;
  double loss = 0.0;
  if (gaussian_) {
    loss = GaussianNll<Scalar>(ws->mlp.output(), targets, &ws->grad_output) /
           count;
    ws->grad_output *= static_cast<Scalar>(1.0 / count);
  } else {
    ws->grad_output = ws->mlp.output() - targets;
    loss =
        ws->grad_output.array().square().template cast<double>().sum() / count;
    ws->grad_output *= static_cast<Scalar>(2.0 / count);
  }
  ws->grad.setZero(net_.num_params());
  net_.Backward(&ws->mlp, 0, static_cast<int>(n), ws->grad_output, ws->grad);
  return loss;
}

template <typename Scalar>
double DynamicsModel<Scalar>::Loss(const Eigen::Ref<const Matrix>& inputs,
                                   const Eigen::Ref<const Matrix>& targets,
                                   Workspace* ws) const {
  if (!gaussian_) return MeanSquaredError(inputs, targets, ws);
  const Eigen::Index n = inputs.rows();
  SHRINKRL_CHECK(n > 0 && targets.rows() == n && targets.cols() == state_dim_,
                 "Loss: shapes");
  double sum = 0.0;
  for (Eigen::Index begin = 0; begin < n; begin += kLossBlockRows) {
    const Eigen::Index rows = std::min<Eigen::Index>(kLossBlockRows, n - begin);
    net_.Forward(inputs.middleRows(begin, rows), &ws->mlp);
    sum += GaussianNll<Scalar>(ws->mlp.output(),
                               targets.middleRows(begin, rows), nullptr);
  }
  return sum / (static_cast<double>(n) * state_dim_);
}

template <typename Scalar>
double DynamicsModel<Scalar>::MeanSquaredError(
    const Eigen::Ref<const Matrix>& inputs,
    const Eigen::Ref<const Matrix>& targets, Workspace* ws) const {
  const Eigen::Index n = inputs.rows();
  SHRINKRL_CHECK(n > 0 && targets.rows() == n && targets.cols() == state_dim_,
                 "MeanSquaredError: shapes");
  double sum = 0.0;
  for (Eigen::Index begin = 0; begin < n; begin += kLossBlockRows) {
    const Eigen::Index rows = std::min<Eigen::Index>(kLossBlockRows, n - begin);
    net_.Forward(inputs.middleRows(begin, rows), &ws->mlp);
    sum += (ws->mlp.output().leftCols(state_dim_) -
            targets.middleRows(begin, rows))
               .array()
               .square()
               .template cast<double>()
               .sum();
  }
  return sum / (static_cast<double>(n) * state_dim_);
}

template <typename Scalar>
double DynamicsModel<Scalar>::ZeroDeltaLoss(
    const Eigen::Ref<const Matrix>& targets) const {
  // Δs = 0 is -mean/std in normalized units.
  const Eigen::Matrix<double, 1, Eigen::Dynamic> zero =
      (-target_mean_.array() / target_std_.array()).transpose();
  const DoubleMatrix t = targets.template cast<double>();
  return (t.rowwise() - zero).array().square().mean();
}

template <typename Scalar>
double DynamicsModel<Scalar>::TrainStep(const Eigen::Ref<const Matrix>& inputs,
                                        const Eigen::Ref<const Matrix>& targets,
                                        Workspace* ws) {
  const double loss = LossAndGradient(inputs, targets, ws);
  if constexpr (std::is_same_v<Scalar, float>) {
    adam_.Step(net_.params(), ws->grad);
  } else {
    adam_.template Step<Scalar>(net_.params(), ws->grad);
  }
  return loss;
}

template <typename Scalar>
void DynamicsModel<Scalar>::PredictDeltas(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions, DoubleMatrix* deltas,
    Workspace* ws) const {
  MakeInputs(states, actions, &ws->inputs);
  net_.Forward(ws->inputs, &ws->mlp);
  const Matrix& out = ws->mlp.output();
  deltas->resize(states.rows(), state_dim_);
  for (Eigen::Index i = 0; i < out.rows(); ++i) {
    for (int j = 0; j < state_dim_; ++j) {
      (*deltas)(i, j) =
          static_cast<double>(out(i, j)) * target_std_(j) + target_mean_(j);
    }
  }
}

template <typename Scalar>
void DynamicsModel<Scalar>::Predict(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions, DoubleMatrix* next_states,
    Workspace* ws) const {
  PredictDeltas(states, actions, next_states, ws);
  *next_states += states;
}

template <typename Scalar>
void DynamicsModel<Scalar>::ToCheckpoint(const std::string& prefix,
                                         proto::Checkpoint* checkpoint) const {
  const Vector<Scalar>& p = net_.params();
  internal::PutTensor<Scalar>(prefix + "params",
                              std::span<const Scalar>(p.data(), p.size()),
                              checkpoint);
  for (const auto& [name, v] : {std::pair{"input_mean", &input_mean_},
                                {"input_std", &input_std_},
                                {"target_mean", &target_mean_},
                                {"target_std", &target_std_}}) {
    internal::PutTensor<double>(prefix + name,
                                std::span<const double>(v->data(), v->size()),
                                checkpoint);
  }
  *(*checkpoint->mutable_dynamics_models())[prefix].mutable_layers() = {
      net_.sizes().begin(), net_.sizes().end()};
  *checkpoint->add_adam() = adam_.ToProto(prefix + "adam");
}

template <typename Scalar>
bool DynamicsModel<Scalar>::SameState(const DynamicsModel& other) const {
  const auto same = [](const auto& a, const auto& b) {
    return a.size() == b.size() && a == b;
  };
  return state_dim_ == other.state_dim_ && act_dim_ == other.act_dim_ &&
         input_state_indices_ == other.input_state_indices_ &&
         net_.sizes() == other.net_.sizes() &&
         same(net_.params(), other.net_.params()) &&
         same(input_mean_, other.input_mean_) &&
         same(input_std_, other.input_std_) &&
         same(target_mean_, other.target_mean_) &&
         same(target_std_, other.target_std_) && adam_.SameState(other.adam_);
}

template <typename Scalar>
absl::Status DynamicsModel<Scalar>::FromCheckpoint(
    const std::string& prefix, const proto::Checkpoint& checkpoint) {
  const std::vector<int>& want = net_.sizes();
  const auto found = checkpoint.dynamics_models().find(prefix);
  if (found == checkpoint.dynamics_models().end() ||
      !std::equal(found->second.layers().begin(), found->second.layers().end(),
                  want.begin(), want.end())) {
    const std::string got = found == checkpoint.dynamics_models().end()
                                ? "(none)"
                                : absl::StrJoin(found->second.layers(), "-");
    return absl::InvalidArgumentError(
        absl::StrCat("checkpointed dynamics model '", prefix, "' has layers ",
                     got, ", expected ", absl::StrJoin(want, "-")));
  }
  ASSIGN_OR_RETURN(
      auto params,
      internal::GetTensor(checkpoint, prefix + "params", net_.num_params()));
  ASSIGN_OR_RETURN(
      auto in_mean,
      internal::GetTensor(checkpoint, prefix + "input_mean", input_dim()));
  ASSIGN_OR_RETURN(
      auto in_std,
      internal::GetTensor(checkpoint, prefix + "input_std", input_dim()));
  ASSIGN_OR_RETURN(
      auto t_mean,
      internal::GetTensor(checkpoint, prefix + "target_mean", state_dim_));
  ASSIGN_OR_RETURN(
      auto t_std,
      internal::GetTensor(checkpoint, prefix + "target_std", state_dim_));
  const proto::AdamState* adam_state = nullptr;
  for (const proto::AdamState& a : checkpoint.adam()) {
    if (a.m().name() == prefix + "adam/m") adam_state = &a;
  }
  if (adam_state == nullptr) {
    return absl::NotFoundError(
        absl::StrCat("checkpoint has no Adam state '", prefix, "adam'"));
  }
  BasicAdam<Scalar> adam(net_.num_params(), adam_.options());
  RETURN_IF_ERROR(adam.FromProto(*adam_state));
  for (double s : in_std) {
    if (!(s > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpointed dynamics model '", prefix, "' has a std <= 0"));
    }
  }
  for (double s : t_std) {
    if (!(s > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpointed dynamics model '", prefix, "' has a std <= 0"));
    }
  }
  for (int i = 0; i < net_.num_params(); ++i) {
    net_.params()(i) = static_cast<Scalar>(params[i]);
  }
  auto assign = [](std::span<const double> from, Eigen::VectorXd* to) {
    *to = Eigen::Map<const Eigen::VectorXd>(from.data(), from.size());
  };
  assign(in_mean, &input_mean_);
  assign(in_std, &input_std_);
  assign(t_mean, &target_mean_);
  assign(t_std, &target_std_);
  adam_ = adam;
  return absl::OkStatus();
}

template <typename Scalar>
DynamicsTrainingResult TrainDynamicsModel(
    const RowMatrix<Scalar>& train_inputs,
    const RowMatrix<Scalar>& train_targets, const RowMatrix<Scalar>& val_inputs,
    const RowMatrix<Scalar>& val_targets,
    const DynamicsTrainingOptions& options, Rng& rng,
    DynamicsModel<Scalar>* model) {
  const int n = static_cast<int>(train_inputs.rows());
  SHRINKRL_CHECK(n > 0 && val_inputs.rows() > 0,
                 "training needs training and validation rows");
  SHRINKRL_CHECK(options.batch_size > 0 && options.epochs >= 0,
                 "bad training options");
  typename DynamicsModel<Scalar>::Workspace ws;
  DynamicsTrainingResult result;
  result.zero_delta_val_loss = model->ZeroDeltaLoss(val_targets);
  result.start_val_loss = model->MeanSquaredError(val_inputs, val_targets, &ws);
  result.val_loss = result.start_val_loss;
  result.val_losses.push_back(result.start_val_loss);
  Vector<Scalar> best = model->net().params();

  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  RowMatrix<Scalar> batch_inputs, batch_targets;
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    for (int i = n - 1; i > 0; --i) {
      std::swap(order[i], order[rng.UniformInt(i + 1)]);
    }
    for (int begin = 0; begin < n; begin += options.batch_size) {
      const int rows = std::min(options.batch_size, n - begin);
      batch_inputs.resize(rows, train_inputs.cols());
      batch_targets.resize(rows, train_targets.cols());
      for (int r = 0; r < rows; ++r) {
        batch_inputs.row(r) = train_inputs.row(order[begin + r]);
        batch_targets.row(r) = train_targets.row(order[begin + r]);
      }
      model->TrainStep(batch_inputs, batch_targets, &ws);
      ++result.steps;
    }
    result.epochs = epoch;
    const double val = model->MeanSquaredError(val_inputs, val_targets, &ws);
    result.val_losses.push_back(val);
    // NaN never counts as an improvement.
    if (val < result.val_loss) {
      result.val_loss = val;
      result.best_epoch = epoch;
      best = model->net().params();
    }
  }
  model->net().params() = best;
  result.train_loss = model->MeanSquaredError(train_inputs, train_targets, &ws);
  return result;
}

template class DynamicsModel<float>;
template class DynamicsModel<double>;
template DynamicsTrainingResult TrainDynamicsModel<float>(
    const RowMatrix<float>&, const RowMatrix<float>&, const RowMatrix<float>&,
    const RowMatrix<float>&, const DynamicsTrainingOptions&, Rng&,
    DynamicsModel<float>*);
template DynamicsTrainingResult TrainDynamicsModel<double>(
    const RowMatrix<double>&, const RowMatrix<double>&,
    const RowMatrix<double>&, const RowMatrix<double>&,
    const DynamicsTrainingOptions&, Rng&, DynamicsModel<double>*);

}  // namespace shrinkrl
