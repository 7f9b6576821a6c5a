#include "model_server/model_server.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/check.h"
#include "common/envs/tasks.h"
#include "common/gaussian_policy.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

constexpr char kKind[] = "model_server";
constexpr char kPrefix[] = "model_server/";

// What a checkpoint keeps of the last training (not its loss curve).
proto::DynamicsTrainingState TrainingToProto(const DynamicsTrainingResult& r) {
  proto::DynamicsTrainingState t;
  t.set_best_epoch(r.best_epoch);
  t.set_epochs(r.epochs);
  t.set_steps(r.steps);
  t.set_train_loss(r.train_loss);
  t.set_val_loss(r.val_loss);
  t.set_start_val_loss(r.start_val_loss);
  t.set_zero_delta_val_loss(r.zero_delta_val_loss);
  return t;
}

DynamicsTrainingResult TrainingFromProto(
    const proto::DynamicsTrainingState& t) {
  DynamicsTrainingResult r;
  r.best_epoch = t.best_epoch();
  r.epochs = t.epochs();
  r.steps = t.steps();
  r.train_loss = t.train_loss();
  r.val_loss = t.val_loss();
  r.start_val_loss = t.start_val_loss();
  r.zero_delta_val_loss = t.zero_delta_val_loss();
  return r;
}
// Bounds the memory one request can ask for (the default is 25 000).

absl::Status CheckOptions(const TaskSpec& spec, const ModelServerOptions& o) {
  auto bad = [](const std::string& what) {
    return absl::InvalidArgumentError("model server option " + what);
  };
  if (o.buffer_capacity <= 0) {
    return bad(absl::StrCat("buffer_capacity = ", o.buffer_capacity,
                            ", expected > 0"));
  }
  if (!(o.validation_fraction > 0.0 && o.validation_fraction < 1.0)) {
    return bad(absl::StrCat("validation_fraction = ", o.validation_fraction,
                            ", expected in (0, 1)"));
  }
  if (o.train_every <= 0) {
    return bad(absl::StrCat("train_every = ", o.train_every, ", expected > 0"));
  }
  if (o.reset_every <= 0 || o.reset_every % o.train_every != 0) {
    return bad(absl::StrCat(
        "reset_every = ", o.reset_every,
        ", expected a positive multiple of train_every = ", o.train_every));
  }
  if (o.train_subset <= 0 || o.epochs <= 0 || o.batch_size <= 0) {
    return bad(absl::StrCat("train_subset/epochs/batch_size = ", o.train_subset,
                            "/", o.epochs, "/", o.batch_size,
                            ", expected all > 0"));
  }
  if (o.model.hidden.empty() ||
      *std::min_element(o.model.hidden.begin(), o.model.hidden.end()) <= 0) {
    return bad("model.hidden: expected at least one layer, all sizes > 0");
  }
  if (o.ensemble.members < 1 || o.ensemble.elites < 1 ||
      o.ensemble.elites > o.ensemble.members) {
    return bad(absl::StrCat("ensemble members/elites = ", o.ensemble.members,
                            "/", o.ensemble.elites,
                            ", expected 1 <= elites <= members"));
  }
  if (!(o.model.learning_rate > 0.0)) {
    return bad(absl::StrCat("model.learning_rate = ", o.model.learning_rate,
                            ", expected > 0"));
  }
  if (static_cast<int>(spec.act_low.size()) != spec.act_dim ||
      static_cast<int>(spec.act_high.size()) != spec.act_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("task '", spec.id, "' declares no action range for its ",
                     spec.act_dim, " actions"));
  }
  return absl::OkStatus();
}

