// The learned dynamics model of PPO-MBS (docs/design.md §4): an MLP
// (s_in, a) -> hidden (ReLU) -> Δs = s' - s over the whole model state, where
// s_in is s without the task's translation coordinates (absolute x is an
// output, never an input). Inputs and targets are normalized by mean/std of
// the training transitions given to Reset, frozen until the next Reset; the
// loss is the mean squared error on normalized targets, minimized by Adam.
// With a Gaussian head (DynamicsModelOptions::gaussian) the network outputs
// a mean and a log-variance per target, the log-variance bounded softly to
// [kMinLogVar, kMaxLogVar], and the loss is the Gaussian negative
// log-likelihood; predictions are the mean.
// Templated on the scalar like Mlp: float in the server, double for
// finite-difference tests.
//
// A DynamicsModel owns its parameters, statistics and Adam moments. Const
// methods write only to the caller's Workspace, so one model may serve
// several threads (each with its own Workspace) while nobody changes it.
#ifndef SHRINKRL_MODEL_SERVER_DYNAMICS_MODEL_H_
#define SHRINKRL_MODEL_SERVER_DYNAMICS_MODEL_H_

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/adam.h"
#include "common/mlp.h"
#include "common/random.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct DynamicsModelOptions {
  std::vector<int> hidden = {512, 512};
  double learning_rate = 3e-4;
  bool gaussian = false;  // Mean and log-variance heads, NLL loss.
};

// The Gaussian head's soft bounds on the log-variance of a normalized
// target: lv = kMin + softplus(kMax - softplus(kMax - raw) - kMin).
inline constexpr double kMaxLogVar = 0.5;
inline constexpr double kMinLogVar = -10.0;

template <typename Scalar>
class DynamicsModel {
 public:
  using Matrix = RowMatrix<Scalar>;
  using DoubleMatrix = RowMatrix<double>;

  // Scratch space of one thread.
  struct Workspace {
    typename Mlp<Scalar>::Workspace mlp;
    Matrix inputs;
    Matrix grad_output;
    Vector<Scalar> grad;
  };

  // `translation_indices` index the model state (TaskSpec); parameters are
  // zero and statistics the identity until Reset.
  DynamicsModel(int state_dim, int act_dim,
                const std::vector<int>& translation_indices,
                const DynamicsModelOptions& options = {});

  int state_dim() const { return state_dim_; }
  int act_dim() const { return act_dim_; }
  int input_dim() const { return net_.input_dim(); }
  int num_params() const { return net_.num_params(); }
  // Model-state entries that are network inputs (all but translations).
  const std::vector<int>& input_state_indices() const {
    return input_state_indices_;
  }

  // Fresh parameters (orthogonal; gain sqrt(2) hidden, 1 output), fresh Adam
  // moments, and normalization statistics of the transitions in the rows of
  // `states`, `actions` (clipped), `next_states` — at least one row.
  void Reset(const Eigen::Ref<const DoubleMatrix>& states,
             const Eigen::Ref<const DoubleMatrix>& actions,
             const Eigen::Ref<const DoubleMatrix>& next_states, Rng& rng);

  // Normalized network inputs / targets of raw transitions (one per row).
  void MakeInputs(const Eigen::Ref<const DoubleMatrix>& states,
                  const Eigen::Ref<const DoubleMatrix>& actions,
                  Matrix* inputs) const;
  void MakeTargets(const Eigen::Ref<const DoubleMatrix>& states,
                   const Eigen::Ref<const DoubleMatrix>& next_states,
                   Matrix* targets) const;

  bool gaussian() const { return gaussian_; }

  // Loss = mean over rows and outputs of (mean(input) - target)^2 on
  // normalized inputs/targets; with a Gaussian head the mean over rows and
  // outputs of ((mean - target)^2 exp(-lv) + lv) / 2 instead.
  // LossAndGradient also writes d loss / d params to ws->grad.
  double LossAndGradient(const Eigen::Ref<const Matrix>& inputs,
                         const Eigen::Ref<const Matrix>& targets,
                         Workspace* ws) const;
  // Same loss without the gradient, evaluated in blocks of rows so a large
  // validation set needs bounded scratch memory.
  double Loss(const Eigen::Ref<const Matrix>& inputs,
              const Eigen::Ref<const Matrix>& targets, Workspace* ws) const;
  // The mean's squared error, as Loss without a Gaussian head (what
  // training validates and elites are chosen by).
  double MeanSquaredError(const Eigen::Ref<const Matrix>& inputs,
                          const Eigen::Ref<const Matrix>& targets,
                          Workspace* ws) const;
  // The loss of predicting Δs = 0 (the baseline a useful model must beat).
  double ZeroDeltaLoss(const Eigen::Ref<const Matrix>& targets) const;

