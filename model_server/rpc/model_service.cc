#include "model_server/rpc/model_service.h"

#include <cctype>
#include <filesystem>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/check.h"
#include "common/checkpoint.h"
#include "common/rpc/rpc.h"
#include "common/rpc/tsan.h"
#include "common/status_macros.h"
#include "common/trajectory.h"
#include "common/wire.h"

namespace shrinkrl {
namespace {

// A message is cut before it would pass this size, whatever its chunk
// count, so that long horizons stay under the transport's limit.
constexpr size_t kMaxMessageBytes = rpc::kMaxMessageBytes / 4;
constexpr int kLargestSnapshotIteration = 999'999;  // "model-%06d".
constexpr absl::Duration kLogEvery = absl::Seconds(10);

// Snapshot ids are names the server made, never paths.
bool IsSnapshotId(const std::string& id) {
  constexpr char kPrefix[] = "model-";
  constexpr size_t kPrefixSize = sizeof(kPrefix) - 1;
  if (id.size() != kPrefixSize + 6 || id.compare(0, kPrefixSize, kPrefix)) {
    return false;
  }
  for (size_t i = kPrefixSize; i < id.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(id[i]))) return false;
  }
  return true;
}

// Streams the rollouts of one Imagine call. The rollouts are computed on a
// worker; writes then go out one at a time, each started from the previous
// one's OnWriteDone. Finish is called exactly once, never under mu_ (gRPC
// may run OnDone, which deletes the reactor, before Finish returns).
class ImagineReactor final
    : public grpc::ServerWriteReactor<proto::ImaginedChunks> {
 public:
  ImagineReactor(ModelService* service, const proto::ImagineRequest& request)
      : service_(service) {
    if (!service->AdmitImagine()) {
      rpc::HandOver(this);
      Finish(service->Refused(grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          absl::StrCat("Imagine: ", kMaxImagineCalls,
                       " calls are in progress, the most this server "
                       "takes at once; try again later"))));
      return;
    }
    admitted_ = true;
    absl::StatusOr<ImagineRequest> r = FromWire(service->spec(), request);
    if (!r.ok()) {
      rpc::HandOver(this);
      Finish(service->Refused(rpc::ToGrpc(r.status())));
      return;
    }
    r->cancelled = &cancelled_flag_;
    service->SubmitImagine([this, service, r = *std::move(r)] {
      OnComputed(service->core().Imagine(r));
    });
  }

  void OnWriteDone(bool ok) override {
    rpc::TakeBack(this);
    if (!ok) {
      rpc::HandOver(this);
      Finish(grpc::Status(grpc::StatusCode::CANCELLED,
                          "Imagine: the stream broke while writing"));
      return;
    }
    NextWrite();
  }
  // The client cancelled or its deadline passed: the rollouts stop too.
  void OnCancel() override {
    cancelled_flag_.store(true);
    {
      absl::MutexLock lock(&mu_);
      cancelled_ = true;
    }
    rpc::HandOver(this);  // Before OnDone.
  }
  void OnDone() override {
    rpc::TakeBack(this);
    if (admitted_) service_->ReleaseImagine();
    delete this;
  }

 private:
  void OnComputed(absl::StatusOr<std::vector<TrajectoryChunk>> result) {
    if (!result.ok()) {
      rpc::HandOver(this);
      Finish(service_->Refused(rpc::ToGrpc(result.status())));
      return;
    }
    std::vector<proto::ImaginedChunks> messages;
    size_t bytes = 0;
    for (const TrajectoryChunk& chunk : *result) {
      proto::TrajectoryChunk wire;
      ToProto(chunk, &wire);
      const size_t size = wire.ByteSizeLong();
      if (messages.empty() ||
          messages.back().chunks_size() >= kImaginedChunksPerMessage ||
          (bytes + size > kMaxMessageBytes &&
           messages.back().chunks_size() > 0)) {
        messages.emplace_back();
        bytes = 0;
      }
      *messages.back().add_chunks() = std::move(wire);
      bytes += size;
    }
    {
      absl::MutexLock lock(&mu_);
      messages_ = std::move(messages);
    }
    NextWrite();
  }

  void NextWrite() {
    const proto::ImaginedChunks* next = nullptr;
    bool cancelled = false;
    {
      absl::MutexLock lock(&mu_);
      cancelled = cancelled_;
      if (!cancelled && next_ < messages_.size()) next = &messages_[next_++];
    }
    rpc::HandOver(this);
    if (cancelled) {
      Finish(grpc::Status(grpc::StatusCode::CANCELLED,
                          "Imagine: cancelled by the client"));
    } else if (next != nullptr) {
      StartWrite(next);
    } else {
      Finish(grpc::Status::OK);
    }
  }

  ModelService* const service_;
  bool admitted_ = false;
  std::atomic<bool> cancelled_flag_{false};  // Read by the core's Imagine.
  absl::Mutex mu_;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<proto::ImaginedChunks> messages_ ABSL_GUARDED_BY(mu_);
  size_t next_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace

absl::StatusOr<ImagineRequest> FromWire(const TaskSpec& spec,
                                        const proto::ImagineRequest& request) {
  if (request.env_id() != spec.id) {
    return absl::InvalidArgumentError(
        absl::StrCat("Imagine: env_id '", rpc::PeerText(request.env_id()),
                     "' but this model server serves '", spec.id, "'"));
  }
  ImagineRequest r;
  r.policy = FromProto(request.policy());
  r.num_steps = request.num_steps();
  r.horizon = request.horizon();
  r.seed = request.seed();
  r.start_from_newest = request.start_from_newest();
  return r;
}

ModelService::ModelService(std::shared_ptr<const LoadedTask> task,
                           std::unique_ptr<ModelServer> core,
                           std::string state_dir, std::string auth_token,
                           int64_t keep_every)
    : task_(std::move(task)),
      core_(std::move(core)),
      state_dir_(std::move(state_dir)),
      auth_token_(std::move(auth_token)),
      files_(state_dir_, keep_every) {
  SHRINKRL_CHECK(task_ != nullptr && core_ != nullptr,
                 "ModelService needs a task and a core");
}

ModelService::~ModelService() = default;

WorkerPool::WorkerPool(int threads) {
  threads_.reserve(threads);
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Loop(); });
}

WorkerPool::~WorkerPool() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  cv_.SignalAll();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::Submit(std::function<void()> work) {
  {
    absl::MutexLock lock(&mu_);
    queue_.push_back(std::move(work));
  }
  cv_.Signal();
}

void WorkerPool::Loop() {
  for (;;) {
    std::function<void()> work;
    {
      absl::MutexLock lock(&mu_);
      while (queue_.empty() && !stopping_) cv_.Wait(&mu_);
      // Queued work still runs at shutdown: each item finishes an RPC.
      if (queue_.empty()) return;
      work = std::move(queue_.front());
      queue_.pop_front();
    }
    work();
  }
}

bool ModelService::AdmitImagine() {
  if (imagine_in_progress_.fetch_add(1) < kMaxImagineCalls) return true;
  imagine_in_progress_.fetch_sub(1);
  return false;
}

std::string ModelService::SnapshotPath(const std::string& id) const {
  return (std::filesystem::path(state_dir_) / (id + ".ckpt")).string();
}

absl::StatusOr<std::string> ModelService::RestoreNewest() {
  for (const std::string& path : CheckpointFiles(state_dir_, "model")) {
    const std::string id = std::filesystem::path(path).stem().string();
    if (!IsSnapshotId(id)) continue;
    absl::StatusOr<proto::Checkpoint> checkpoint = ModelStateFiles::Read(path);
    if (!checkpoint.ok()) {
      rpc::Log("skipped %s: %s", path, checkpoint.status().message());
      continue;
    }
    if (absl::Status s = core_->Restore(*checkpoint); !s.ok()) {
      return absl::FailedPreconditionError(
          absl::StrCat("--state-dir '", state_dir_, "': its newest snapshot ",
                       path, " is not this server's (", s.message(),
                       "); give this task an empty --state-dir"));
    }
    files_.Restored(*checkpoint);
    absl::MutexLock sequence(&sequence_mu_);
    restored_at_start_ = id;
    return id;
  }
  return std::string();
}