absl::Status CheckRequest(const TaskSpec& spec, const ImagineRequest& r) {
  const PolicySnapshot& p = r.policy;
  if (p.obs_dim != spec.obs_dim || p.act_dim != spec.act_dim) {
    return absl::InvalidArgumentError(absl::StrCat(
        "Imagine: policy has obs_dim ", p.obs_dim, " and act_dim ", p.act_dim,
        "; task '", spec.id, "' has ", spec.obs_dim, " and ", spec.act_dim));
  }
  if (absl::Status s = CheckSnapshotShape(p); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("Imagine: ", s.message()));
  }
  for (float v : p.params) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(
          "Imagine: policy parameters not finite");
    }
  }
  if (p.obs_normalizer.mean_size() != p.obs_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("Imagine: observation normalizer has dimension ",
                     p.obs_normalizer.mean_size(), ", expected ", p.obs_dim));
  }
  if (r.num_steps <= 0 || r.num_steps > kMaxImagineSteps) {
    return absl::InvalidArgumentError(
        absl::StrCat("Imagine: num_steps = ", r.num_steps, ", expected in [1, ",
                     kMaxImagineSteps, "]"));
  }
  if (r.horizon <= 0 || r.horizon > spec.max_episode_steps) {
    return absl::InvalidArgumentError(
        absl::StrCat("Imagine: horizon = ", r.horizon, ", expected in [1, ",
                     spec.max_episode_steps, "] for task '", spec.id, "'"));
  }
  if (r.start_from_newest < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("Imagine: start_from_newest = ", r.start_from_newest,
                     ", expected >= 0 (0: the whole buffer)"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<ModelServer>> ModelServer::Create(
    std::shared_ptr<const LoadedTask> task, const ModelServerOptions& options) {
  SHRINKRL_CHECK(task != nullptr, "ModelServer needs a loaded task");
  RETURN_IF_ERROR(CheckOptions(task->spec(), options));
  return std::unique_ptr<ModelServer>(
      new ModelServer(std::move(task), options));
}

ModelServer::ModelServer(std::shared_ptr<const LoadedTask> task,
                         const ModelServerOptions& options)
    : task_(std::move(task)),
      options_(options),
      pool_(options.ensemble.members > 1
                ? std::make_unique<ForkJoinPool>(std::clamp<int>(
                      static_cast<int>(std::thread::hardware_concurrency()), 1,
                      options.ensemble.members))
                : nullptr),
      buffer_(task_->spec().model_state_dim(), task_->spec().act_dim,
              options.buffer_capacity, options.validation_fraction,
              Rng(options.seed).Fork(0).Next()),
      rng_(Rng(options.seed).Fork(1)) {}

ModelServer::~ModelServer() {
  absl::MutexLock lock(&control_mu_);
  JoinTrainer();
}

void ModelServer::JoinTrainer() {
  if (trainer_.joinable()) trainer_.join();
}

absl::Status ModelServer::AddTransitions(const TrajectoryChunk& chunk) {
  const TaskSpec& spec = task_->spec();
  // Our id or the Gym id, in any case (as `--env` takes them).
  if (!absl::EqualsIgnoreCase(chunk.env_id, spec.id) &&
      (spec.gym_id.empty() ||
       !absl::EqualsIgnoreCase(chunk.env_id, spec.gym_id))) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk of env '", chunk.env_id,
                     "' sent to the model server of task '", spec.id, "'"));
  }
  absl::MutexLock lock(&mu_);
  return buffer_.Add(chunk, spec);
}

std::optional<ModelServer::TrainingJob> ModelServer::PrepareJob(bool reset) {
  std::vector<int> train = buffer_.TrainSlots();
  const std::vector<int> val = buffer_.ValidationSlots();
  if (train.empty() || val.empty()) return std::nullopt;

  TrainingJob job;
  RowMatrix<double> states, actions, next_states;
  if (reset) {
    const TaskSpec& spec = task_->spec();
    job.model = std::make_unique<Model>(spec.model_state_dim(), spec.act_dim,
                                        spec.translation_indices,
                                        options_.model, options_.ensemble);
    buffer_.Gather(train, &states, &actions, &next_states);
    job.model->Reset(states, actions, next_states, rng_);
  } else {
    job.model = std::move(training_model_);
  }
  // A uniform subset without replacement: partial Fisher-Yates.
  const int n = static_cast<int>(train.size());
  const int m = std::min(options_.train_subset, n);
  for (int i = 0; i < m; ++i) {
    std::swap(train[i], train[i + rng_.UniformInt(n - i)]);
  }
  train.resize(m);
  // Every member has the same statistics: the first one's inputs and
  // targets are all members'.
  const DynamicsModel<float>& first = job.model->member(0);
  buffer_.Gather(train, &states, &actions, &next_states);
  first.MakeInputs(states, actions, &job.train_inputs);
  first.MakeTargets(states, next_states, &job.train_targets);
  buffer_.Gather(val, &states, &actions, &next_states);
  first.MakeInputs(states, actions, &job.val_inputs);
  first.MakeTargets(states, next_states, &job.val_targets);
  job.rng = Rng(rng_.Next());
  return job;
}

