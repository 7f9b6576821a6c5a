#include "common/envs/env.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/check.h"
#include "common/crc32c.h"
#include "common/envs/assets.h"
#include "common/envs/mujoco_errors.h"
#include "common/envs/tasks.h"
#include "common/file_util.h"
#include "common/status_macros.h"

namespace shrinkrl {

absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadedTask::Load(
    std::string_view id) {
  ASSIGN_OR_RETURN(const BuiltinTask* builtin, FindBuiltinTask(id));
  ASSIGN_OR_RETURN(const std::string path,
                   FindAsset(builtin->file.task.mjcf()));
  return Compile(builtin->file, path);
}

absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadedTask::LoadWithModel(
    std::string_view id, const std::string& model_path) {
  ASSIGN_OR_RETURN(const BuiltinTask* builtin, FindBuiltinTask(id));
  return Compile(builtin->file, model_path);
}

absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadedTask::LoadEnvOrFile(
    const std::string& env, const std::string& task_file) {
  if (env.empty() && task_file.empty()) {
    return absl::InvalidArgumentError(
        "no task: give --env ID (see `shrinkrl envs`) or --task FILE");
  }
  if (task_file.empty()) return Load(env);
  ASSIGN_OR_RETURN(std::shared_ptr<const LoadedTask> task,
                   LoadTaskFile(task_file));
  const TaskSpec& spec = task->spec();
  if (!env.empty() && !absl::EqualsIgnoreCase(env, spec.id) &&
      (spec.gym_id.empty() || !absl::EqualsIgnoreCase(env, spec.gym_id))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--env '", env, "' and --task '", task_file, "' (task '", spec.id,
        "') name different tasks: give one, or the file's id as --env"));
  }
  return task;
}

absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadedTask::LoadTaskFile(
    const std::string& path) {
  absl::StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cannot read task file '", path, "': ", text.status().message()));
  }
  ASSIGN_OR_RETURN(const ParsedTaskFile file, ParseTaskFile(*text, path));
  if (file.task.mjcf().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path,
                     ": mjcf: missing: expected the MJCF model file's path, "
                     "relative to the task file"));
  }
  const std::filesystem::path model_path =
      std::filesystem::path(path).parent_path() / file.task.mjcf();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(model_path, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": mjcf: no model file '", model_path.string(),
                     "' (the path is relative to the task file's folder)"));
  }
  return Compile(file, model_path.string());
}

absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadedTask::Compile(
    const ParsedTaskFile& file, const std::string& model_path) {
  std::array<char, 1024> error{};
  mjModel* model = nullptr;
  const absl::Status status = CallMujoco("loading a model", [&] {
    model = mj_loadXML(model_path.c_str(), nullptr, error.data(),
                       static_cast<int>(error.size()));
  });
  if (model == nullptr) {
    const std::string reason =
        error[0] != '\0' ? std::string(error.data()) : status.ToString();
    return absl::InvalidArgumentError(
        absl::StrCat("cannot load model file '", model_path, "' of task file '",
                     file.file_name, "': ", reason));
  }
  absl::StatusOr<std::unique_ptr<FileTask>> task =
      FileTask::Create(file, model, model_path);
  absl::StatusOr<std::string> bytes =
      task.ok() ? ReadFile(model_path) : task.status();
  if (!bytes.ok()) {
    mj_deleteModel(model);
    return bytes.status();
  }
  const TaskSpec& spec = (*task)->spec();
  const std::string identity =
      absl::StrCat(spec.id, "|", spec.obs_dim, "|", spec.act_dim, "|",
                   spec.extra_dim, "|", spec.frame_skip, "|",
                   spec.max_episode_steps, "|", *bytes, "|task|", file.text);
  const uint32_t hash = Crc32c(identity);
  return std::shared_ptr<const LoadedTask>(
      new LoadedTask(*std::move(task), model, hash));
}

LoadedTask::~LoadedTask() { mj_deleteModel(model_); }

double LoadedTask::dt() const {
  return spec().frame_skip * model_->opt.timestep;
}

Env::Env(std::shared_ptr<const LoadedTask> task, uint64_t seed,
         double reset_noise_scale)
    : task_(std::move(task)),
      data_(nullptr),
      rng_(seed),
      reset_noise_scale_(reset_noise_scale) {
  SHRINKRL_CHECK(task_ != nullptr, "Env needs a loaded task");
  SHRINKRL_CHECK(reset_noise_scale >= 0.0, "reset noise scale must be >= 0");
  const absl::Status status = CallMujoco(
      "allocating mjData", [&] { data_ = mj_makeData(task_->model()); });
  SHRINKRL_CHECK(status.ok() && data_ != nullptr, "mj_makeData failed");
  state_before_.assign(spec().model_state_dim(), 0.0);
  clipped_action_.assign(spec().act_dim, 0.0);
}

