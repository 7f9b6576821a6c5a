#include "model_server/dynamics_ensemble.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/check.h"
#include "common/status_macros.h"

namespace shrinkrl {

template <typename Scalar>
DynamicsEnsemble<Scalar>::DynamicsEnsemble(
    int state_dim, int act_dim, const std::vector<int>& translation_indices,
    const DynamicsModelOptions& model, const DynamicsEnsembleOptions& options)
    : options_(options) {
  SHRINKRL_CHECK(options.members >= 1 && options.elites >= 1 &&
                     options.elites <= options.members,
                 "an ensemble needs 1 <= elites <= members");
  members_.reserve(options.members);
  for (int m = 0; m < options.members; ++m) {
    members_.emplace_back(state_dim, act_dim, translation_indices, model);
  }
  elites_.resize(options.elites);
  std::iota(elites_.begin(), elites_.end(), 0);
}

template <typename Scalar>
void DynamicsEnsemble<Scalar>::Reset(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions,
    const Eigen::Ref<const DoubleMatrix>& next_states, Rng& rng) {
  for (Model& m : members_) m.Reset(states, actions, next_states, rng);
  std::iota(elites_.begin(), elites_.end(), 0);
}

template <typename Scalar>
void DynamicsEnsemble<Scalar>::SetElites(
    const std::vector<double>& val_errors) {
  SHRINKRL_CHECK(val_errors.size() == members_.size(),
                 "SetElites: one error per member");
  std::vector<int> order(members_.size());
  std::iota(order.begin(), order.end(), 0);
  const auto key = [&](int m) {
    return std::isnan(val_errors[m]) ? INFINITY : val_errors[m];
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return key(a) < key(b); });
  order.resize(options_.elites);
  std::sort(order.begin(), order.end());
  elites_ = std::move(order);
}

template <typename Scalar>
void DynamicsEnsemble<Scalar>::Predict(
    const Eigen::Ref<const DoubleMatrix>& states,
    const Eigen::Ref<const DoubleMatrix>& actions, Rng& rng,
    DoubleMatrix* next_states, typename Model::Workspace* ws) const {
  if (elites_.size() == 1) {
    members_[elites_[0]].Predict(states, actions, next_states, ws);
    return;
  }
  const Eigen::Index n = states.rows();
  std::vector<int> chosen(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    chosen[i] = static_cast<int>(rng.UniformInt(elites_.size()));
  }
  next_states->resize(n, states.cols());
  DoubleMatrix s, a, out;
  std::vector<Eigen::Index> rows;
  for (size_t e = 0; e < elites_.size(); ++e) {
    rows.clear();
    for (Eigen::Index i = 0; i < n; ++i) {
      if (chosen[i] == static_cast<int>(e)) rows.push_back(i);
    }
    if (rows.empty()) continue;
    s.resize(static_cast<Eigen::Index>(rows.size()), states.cols());
    a.resize(static_cast<Eigen::Index>(rows.size()), actions.cols());
    for (size_t r = 0; r < rows.size(); ++r) {
      s.row(r) = states.row(rows[r]);
      a.row(r) = actions.row(rows[r]);
    }
    members_[elites_[e]].Predict(s, a, &out, ws);
    for (size_t r = 0; r < rows.size(); ++r) {
      next_states->row(rows[r]) = out.row(r);
    }
  }
}

namespace {

std::string MemberPrefix(const std::string& prefix, int m) {
  return absl::StrCat(prefix, "m", m, "/");
}

}  // namespace

template <typename Scalar>
void DynamicsEnsemble<Scalar>::ToCheckpoint(
    const std::string& prefix, proto::Checkpoint* checkpoint) const {
  if (size() == 1) {
    members_[0].ToCheckpoint(prefix, checkpoint);
    return;
  }
  proto::DynamicsEnsembleState& state =
      (*checkpoint->mutable_dynamics_ensembles())[prefix];
  state.set_members(size());
  *state.mutable_elites() = {elites_.begin(), elites_.end()};
  for (int m = 0; m < size(); ++m) {
    members_[m].ToCheckpoint(MemberPrefix(prefix, m), checkpoint);
  }
}