void ModelServer::RunJob(TrainingJob job) {
  const DynamicsTrainingResult result =
      TrainDynamicsEnsemble(
          job.train_inputs, job.train_targets, job.val_inputs, job.val_targets,
          DynamicsTrainingOptions{.batch_size = options_.batch_size,
                                  .epochs = options_.epochs},
          job.rng, pool_.get(), job.model.get())
          .summary;
  auto served = std::make_shared<const Model>(*job.model);
  absl::MutexLock lock(&mu_);
  served_ = std::move(served);
  training_model_ = std::move(job.model);
  ++model_version_;
  last_result_ = result;
  in_flight_ = false;
}

absl::Status ModelServer::OnPolicyIteration(int64_t iteration,
                                            proto::Checkpoint* before) {
  absl::MutexLock control(&control_mu_);
  const bool scheduled = iteration % options_.train_every == 0;
  // Only a new training waits for the one in flight: the others overlap
  // with the learner's iterations until then.
  if (scheduled) JoinTrainer();
  std::optional<TrainingJob> job;
  {
    absl::MutexLock lock(&mu_);
    if (iteration <= last_iteration_) {
      return absl::InvalidArgumentError(absl::StrCat(
          "OnPolicyIteration(", iteration,
          "): iterations must increase; the last was ", last_iteration_));
    }
    if (iteration < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("OnPolicyIteration(", iteration, "): expected >= 0"));
    }
    // A state before this iteration's schedule; while an earlier training
    // is in flight, the one from before that training (Restore re-runs it,
    // on the buffer CompleteState adds).
    proto::Checkpoint state;
    if (!in_flight_ &&
        (before != nullptr || (scheduled && !options_.sync_model))) {
      WriteStateLocked(&state, /*with_buffer=*/false);
      state.mutable_model_server_state()->set_pending_iteration(iteration);
    }
    if (before != nullptr) {
      // A background training about to start keeps `state` below.
      const bool kept = scheduled && !options_.sync_model;
      *before = in_flight_ ? in_flight_before_
                : kept     ? state
                           : std::move(state);
      before_iteration_ = iteration;
      before_pending_ = before->model_server_state().pending_iteration();
      before_added_ = buffer_.total_added();
    }
    last_iteration_ = iteration;
    if (!scheduled) return absl::OkStatus();
    const bool reset =
        iteration % options_.reset_every == 0 || training_model_ == nullptr;
    job = PrepareJob(reset);
    if (!job.has_value()) {
      ++trainings_skipped_;
      return absl::OkStatus();
    }
    in_flight_ = true;
    if (!options_.sync_model) in_flight_before_ = std::move(state);
  }
  if (options_.sync_model) {
    RunJob(*std::move(job));
  } else {
    trainer_ = std::thread(
        [this, j = *std::move(job)]() mutable { RunJob(std::move(j)); });
  }
  return absl::OkStatus();
}