grpc::ServerUnaryReactor* ModelService::AddTransitions(
    grpc::CallbackServerContext* context,
    const proto::AddTransitionsRequest* request,
    proto::AddTransitionsReply* reply) {
  if (grpc::Status s = rpc::Authorize(*context, auth_token_); !s.ok()) {
    return rpc::RefusedUnary(context, Refused(s));
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  control_workers_.Submit([this, reactor, request, reply] {
    const absl::Status status = DoAddTransitions(*request, reply);
    if (!status.ok()) rpc::Log("AddTransitions failed: %s", status.ToString());
    reactor->Finish(Refused(rpc::ToGrpc(status)));
  });
  return reactor;
}

absl::StatusOr<std::vector<TrajectoryChunk>> CheckTransitions(
    const TaskSpec& spec, const proto::AddTransitionsRequest& request) {
  const int64_t iteration = request.iteration();
  std::vector<TrajectoryChunk> chunks;
  chunks.reserve(request.chunks_size());
  for (int i = 0; i < request.chunks_size(); ++i) {
    const proto::TrajectoryChunk& wire = request.chunks(i);
    if (wire.env_id() != spec.id) {
      return absl::InvalidArgumentError(absl::StrCat(
          "AddTransitions(iteration ", iteration, ") chunk ", i, ": env_id '",
          rpc::PeerText(wire.env_id()), "' but this model server serves '",
          spec.id, "'; nothing was added"));
    }
    TrajectoryChunk chunk = FromProto(wire);
    if (absl::Status s =
            ValidateChunk(chunk, spec.model_state_dim(), spec.act_dim);
        !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("AddTransitions(iteration ", iteration, ") chunk ", i,
                       ": ", s.message(), "; nothing was added"));
    }
    chunks.push_back(std::move(chunk));
  }
  return chunks;
}

absl::Status ModelService::DoAddTransitions(
    const proto::AddTransitionsRequest& request,
    proto::AddTransitionsReply* reply) {
  const int64_t iteration = request.iteration();
  // Everything is checked before anything is added, so a rejected request
  // (or a retried one that had arrived) leaves the buffer as it was.
  ASSIGN_OR_RETURN(const std::vector<TrajectoryChunk> chunks,
                   CheckTransitions(task_->spec(), request));
  int64_t steps = 0;
  for (const TrajectoryChunk& chunk : chunks) steps += chunk.length();
  absl::MutexLock sequence(&sequence_mu_);
  const int64_t last = core_->Status().last_iteration;
  if (iteration < 0 || iteration > kLargestSnapshotIteration) {
    return absl::InvalidArgumentError(absl::StrCat(
        "AddTransitions(iteration ", iteration, "): iterations must be in 0..",
        kLargestSnapshotIteration, "; nothing was added"));
  }
  if (learner_iteration_.has_value() && iteration != *learner_iteration_ + 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("AddTransitions(iteration ", iteration,
                     "): the next iteration is ", *learner_iteration_ + 1,
                     " (iterations come from the learner, one after another); "
                     "nothing was added"));
  }
  if (!learner_iteration_.has_value() && iteration <= last) {
    other_run_ = true;
    return absl::FailedPreconditionError(absl::StrCat(
        "AddTransitions(iteration ", iteration, "): this model server ",
        "restored ", restored_at_start_, " (iteration ", last,
        ") from its --state-dir '", state_dir_,
        "' at start, so this iteration is not of the run that wrote it; give "
        "a new run an empty --state-dir; nothing was added"));
  }
  if (!restored_at_start_.empty()) {
    rpc::Log("iteration %d continues from %s (iteration %d)%s", iteration,
             restored_at_start_, last,
             iteration > last + 1
                 ? absl::StrFormat("; iterations %d..%d are not in the buffer",
                                   last + 1, iteration - 1)
                 : "");
    restored_at_start_.clear();
  }
  for (const TrajectoryChunk& chunk : chunks) {
    RETURN_IF_ERROR(core_->AddTransitions(chunk));
  }
  // The state before this iteration's training is what its snapshot
  // saves, so that Snapshot need not wait for the training (which Restore
  // re-runs).
  auto before = std::make_unique<proto::Checkpoint>();
  RETURN_IF_ERROR(core_->OnPolicyIteration(iteration, before.get()));
  learner_iteration_ = iteration;
  {
    absl::MutexLock lock(&before_mu_);
    before_ = std::move(before);
    before_iteration_ = iteration;
  }
  const ModelServerStatus status = core_->Status();
  reply->set_buffer_size(status.buffer_size);

  absl::MutexLock lock(&log_mu_);
  added_since_log_ += steps;
  const absl::Time now = absl::Now();
  if (now - last_log_ >= kLogEvery) {
    rpc::Log(
        "iteration %d: %d transitions added since the last report; buffer "
        "%d, model version %d%s",
        iteration, added_since_log_, status.buffer_size, status.model_version,
        status.has_model
            ? absl::StrFormat(", validation loss %.4g (zero-delta %.4g)",
                              status.val_loss, status.zero_delta_val_loss)
            : std::string(", no model yet"));
    last_log_ = now;
    added_since_log_ = 0;
  }
  return absl::OkStatus();
}