Env::~Env() { mj_deleteData(data_); }

namespace {

// Reads raw bytes of trivially copyable values (the legacy state form).
template <typename T>
bool Get(const std::string& in, size_t& offset, T* values, size_t n) {
  const size_t bytes = n * sizeof(T);
  if (offset + bytes > in.size()) return false;
  if (bytes > 0) std::memcpy(values, in.data() + offset, bytes);
  offset += bytes;
  return true;
}

}  // namespace

proto::EnvState Env::SaveState() const {
  const mjModel* m = task_->model();
  proto::EnvState s;
  s.set_nq(m->nq);
  s.set_nv(m->nv);
  s.set_na(m->na);
  s.set_nu(m->nu);
  s.mutable_qpos()->Add(data_->qpos, data_->qpos + m->nq);
  s.mutable_qvel()->Add(data_->qvel, data_->qvel + m->nv);
  s.mutable_act()->Add(data_->act, data_->act + m->na);
  s.mutable_qacc_warmstart()->Add(data_->qacc_warmstart,
                                  data_->qacc_warmstart + m->nv);
  s.mutable_ctrl()->Add(data_->ctrl, data_->ctrl + m->nu);
  s.set_time(data_->time);
  s.set_elapsed_steps(elapsed_steps_);
  s.set_needs_reset(needs_reset_);
  s.mutable_state_before()->Add(state_before_.begin(), state_before_.end());
  *s.mutable_rng() = rng_.ToProto();
  return s;
}

absl::Status Env::RestoreState(const proto::EnvState& s) {
  const mjModel* m = task_->model();
  if (s.nq() != m->nq || s.nv() != m->nv || s.na() != m->na ||
      s.nu() != m->nu) {
    return absl::InvalidArgumentError(
        absl::StrCat("environment state does not fit task '", spec().id, "'"));
  }
  for (const auto& [name, size, expected] :
       {std::tuple{"qpos", s.qpos_size(), m->nq},
        std::tuple{"qvel", s.qvel_size(), m->nv},
        std::tuple{"act", s.act_size(), m->na},
        std::tuple{"qacc_warmstart", s.qacc_warmstart_size(), m->nv},
        std::tuple{"ctrl", s.ctrl_size(), m->nu},
        std::tuple{"state_before", s.state_before_size(),
                   static_cast<int>(state_before_.size())}}) {
    if (size != expected) {
      return absl::InvalidArgumentError(
          absl::StrCat("environment state: ", name, " has ", size,
                       " entries, expected ", expected));
    }
  }
  Rng rng;
  RETURN_IF_ERROR(rng.FromProto(s.rng()));
  std::copy(s.qpos().begin(), s.qpos().end(), data_->qpos);
  std::copy(s.qvel().begin(), s.qvel().end(), data_->qvel);
  std::copy(s.act().begin(), s.act().end(), data_->act);
  std::copy(s.qacc_warmstart().begin(), s.qacc_warmstart().end(),
            data_->qacc_warmstart);
  std::copy(s.ctrl().begin(), s.ctrl().end(), data_->ctrl);
  data_->time = s.time();
  elapsed_steps_ = s.elapsed_steps();
  needs_reset_ = s.needs_reset();
  rng_ = rng;
  state_before_.assign(s.state_before().begin(), s.state_before().end());
  // Derived quantities (positions, contacts) for readers of data(); the
  // next mj_step recomputes them from the restored state anyway. mj_forward
  // may touch the warm start, so it is restored again afterwards.
  mj_forward(m, data_);
  std::copy(s.qacc_warmstart().begin(), s.qacc_warmstart().end(),
            data_->qacc_warmstart);
  return absl::OkStatus();
}