absl::Status ModelServer::CompleteState(proto::Checkpoint* before,
                                        int64_t buffer_from) const {
  const std::string p = kPrefix;
  absl::MutexLock lock(&mu_);
  if (before->kind() != kKind ||
      !before->model_server_state().has_pending_iteration() ||
      before->model_server_state().pending_iteration() != before_pending_ ||
      last_iteration_ != before_iteration_ ||
      buffer_.total_added() != before_added_) {
    return absl::FailedPreconditionError(
        "CompleteState: the replay buffer is no longer as it was at that "
        "state's iteration (or it is not the newest OnPolicyIteration's)");
  }
  if (in_flight_) {
    buffer_.ToCheckpoint(p + "buffer/", before, buffer_from);
  } else {
    // The training it would re-run has finished: the state as it is now
    // is the same state, and restores without training again.
    before->Clear();
    WriteStateLocked(before, /*with_buffer=*/true, buffer_from);
  }
  return absl::OkStatus();
}

void ModelServer::WaitForTraining() {
  absl::MutexLock control(&control_mu_);
  JoinTrainer();
}

ModelServerStatus ModelServer::Status() const {
  absl::MutexLock lock(&mu_);
  ModelServerStatus s;
  s.has_model = served_ != nullptr;
  s.model_version = model_version_;
  s.train_loss = last_result_.train_loss;
  s.val_loss = last_result_.val_loss;
  s.zero_delta_val_loss = last_result_.zero_delta_val_loss;
  s.best_epoch = last_result_.best_epoch;
  s.buffer_size = buffer_.size();
  s.transitions_added = buffer_.total_added();
  s.training_in_flight = in_flight_;
  s.last_iteration = last_iteration_;
  s.trainings_skipped = trainings_skipped_;
  return s;
}

namespace {

// One chunk per imaginary rollout, each holding its start state (row i of
// `states`), and each rollout's step limit in *limits: the horizon, the
// last one cut to request.num_steps in all.
std::vector<TrajectoryChunk> StartChunks(const TaskSpec& spec,
                                         const ImagineRequest& request,
                                         const RowMatrix<double>& states,
                                         std::vector<int>* limits_out) {
  const int num_rollouts = static_cast<int>(states.rows());
  const int state_dim = spec.model_state_dim();
  const int act_dim = spec.act_dim;
  const int horizon = request.horizon;
  std::vector<TrajectoryChunk> chunks(num_rollouts);
  std::vector<int>& limits = *limits_out;
  limits.assign(num_rollouts, 0);
  for (int i = 0; i < num_rollouts; ++i) {
    TrajectoryChunk& c = chunks[i];
    c.env_id = spec.id;
    c.actor_id = -1;
    c.env_index = i;
    c.policy_version = request.policy.version;
    c.state_dim = state_dim;
    c.act_dim = act_dim;
    limits[i] = std::min(horizon, request.num_steps - i * horizon);
    c.states.reserve(static_cast<size_t>(limits[i] + 1) * state_dim);
    c.actions.reserve(static_cast<size_t>(limits[i]) * act_dim);
    c.log_probs.reserve(limits[i]);
    c.rewards.reserve(limits[i]);
    c.episode_steps.reserve(limits[i]);
    c.states.insert(c.states.end(), states.row(i).data(),
                    states.row(i).data() + state_dim);
  }
  return chunks;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const ModelServer::Model>>
ModelServer::DrawStartStates(const ImagineRequest& request, int max_start_step,
                             Rng& rng, RowMatrix<double>* states,
                             std::vector<int>* start_steps) const {
  const int state_dim = task_->spec().model_state_dim();
  absl::MutexLock lock(&mu_);
  if (served_ == nullptr) {
    return absl::FailedPreconditionError(
        "the model server has no trained dynamics model yet");
  }
  const std::vector<int> starts = buffer_.SlotsWithEpisodeStepAtMost(
      max_start_step, request.start_from_newest);
  if (starts.empty()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the replay buffer holds no real state with episode time <= ",
        max_start_step,
        request.start_from_newest > 0
            ? absl::StrCat(" among its newest ", request.start_from_newest)
            : std::string(),
        " to start imaginary rollouts from"));
  }
  for (int i = 0; i < states->rows(); ++i) {
    const int slot = starts[rng.UniformInt(starts.size())];
    std::copy_n(buffer_.state(slot), state_dim, states->row(i).data());
    (*start_steps)[i] = buffer_.episode_step(slot);
  }
  return served_;
}

