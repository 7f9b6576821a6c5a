// An ensemble of dynamics models, as model-based RL that works at small
// sample sizes uses them (MBPO; mbrl-lib's defaults): N members of one
// shape (DynamicsModel, usually with a Gaussian head), each trained on its
// own bootstrap resample of the training rows from its own initialization,
// the K of the lowest validation error its elites; a prediction draws an
// elite for each row. With one member it is the single model: trained on
// the rows as given, predicting without drawing, checkpointed as before.
#ifndef SHRINKRL_MODEL_SERVER_DYNAMICS_ENSEMBLE_H_
#define SHRINKRL_MODEL_SERVER_DYNAMICS_ENSEMBLE_H_

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/fork_join_pool.h"
#include "common/random.h"
#include "model_server/dynamics_model.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct DynamicsEnsembleOptions {
  int members = 1;
  int elites = 1;  // 1 <= elites <= members.
};

template <typename Scalar>
class DynamicsEnsemble {
 public:
  using Model = DynamicsModel<Scalar>;
  using DoubleMatrix = RowMatrix<double>;

  DynamicsEnsemble(int state_dim, int act_dim,
                   const std::vector<int>& translation_indices,
                   const DynamicsModelOptions& model,
                   const DynamicsEnsembleOptions& options);

  int size() const { return static_cast<int>(members_.size()); }
  Model& member(int m) { return members_[m]; }
  const Model& member(int m) const { return members_[m]; }
  // num_elites() ascending member indices; the first ones until a
  // training chose them.
  const std::vector<int>& elites() const { return elites_; }
  int num_elites() const { return options_.elites; }

  // Reset of every member in index order with `rng`: fresh parameters each,
  // the same statistics (so that one member's inputs and targets are all
  // members'); the first num_elites() members are the elites again.
  void Reset(const Eigen::Ref<const DoubleMatrix>& states,
             const Eigen::Ref<const DoubleMatrix>& actions,
             const Eigen::Ref<const DoubleMatrix>& next_states, Rng& rng);

  // Next states of rows of states and (clipped) actions: row i from elite
  // elites()[rng.UniformInt(K)], drawn in row order; with one elite it
  // predicts and draws nothing. `next_states` is resized.
  void Predict(const Eigen::Ref<const DoubleMatrix>& states,
               const Eigen::Ref<const DoubleMatrix>& actions, Rng& rng,
               DoubleMatrix* next_states, typename Model::Workspace* ws) const;

  // Chooses the elites: the num_elites() members of the lowest `val_errors`
  // (one per member; ties to the lower index, NaN last).
  void SetElites(const std::vector<double>& val_errors);

  // One member: exactly DynamicsModel's entries under `prefix`. More:
  // member i's under "<prefix>m<i>/" and a DynamicsEnsembleState at
  // `prefix`. FromCheckpoint checks the member count, the elites and the
  // members' shapes; on error nothing changes.
  void ToCheckpoint(const std::string& prefix,
                    proto::Checkpoint* checkpoint) const;
  absl::Status FromCheckpoint(const std::string& prefix,
                              const proto::Checkpoint& checkpoint);
  // Every member's SameState, and the same elites.
  bool SameState(const DynamicsEnsemble& other) const;

 private:
  DynamicsEnsembleOptions options_;
  std::vector<Model> members_;
  std::vector<int> elites_;
};

struct EnsembleTrainingResult {
  std::vector<DynamicsTrainingResult> members;
  std::vector<int> elites;
  // The training of the elite of the lowest validation error, with its
  // validation, training and zero-delta errors replaced by the elites'
  // means; the single model's own when N = 1.
  DynamicsTrainingResult summary;
};

// TrainDynamicsModel for each member on its own training rows: with one
// member the rows as given and `rng` itself (exactly TrainDynamicsModel);
// with more, member m draws a bootstrap resample of the rows (as many, with
// replacement) and its minibatch order from a stream of its own, forked
// from one draw of `rng`. The members train in parallel on `pool` (null:
// one after the other; the result is the same), and then the elites are
// chosen by validation error.
template <typename Scalar>
EnsembleTrainingResult TrainDynamicsEnsemble(
    const RowMatrix<Scalar>& train_inputs,
    const RowMatrix<Scalar>& train_targets, const RowMatrix<Scalar>& val_inputs,
    const RowMatrix<Scalar>& val_targets,
    const DynamicsTrainingOptions& options, Rng& rng, ForkJoinPool* pool,
    DynamicsEnsemble<Scalar>* ensemble);

extern template class DynamicsEnsemble<float>;
extern template class DynamicsEnsemble<double>;

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_DYNAMICS_ENSEMBLE_H_