absl::Status Env::RestoreLegacyState(const std::string& bytes) {
  const mjModel* m = task_->model();
  size_t offset = 0;
  int32_t sizes[4];
  if (!Get(bytes, offset, sizes, 4) || sizes[0] != m->nq || sizes[1] != m->nv ||
      sizes[2] != m->na || sizes[3] != m->nu) {
    return absl::InvalidArgumentError(
        absl::StrCat("environment state does not fit task '", spec().id, "'"));
  }
  proto::EnvState s;
  s.set_nq(sizes[0]);
  s.set_nv(sizes[1]);
  s.set_na(sizes[2]);
  s.set_nu(sizes[3]);
  const auto doubles = [&](int n,
                           google::protobuf::RepeatedField<double>* out) {
    out->Resize(n, 0.0);
    return Get(bytes, offset, out->mutable_data(), static_cast<size_t>(n));
  };
  double time = 0.0;
  int32_t counters[2];
  if (!doubles(m->nq, s.mutable_qpos()) || !doubles(m->nv, s.mutable_qvel()) ||
      !doubles(m->na, s.mutable_act()) ||
      !doubles(m->nv, s.mutable_qacc_warmstart()) ||
      !doubles(m->nu, s.mutable_ctrl()) || !Get(bytes, offset, &time, 1) ||
      !Get(bytes, offset, counters, 2) ||
      !doubles(static_cast<int>(state_before_.size()),
               s.mutable_state_before())) {
    return absl::InvalidArgumentError("environment state is truncated");
  }
  s.set_time(time);
  s.set_elapsed_steps(counters[0]);
  s.set_needs_reset(counters[1] != 0);
  Rng rng;
  RETURN_IF_ERROR(rng.Deserialize(bytes.substr(offset)));
  *s.mutable_rng() = rng.ToProto();
  return RestoreState(s);
}

void Env::Reset(std::span<double> state) {
  const TaskSpec& spec = this->spec();
  SHRINKRL_CHECK(static_cast<int>(state.size()) == spec.model_state_dim(),
                 "Reset: state size != model_state_dim");
  const mjModel* model = task_->model();
  const absl::Status status = CallMujoco("resetting", [&] {
    mj_resetData(model, data_);
    task_->task().Reset(model, data_, reset_noise_scale_, rng_);
  });
  // qpos0 plus bounded noise is always a valid state; a failure here is a
  // broken task or model, not something the caller can recover from.
  SHRINKRL_CHECK(status.ok(), std::string(status.message()).c_str());
  task_->task().EncodeModelState(model, data_, state_before_);
  std::copy(state_before_.begin(), state_before_.end(), state.begin());
  elapsed_steps_ = 0;
  needs_reset_ = false;
}

StepResult Env::Step(std::span<const double> action,
                     std::span<double> next_state) {
  const TaskSpec& spec = this->spec();
  SHRINKRL_CHECK(static_cast<int>(action.size()) == spec.act_dim,
                 "Step: action size != act_dim");
  SHRINKRL_CHECK(static_cast<int>(next_state.size()) == spec.model_state_dim(),
                 "Step: state size != model_state_dim");
  StepResult result;
  if (needs_reset_) {
    result.status = absl::FailedPreconditionError(
        "Step called before Reset (or after a failed step) on task '" +
        spec.id + "'");
    return result;
  }
  for (int i = 0; i < spec.act_dim; ++i) {
    if (!std::isfinite(action[i])) {
      needs_reset_ = true;
      result.status = absl::InvalidArgumentError(
          absl::StrCat("task '", spec.id, "': action[", i, "] = ", action[i],
                       " is not a finite number"));
      return result;
    }
    clipped_action_[i] =
        std::clamp(action[i], spec.act_low[i], spec.act_high[i]);
  }
  const mjModel* model = task_->model();
  std::copy(clipped_action_.begin(), clipped_action_.end(), data_->ctrl);
  // MuJoCo reports each kind of warning only the first time its counter is
  // zero; clearing the counters makes every step report its own.
  std::memset(data_->warning, 0, sizeof(data_->warning));
  result.status = CallMujoco("stepping", [&] {
    for (int i = 0; i < spec.frame_skip; ++i) mj_step(model, data_);
  });
  if (result.status.ok()) {
    for (int w = 0; w < mjNWARNING; ++w) {
      if (w != mjWARN_VGEOMFULL && data_->warning[w].number > 0) {
        result.status = absl::InternalError(
            absl::StrCat("MuJoCo warning: ",
                         mju_warningText(w, data_->warning[w].lastinfo)));
        break;
      }
    }
  }
  task_->task().EncodeModelState(model, data_, next_state);
  if (result.status.ok()) {
    for (double v : next_state) {
      if (!std::isfinite(v)) {
        result.status = absl::InternalError("non-finite simulator state");
        break;
      }
    }
  }
  ++elapsed_steps_;
  if (!result.status.ok()) {
    needs_reset_ = true;
    result.status = absl::InternalError(absl::StrCat(
        "task '", spec.id, "' step ", elapsed_steps_ - 1, " is unusable (",
        result.status.message(), "); the environment must be reset"));
    return result;
  }
  const Task& task = task_->task();
  result.reward =
      task.Reward(state_before_, clipped_action_, next_state, task_->dt());
  result.terminated = task.Terminated(next_state);
  if (!result.terminated && elapsed_steps_ >= spec.max_episode_steps) {
    (spec.time_limit_terminates ? result.terminated : result.truncated) = true;
  }
  std::copy(next_state.begin(), next_state.end(), state_before_.begin());
  return result;
}

}  // namespace shrinkrl