absl::StatusOr<std::vector<TrajectoryChunk>> ModelServer::Imagine(
    const ImagineRequest& request) const {
  const TaskSpec& spec = task_->spec();
  RETURN_IF_ERROR(CheckRequest(spec, request));
  const int state_dim = spec.model_state_dim();
  const int obs_dim = spec.obs_dim;
  const int act_dim = spec.act_dim;
  const int horizon = request.horizon;
  const int num_rollouts = (request.num_steps + horizon - 1) / horizon;
  const int max_start_step =
      spec.imagine_from_first_states ? 0 : spec.max_episode_steps - horizon;

  Rng rng(request.seed);
  RowMatrix<double> states(num_rollouts, state_dim);
  std::vector<int> start_steps(num_rollouts);
  ASSIGN_OR_RETURN(
      const std::shared_ptr<const Model> model,
      DrawStartStates(request, max_start_step, rng, &states, &start_steps));

  GaussianPolicy<float> policy(obs_dim, act_dim);
  RunningNormalizer normalizer(obs_dim);
  RETURN_IF_ERROR(LoadSnapshot(request.policy, &policy, &normalizer));
  const double dt = task_->dt();
  const Task& task = task_->task();

  std::vector<int> limits;
  std::vector<TrajectoryChunk> chunks =
      StartChunks(spec, request, states, &limits);

  // Rollouts still running, in the row order of `states`.
  std::vector<int> active(num_rollouts);
  for (int i = 0; i < num_rollouts; ++i) active[i] = i;
  RowMatrix<double> obs_d, clipped, next_states;
  RowMatrix<float> obs, actions;
  Mlp<float>::Workspace policy_ws;
  DynamicsModel<float>::Workspace model_ws;
  std::vector<int> still_active;
  std::vector<double> clipped_row(act_dim);
  for (int step = 0; step < horizon && !active.empty(); ++step) {
    if (request.cancelled != nullptr && request.cancelled->load()) {
      return absl::CancelledError(absl::StrCat(
          "Imagine: cancelled after ", step, " of ", horizon, " steps"));
    }
    const int n = static_cast<int>(active.size());
    obs_d = states.leftCols(obs_dim);
    // Cast first, then normalize in float, exactly as the learner does.
    obs = obs_d.cast<float>();
    normalizer.Normalize<float>(std::span<float>(obs.data(), obs.size()));
    policy.Mean(obs, &policy_ws);
    policy.Sample(policy_ws.output(), rng, &actions);
    const Vector<float> log_probs = policy.LogProb(policy_ws.output(), actions);
    clipped.resize(n, act_dim);
    for (int r = 0; r < n; ++r) {
      for (int j = 0; j < act_dim; ++j) {
        clipped(r, j) = std::clamp(static_cast<double>(actions(r, j)),
                                   spec.act_low[j], spec.act_high[j]);
      }
    }
    model->Predict(states, clipped, rng, &next_states, &model_ws);

    still_active.clear();
    for (int r = 0; r < n; ++r) {
      const int i = active[r];
      TrajectoryChunk& c = chunks[i];
      std::span<const double> s(states.row(r).data(), state_dim);
      std::span<const double> a(clipped.row(r).data(), act_dim);
      std::span<const double> s_next(next_states.row(r).data(), state_dim);
      if (!next_states.row(r).allFinite()) {
        // The step is unusable; end at the last finite state (bootstrap).
        c.truncated = true;
        continue;
      }
      for (int j = 0; j < act_dim; ++j) {
        c.actions.push_back(static_cast<double>(actions(r, j)));
      }
      c.log_probs.push_back(static_cast<double>(log_probs(r)));
      c.rewards.push_back(task.Reward(s, a, s_next, dt));
      c.episode_steps.push_back(start_steps[i] + step);
      c.states.insert(c.states.end(), s_next.begin(), s_next.end());
      if (task.Terminated(s_next)) {
        c.terminated = true;
      } else if (c.length() >= limits[i]) {
        c.truncated = true;
      } else {
        if (static_cast<int>(still_active.size()) != r) {
          next_states.row(still_active.size()) = next_states.row(r);
        }
        still_active.push_back(i);
      }
    }
    const int kept = static_cast<int>(still_active.size());
    states = next_states.topRows(kept);
    active.swap(still_active);
  }

  // A rollout whose very first prediction was not finite has no step.
  std::erase_if(chunks,
                [](const TrajectoryChunk& c) { return c.length() == 0; });
  for (TrajectoryChunk& c : chunks) {
    double ret = 0.0;
    for (double r : c.rewards) ret += r;
    c.episode_return = ret;
    c.episode_length = c.length();
  }
  return chunks;
}