grpc::ServerWriteReactor<proto::ImaginedChunks>* ModelService::Imagine(
    grpc::CallbackServerContext* context,
    const proto::ImagineRequest* request) {
  if (grpc::Status s = rpc::Authorize(*context, auth_token_); !s.ok()) {
    return rpc::RefusedWriter<proto::ImaginedChunks>(Refused(s));
  }
  return new ImagineReactor(this, *request);
}

grpc::ServerUnaryReactor* ModelService::Status(
    grpc::CallbackServerContext* context,
    const proto::ModelStatusRequest* /*request*/, proto::ModelStatus* reply) {
  if (grpc::Status s = rpc::Authorize(*context, auth_token_); !s.ok()) {
    return rpc::RefusedUnary(context, Refused(s));
  }
  // The core's Status only takes a short lock: answered inline.
  const ModelServerStatus s = core_->Status();
  reply->set_env_id(task_->spec().id);
  reply->set_has_model(s.has_model);
  reply->set_model_version(s.model_version);
  reply->set_train_loss(s.train_loss);
  reply->set_val_loss(s.val_loss);
  reply->set_zero_delta_val_loss(s.zero_delta_val_loss);
  reply->set_buffer_size(s.buffer_size);
  reply->set_transitions_added(s.transitions_added);
  reply->set_training_in_flight(s.training_in_flight);
  reply->set_last_iteration(s.last_iteration);
  reply->set_trainings_skipped(s.trainings_skipped);
  reply->set_imagine_in_progress(imagine_in_progress_.load());
  reply->set_refused_calls(refused_calls_.load());
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* ModelService::Snapshot(
    grpc::CallbackServerContext* context, const proto::SnapshotRequest* request,
    proto::SnapshotReply* reply) {
  if (grpc::Status s = rpc::Authorize(*context, auth_token_); !s.ok()) {
    return rpc::RefusedUnary(context, Refused(s));
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  control_workers_.Submit([this, reactor, request, reply] {
    const absl::Status status = DoSnapshot(*request, reply);
    if (!status.ok()) rpc::Log("Snapshot failed: %s", status.ToString());
    reactor->Finish(Refused(rpc::ToGrpc(status)));
  });
  return reactor;
}

absl::Status ModelService::DoSnapshot(const proto::SnapshotRequest& request,
                                      proto::SnapshotReply* reply) {
  const int64_t iteration = request.iteration();
  if (iteration < 0 || iteration > kLargestSnapshotIteration) {
    return absl::InvalidArgumentError(absl::StrCat("Snapshot(iteration ",
                                                   iteration, "): expected 0..",
                                                   kLargestSnapshotIteration));
  }
  // Only the learner's last iteration: a snapshot of any other id would
  // name a state it is not, and pruning by id could drop the snapshots the
  // learner's checkpoints name. A fresh process (restarted between the
  // learner's AddTransitions and its Snapshot) saves the state it has under
  // the learner's id if that comes after its state's iteration: that is the
  // state the learner's checkpoint then truly has.
  const std::string id = absl::StrFormat("model-%06d", iteration);
  {
    absl::MutexLock sequence(&sequence_mu_);
    // Killed after writing this snapshot and before answering: the retry
    // is answered with the snapshot this process restored, its state.
    if (!learner_iteration_.has_value() && !other_run_ &&
        restored_at_start_ == id) {
      learner_iteration_ = iteration;
      restored_at_start_.clear();
      reply->set_id(id);
      rpc::Log(
          "snapshot %s was written before this process started; answered with "
          "it",
          id);
      return absl::OkStatus();
    }
    const int64_t last = core_->Status().last_iteration;
    if (learner_iteration_.has_value() ? iteration != *learner_iteration_
                                       : iteration <= last) {
      return absl::FailedPreconditionError(absl::StrCat(
          "Snapshot(iteration ", iteration, "): ",
          learner_iteration_.has_value()
              ? absl::StrCat("the learner's last iteration here is ",
                             *learner_iteration_,
                             "; only that one can be snapshotted")
              : absl::StrCat("this model server's state is of iteration ", last,
                             "; a snapshot must be of a later one")));
    }
    learner_iteration_ = iteration;
    restored_at_start_.clear();
  }
  proto::Checkpoint checkpoint;
  {
    absl::MutexLock lock(&before_mu_);
    if (before_ != nullptr && before_iteration_ == iteration &&
        core_->Status().last_iteration == iteration) {
      // Taken, not copied (13 MB on Hopper): a second snapshot of this
      // iteration saves the state as it is then, below. Completed with the
      // buffer as it is, unless it changed since (then the whole state
      // after the training is saved below).
      checkpoint = std::move(*before_);
      before_.reset();
      if (!core_->CompleteState(&checkpoint, files_.BufferFrom()).ok()) {
        checkpoint.Clear();
      }
    }
  }
  if (checkpoint.kind().empty()) {
    // Waits for a training in flight.
    core_->ToCheckpoint(&checkpoint, files_.BufferFrom());
  }
  checkpoint.set_iteration(iteration);
  RETURN_IF_ERROR(files_.Write(iteration, std::move(checkpoint)));
  reply->set_id(id);
  rpc::Log("snapshot %s written to %s", id, SnapshotPath(id));
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* ModelService::Restore(
    grpc::CallbackServerContext* context, const proto::RestoreRequest* request,
    proto::RestoreReply* /*reply*/) {
  if (grpc::Status s = rpc::Authorize(*context, auth_token_); !s.ok()) {
    return rpc::RefusedUnary(context, Refused(s));
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  control_workers_.Submit([this, reactor, request] {
    const absl::Status status = DoRestore(*request);
    if (!status.ok()) rpc::Log("Restore failed: %s", status.ToString());
    reactor->Finish(Refused(rpc::ToGrpc(status)));
  });
  return reactor;
}

absl::Status ModelService::DoRestore(const proto::RestoreRequest& request) {
  const std::string& id = request.id();
  if (!IsSnapshotId(id)) {
    return absl::InvalidArgumentError(
        absl::StrCat("Restore: '", rpc::PeerText(id),
                     "' is not a snapshot id; expected model-NNNNNN as "
                     "Snapshot returned it"));
  }
  const std::string path = SnapshotPath(id);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return absl::NotFoundError(
        absl::StrCat("Restore: no snapshot '", id, "' in the state directory '",
                     state_dir_, "' (the newest three are kept)"));
  }
  ASSIGN_OR_RETURN(const proto::Checkpoint checkpoint,
                   ModelStateFiles::Read(path));
  RETURN_IF_ERROR(core_->Restore(checkpoint));
  files_.Restored(checkpoint);
  {
    absl::MutexLock sequence(&sequence_mu_);
    // The next iteration follows the snapshot's (its id's: a snapshot a
    // fresh process wrote holds an earlier state).
    learner_iteration_ = checkpoint.iteration();
    restored_at_start_.clear();
  }
  {
    absl::MutexLock lock(&before_mu_);
    before_.reset();
    before_iteration_ = -1;
  }
  const ModelServerStatus s = core_->Status();
  rpc::Log("restored %s: buffer %d, model version %d, last iteration %d", id,
           s.buffer_size, s.model_version, s.last_iteration);
  return absl::OkStatus();
}

}  // namespace shrinkrl