  // One Adam step on the batch; returns the batch loss before the step.
  double TrainStep(const Eigen::Ref<const Matrix>& inputs,
                   const Eigen::Ref<const Matrix>& targets, Workspace* ws);

  // Predicted Δs (raw units) / next states s + Δs for rows of states and
  // (clipped) actions. Outputs are resized.
  void PredictDeltas(const Eigen::Ref<const DoubleMatrix>& states,
                     const Eigen::Ref<const DoubleMatrix>& actions,
                     DoubleMatrix* deltas, Workspace* ws) const;
  void Predict(const Eigen::Ref<const DoubleMatrix>& states,
               const Eigen::Ref<const DoubleMatrix>& actions,
               DoubleMatrix* next_states, Workspace* ws) const;

  Mlp<Scalar>& net() { return net_; }
  const Mlp<Scalar>& net() const { return net_; }
  const BasicAdam<Scalar>& adam() const { return adam_; }
  const Eigen::VectorXd& input_mean() const { return input_mean_; }
  const Eigen::VectorXd& input_std() const { return input_std_; }
  const Eigen::VectorXd& target_mean() const { return target_mean_; }
  const Eigen::VectorXd& target_std() const { return target_std_; }

  // Parameters, statistics and Adam state under names starting with
  // `prefix`. FromCheckpoint checks the shapes; on error nothing changes.
  void ToCheckpoint(const std::string& prefix,
                    proto::Checkpoint* checkpoint) const;
  absl::Status FromCheckpoint(const std::string& prefix,
                              const proto::Checkpoint& checkpoint);
  // The same shapes, parameters, statistics and Adam state, bit for bit:
  // what ToCheckpoint writes of the two would be the same.
  bool SameState(const DynamicsModel& other) const;

 private:
  int state_dim_;
  int act_dim_;
  bool gaussian_;
  std::vector<int> input_state_indices_;
  Mlp<Scalar> net_;
  BasicAdam<Scalar> adam_;  // Moments in Scalar, as PyTorch keeps them.
  Eigen::VectorXd input_mean_, input_std_;
  Eigen::VectorXd target_mean_, target_std_;
};

struct DynamicsTrainingOptions {
  int batch_size = 512;
  int epochs = 10;  // Passes over the training data.
};

struct DynamicsTrainingResult {
  int epochs = 0;
  // The pass whose parameters were kept (0: the starting parameters).
  int best_epoch = 0;
  double val_loss = 0.0;    // Validation loss of the kept parameters.
  double train_loss = 0.0;  // Training-set loss of the kept parameters.
  double start_val_loss = 0.0;
  double zero_delta_val_loss = 0.0;  // Predicting Δs = 0, for scale.
  int64_t steps = 0;                 // Adam steps taken.
  // Validation loss before training, then after each pass.
  std::vector<double> val_losses;
};

// Trains `model` for `options.epochs` passes over the (normalized) training
// rows in shuffled minibatches (order drawn from `rng`), evaluates the
// validation loss (MeanSquaredError) before training and after each pass,
// and leaves the model with the parameters of the best validation loss (the
// paper's early stopping). Adam moments continue from the last step.
// Deterministic for a given rng state. Requires at least one training and one
// validation row.
template <typename Scalar>
DynamicsTrainingResult TrainDynamicsModel(
    const RowMatrix<Scalar>& train_inputs,
    const RowMatrix<Scalar>& train_targets, const RowMatrix<Scalar>& val_inputs,
    const RowMatrix<Scalar>& val_targets,
    const DynamicsTrainingOptions& options, Rng& rng,
    DynamicsModel<Scalar>* model);

extern template class DynamicsModel<float>;
extern template class DynamicsModel<double>;

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_DYNAMICS_MODEL_H_