void ModelServer::ToCheckpoint(proto::Checkpoint* checkpoint,
                               int64_t buffer_from) {
  absl::MutexLock control(&control_mu_);
  JoinTrainer();
  absl::MutexLock lock(&mu_);
  WriteStateLocked(checkpoint, /*with_buffer=*/true, buffer_from);
}

void ModelServer::WriteStateLocked(proto::Checkpoint* checkpoint,
                                   bool with_buffer,
                                   int64_t buffer_from) const {
  const std::string p = kPrefix;
  checkpoint->set_kind(kKind);
  checkpoint->set_iteration(last_iteration_);
  proto::ModelServerState& state = *checkpoint->mutable_model_server_state();
  state.set_task(task_->spec().id);
  if (with_buffer) buffer_.ToCheckpoint(p + "buffer/", checkpoint, buffer_from);
  *state.mutable_rng() = rng_.ToProto();
  state.set_last_iteration(last_iteration_);
  state.set_model_version(model_version_);
  state.set_trainings_skipped(trainings_skipped_);
  state.set_has_training_model(training_model_ != nullptr);
  *state.mutable_last_training() = TrainingToProto(last_result_);
  if (training_model_ != nullptr) {
    training_model_->ToCheckpoint(p + "train_model/", checkpoint);
  }
  // The served model is a copy of the training model from the end of the
  // last training until the next one starts: saved once, not twice (on
  // Hopper each copy is 6.6 MB of every iteration's snapshot).
  if (served_ != nullptr && training_model_ != nullptr &&
      served_->SameState(*training_model_)) {
    state.set_served(proto::ModelServerState::SERVED_IS_TRAINING_MODEL);
  } else if (served_ != nullptr) {
    state.set_served(proto::ModelServerState::SERVED_OWN);
    served_->ToCheckpoint(p + "served_model/", checkpoint);
  }
}

absl::Status ModelServer::CheckHeader(
    const proto::Checkpoint& checkpoint) const {
  const TaskSpec& spec = task_->spec();
  if (checkpoint.kind() != kKind) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint of kind '", checkpoint.kind(),
                     "' is not a model server checkpoint"));
  }
  if (!checkpoint.blobs().empty()) {
    return absl::InvalidArgumentError(
        "model server checkpoint holds untyped blobs (commit e699389 and "
        "before): read it with UpgradeModelServerCheckpoint first");
  }
  const proto::ModelServerState& state = checkpoint.model_server_state();
  if (state.task() != spec.id) {
    return absl::InvalidArgumentError(
        absl::StrCat("model server checkpoint is of task '", state.task(),
                     "', this server runs '", spec.id, "'"));
  }
  return absl::OkStatus();
}