template <typename Scalar>
absl::Status DynamicsEnsemble<Scalar>::FromCheckpoint(
    const std::string& prefix, const proto::Checkpoint& checkpoint) {
  const auto found = checkpoint.dynamics_ensembles().find(prefix);
  const int members = found == checkpoint.dynamics_ensembles().end()
                          ? 1
                          : found->second.members();
  if (members != size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpointed dynamics model '", prefix, "' has ", members,
                     " ensemble members, expected ", size()));
  }
  std::vector<Model> restored = members_;
  std::vector<int> elites = {0};
  if (size() == 1) {
    RETURN_IF_ERROR(restored[0].FromCheckpoint(prefix, checkpoint));
  } else {
    elites.assign(found->second.elites().begin(), found->second.elites().end());
    const bool ascending =
        std::adjacent_find(elites.begin(), elites.end(),
                           std::greater_equal<int>()) == elites.end();
    if (static_cast<int>(elites.size()) != options_.elites || !ascending ||
        elites.front() < 0 || elites.back() >= size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpointed dynamics ensemble '", prefix, "' has elites ",
          absl::StrJoin(elites, ","), "; expected ", options_.elites,
          " ascending member indices below ", size()));
    }
    for (int m = 0; m < size(); ++m) {
      RETURN_IF_ERROR(
          restored[m].FromCheckpoint(MemberPrefix(prefix, m), checkpoint));
    }
  }
  members_ = std::move(restored);
  elites_ = std::move(elites);
  return absl::OkStatus();
}

template <typename Scalar>
bool DynamicsEnsemble<Scalar>::SameState(const DynamicsEnsemble& other) const {
  if (size() != other.size() || elites_ != other.elites_) return false;
  for (int m = 0; m < size(); ++m) {
    if (!members_[m].SameState(other.members_[m])) return false;
  }
  return true;
}

template <typename Scalar>
EnsembleTrainingResult TrainDynamicsEnsemble(
    const RowMatrix<Scalar>& train_inputs,
    const RowMatrix<Scalar>& train_targets, const RowMatrix<Scalar>& val_inputs,
    const RowMatrix<Scalar>& val_targets,
    const DynamicsTrainingOptions& options, Rng& rng, ForkJoinPool* pool,
    DynamicsEnsemble<Scalar>* ensemble) {
  const int size = ensemble->size();
  EnsembleTrainingResult result;
  result.members.resize(size);
  if (size == 1) {
    result.members[0] =
        TrainDynamicsModel(train_inputs, train_targets, val_inputs, val_targets,
                           options, rng, &ensemble->member(0));
  } else {
    const Rng base(rng.Next());
    const auto train_member = [&](int m, int /*worker*/) {
      Rng member_rng = base.Fork(static_cast<uint64_t>(m));
      const Eigen::Index n = train_inputs.rows();
      RowMatrix<Scalar> inputs(n, train_inputs.cols());
      RowMatrix<Scalar> targets(n, train_targets.cols());
      for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Index j =
            static_cast<Eigen::Index>(member_rng.UniformInt(n));
        inputs.row(i) = train_inputs.row(j);
        targets.row(i) = train_targets.row(j);
      }
      result.members[m] =
          TrainDynamicsModel(inputs, targets, val_inputs, val_targets, options,
                             member_rng, &ensemble->member(m));
    };
    if (pool != nullptr) {
      pool->Run(size, train_member);
    } else {
      for (int m = 0; m < size; ++m) train_member(m, 0);
    }
  }
  std::vector<double> val_errors(size);
  for (int m = 0; m < size; ++m) val_errors[m] = result.members[m].val_loss;
  ensemble->SetElites(val_errors);
  result.elites = ensemble->elites();
  const auto best = std::min_element(
      result.elites.begin(), result.elites.end(), [&](int a, int b) {
        return result.members[a].val_loss < result.members[b].val_loss;
      });
  result.summary = result.members[*best];
  if (size > 1) {
    DynamicsTrainingResult& s = result.summary;
    s.val_loss = s.train_loss = s.zero_delta_val_loss = 0.0;
    for (int e : result.elites) {
      s.val_loss += result.members[e].val_loss;
      s.train_loss += result.members[e].train_loss;
      s.zero_delta_val_loss += result.members[e].zero_delta_val_loss;
    }
    const double k = static_cast<double>(result.elites.size());
    s.val_loss /= k;
    s.train_loss /= k;
    s.zero_delta_val_loss /= k;
  }
  return result;
}

template class DynamicsEnsemble<float>;
template class DynamicsEnsemble<double>;
template EnsembleTrainingResult TrainDynamicsEnsemble<float>(
    const RowMatrix<float>&, const RowMatrix<float>&, const RowMatrix<float>&,
    const RowMatrix<float>&, const DynamicsTrainingOptions&, Rng&,
    ForkJoinPool*, DynamicsEnsemble<float>*);
template EnsembleTrainingResult TrainDynamicsEnsemble<double>(
    const RowMatrix<double>&, const RowMatrix<double>&,
    const RowMatrix<double>&, const RowMatrix<double>&,
    const DynamicsTrainingOptions&, Rng&, ForkJoinPool*,
    DynamicsEnsemble<double>*);

}  // namespace shrinkrl