absl::Status ModelServer::FromCheckpoint(const proto::Checkpoint& checkpoint) {
  const TaskSpec& spec = task_->spec();
  const std::string p = kPrefix;
  RETURN_IF_ERROR(CheckHeader(checkpoint));
  const proto::ModelServerState& state = checkpoint.model_server_state();
  ReplayBuffer buffer(spec.model_state_dim(), spec.act_dim,
                      options_.buffer_capacity, options_.validation_fraction,
                      0);
  RETURN_IF_ERROR(buffer.FromCheckpoint(p + "buffer/", checkpoint));
  Rng rng;
  RETURN_IF_ERROR(rng.FromProto(state.rng()));
  if (state.last_iteration() < -1 || state.model_version() < 0 ||
      state.trainings_skipped() < 0) {
    return absl::InvalidArgumentError(
        "model server checkpoint has negative schedule counters");
  }
  std::unique_ptr<Model> training_model;
  std::shared_ptr<const Model> served;
  auto make_model = [&]() {
    return std::make_unique<Model>(spec.model_state_dim(), spec.act_dim,
                                   spec.translation_indices, options_.model,
                                   options_.ensemble);
  };
  if (state.has_training_model()) {
    training_model = make_model();
    RETURN_IF_ERROR(
        training_model->FromCheckpoint(p + "train_model/", checkpoint));
  }
  switch (state.served()) {
    case proto::ModelServerState::SERVED_IS_TRAINING_MODEL:
      if (training_model == nullptr) {
        return absl::InvalidArgumentError(
            "model server checkpoint serves a copy of its training model but "
            "holds none");
      }
      served = std::make_shared<const Model>(*training_model);
      break;
    case proto::ModelServerState::SERVED_OWN: {
      std::unique_ptr<Model> m = make_model();
      RETURN_IF_ERROR(m->FromCheckpoint(p + "served_model/", checkpoint));
      served = std::move(m);
      break;
    }
    case proto::ModelServerState::SERVED_NONE:
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "model server checkpoint has an unknown served model kind ",
          state.served()));
  }

  absl::MutexLock control(&control_mu_);
  JoinTrainer();
  absl::MutexLock lock(&mu_);
  buffer_ = std::move(buffer);
  rng_ = rng;
  before_iteration_ = before_added_ = -1;
  last_iteration_ = state.last_iteration();
  model_version_ = state.model_version();
  trainings_skipped_ = state.trainings_skipped();
  training_model_ = std::move(training_model);
  served_ = std::move(served);
  last_result_ = TrainingFromProto(state.last_training());
  in_flight_ = false;
  return absl::OkStatus();
}

absl::Status ModelServer::TrainFresh(const proto::Checkpoint& checkpoint) {
  const TaskSpec& spec = task_->spec();
  RETURN_IF_ERROR(CheckHeader(checkpoint));
  const proto::ModelServerState& state = checkpoint.model_server_state();
  ReplayBuffer buffer(spec.model_state_dim(), spec.act_dim,
                      options_.buffer_capacity, options_.validation_fraction,
                      0);
  RETURN_IF_ERROR(
      buffer.FromCheckpoint(std::string(kPrefix) + "buffer/", checkpoint));
  Rng rng;
  RETURN_IF_ERROR(rng.FromProto(state.rng()));
  absl::MutexLock control(&control_mu_);
  JoinTrainer();
  std::optional<TrainingJob> job;
  {
    absl::MutexLock lock(&mu_);
    std::swap(buffer_, buffer);
    const Rng kept = rng_;
    rng_ = rng;
    std::optional<TrainingJob> fresh = PrepareJob(/*reset=*/true);
    if (!fresh.has_value()) {
      std::swap(buffer_, buffer);
      rng_ = kept;
      return absl::FailedPreconditionError(
          "the checkpoint's replay buffer has no training or validation "
          "transitions to train on");
    }
    before_iteration_ = before_added_ = -1;
    last_iteration_ = state.last_iteration();
    model_version_ = 0;
    trainings_skipped_ = 0;
    training_model_ = nullptr;
    served_ = nullptr;
    in_flight_ = true;
    job = std::move(fresh);
  }
  RunJob(*std::move(job));
  return absl::OkStatus();
}

absl::Status ModelServer::Restore(const proto::Checkpoint& checkpoint) {
  const proto::ModelServerState& state = checkpoint.model_server_state();
  if (state.has_pending_iteration() && state.pending_iteration() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("model server checkpoint has pending_iteration ",
                     state.pending_iteration(), "; expected >= 0"));
  }
  RETURN_IF_ERROR(FromCheckpoint(checkpoint));
  return state.has_pending_iteration()
             ? OnPolicyIteration(state.pending_iteration())
             : absl::OkStatus();
}

}  // namespace shrinkrl
