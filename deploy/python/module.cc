// shrinkrl._core: the C++ side of the Python module (deploy/python/shrinkrl/
// holds the Python side and the API users see). Arrays cross as NumPy arrays
// of float64 (bool for flags); the GIL is released while environments step,
// and each object serializes its own calls.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/envs/tasks.h"
#include "deploy/cli/inputs.h"
#include "deploy/python/vector_env.h"

namespace py = pybind11;

namespace shrinkrl {
extern const char kGitCommit[];  // learner/git_commit.cmake.
}

namespace shrinkrl::python {
namespace {

// A Status as the Python exception of its kind; returns when OK.
void ThrowIfError(const absl::Status& s) {
  if (s.ok()) return;
  const std::string message(s.message());
  switch (s.code()) {
    case absl::StatusCode::kNotFound:
      PyErr_SetString(PyExc_FileNotFoundError, message.c_str());
      throw py::error_already_set();
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      throw py::value_error(message);
    default:
      throw std::runtime_error(message);
  }
}

template <typename T>
T ValueOrThrow(absl::StatusOr<T> v) {
  ThrowIfError(v.status());
  return *std::move(v);
}

struct TaskHandle {
  std::shared_ptr<const LoadedTask> task;
};

// `name` is a task file when it names an existing file or ends in
// .textproto, else a built-in task id or Gym id.
TaskHandle LoadTask(const std::string& name) {
  std::error_code ec;
  const bool is_file = std::filesystem::is_regular_file(name, ec) ||
                       name.ends_with(".textproto");
  if (is_file) {
    if (!std::filesystem::exists(name, ec)) {
      PyErr_SetString(PyExc_FileNotFoundError,
                      absl::StrCat("task: no task file '", name, "'").c_str());
      throw py::error_already_set();
    }
    return {ValueOrThrow(LoadedTask::LoadTaskFile(name))};
  }
  if (absl::StatusOr<const BuiltinTask*> found = FindBuiltinTask(name);
      !found.ok()) {
    throw py::value_error(absl::StrCat("task: ", found.status().message(),
                                       "; or a task file's path"));
  }
  return {ValueOrThrow(LoadedTask::Load(name))};
}

py::dict SpecDict(const TaskSpec& s) {
  py::dict d;
  d["id"] = s.id;
  d["gym_id"] = s.gym_id;
  d["obs_dim"] = s.obs_dim;
  d["act_dim"] = s.act_dim;
  d["model_state_dim"] = s.model_state_dim();
  d["frame_skip"] = s.frame_skip;
  d["max_episode_steps"] = s.max_episode_steps;
  d["act_low"] = s.act_low;
  d["act_high"] = s.act_high;
  return d;
}

// `array` as a C-contiguous float64 array of exactly `shape` with finite
// values: float32 is converted, anything else is refused.
py::array_t<double, py::array::c_style> Checked(
    const py::array& array, const std::string& name,
    const std::vector<py::ssize_t>& shape) {
  auto shape_text = [](auto begin, auto end) {
    std::vector<std::string> dims;
    for (auto it = begin; it != end; ++it) dims.push_back(absl::StrCat(*it));
    return absl::StrCat("(", absl::StrJoin(dims, ", "),
                        dims.size() == 1 ? ",)" : ")");
  };
  const std::string expected = absl::StrCat(
      "a float64 array of shape ", shape_text(shape.begin(), shape.end()));
  const char kind = array.dtype().kind();
  if (kind != 'f' || (array.itemsize() != 8 && array.itemsize() != 4)) {
    throw py::value_error(absl::StrCat(name, ": expected ", expected,
                                       ", got dtype ",
                                       std::string(py::str(array.dtype()))));
  }
  const std::vector<py::ssize_t> got(array.shape(),
                                     array.shape() + array.ndim());
  if (got != shape) {
    throw py::value_error(absl::StrCat(name, ": expected ", expected,
                                       ", got shape ",
                                       shape_text(got.begin(), got.end())));
  }
  auto values = py::array_t<double, py::array::c_style>::ensure(array);
  if (!values) throw py::error_already_set();
  const double* v = values.data();
  for (py::ssize_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw py::value_error(absl::StrCat(name, ": element ", i, " is ", v[i],
                                         "; expected finite values"));
    }
  }
  return values;
}

class PyVectorEnv {
 public:
  PyVectorEnv(const TaskHandle& task, int num_envs, uint64_t seed,
              double reset_noise, int num_threads) {
    if (num_envs < 1) {
      throw py::value_error(
          absl::StrCat("num_envs: expected >= 1, got ", num_envs));
    }
    if (num_threads < 0) {
      throw py::value_error(
          absl::StrCat("num_threads: expected >= 0, got ", num_threads));
    }
    if (!(reset_noise >= 0) || !std::isfinite(reset_noise)) {
      throw py::value_error(absl::StrCat(
          "reset_noise: expected a finite value >= 0, got ", reset_noise));
    }
    env_ = std::make_unique<VectorEnv>(task.task, num_envs, seed, reset_noise,
                                       num_threads);
  }

  py::array_t<double> Reset(std::optional<uint64_t> seed) {
    py::array_t<double> obs({env_->num_envs(), env_->spec().obs_dim});
    std::span<double> out(obs.mutable_data(), obs.size());
    {
      py::gil_scoped_release release;         // Before the lock: its holder
      std::lock_guard<std::mutex> lock(mu_);  // needs the GIL to return.
      env_->Reset(seed, out);
    }
    return obs;
  }

  py::tuple Step(const py::array& actions) {
    const int n = env_->num_envs();
    const auto a = Checked(actions, "actions", {n, env_->spec().act_dim});
    py::array_t<double> obs({n, env_->spec().obs_dim});
    py::array_t<double> rewards(n);
    py::array_t<bool> terminated(n), truncated(n), failed(n);
    std::span<const double> in(a.data(), a.size());
    std::span<double> o(obs.mutable_data(), obs.size()),
        r(rewards.mutable_data(), n);
    std::span<bool> te(terminated.mutable_data(), n),
        tr(truncated.mutable_data(), n), f(failed.mutable_data(), n);
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mu_);
      env_->Step(in, o, r, te, tr, f);
    }
    return py::make_tuple(obs, rewards, terminated, truncated, failed);
  }

  int num_envs() const { return env_->num_envs(); }
  int num_threads() const { return env_->num_threads(); }
  py::dict spec() const { return SpecDict(env_->spec()); }

 private:
  std::mutex mu_;
  std::unique_ptr<VectorEnv> env_;
};

class PyPolicy {
 public:
  explicit PyPolicy(const std::string& path) {
    cli::RunPolicy run = ValueOrThrow(cli::LoadRunPolicy(path, ""));
    file_ = run.file;
    warning_ = run.warning;
    spec_ = SpecDict(run.task->spec());
    policy_ = ValueOrThrow(MeanPolicy::Create(run.snapshot));
  }

  py::array_t<double> Act(const py::array& obs) {
    if (obs.ndim() != 2) {
      throw py::value_error(absl::StrCat(
          "obs: expected a float64 array of shape (batch, ", policy_->obs_dim(),
          "), got ", obs.ndim(), " dimensions"));
    }
    const py::ssize_t rows = obs.shape(0);
    const auto o = Checked(obs, "obs", {rows, policy_->obs_dim()});
    py::array_t<double> actions({rows, py::ssize_t{policy_->act_dim()}});
    std::span<const double> in(o.data(), o.size());
    std::span<double> out(actions.mutable_data(), actions.size());
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mu_);
      policy_->Act(in, out);
    }
    return actions;
  }

  const std::string& file() const { return file_; }
  const std::string& warning() const { return warning_; }
  py::dict spec() const { return spec_; }
  int64_t version() const { return policy_->snapshot().version; }
  std::vector<int> hidden() const { return policy_->snapshot().hidden; }
  std::vector<double> action_std() const { return policy_->action_std(); }

 private:
  std::mutex mu_;
  std::string file_, warning_;
  py::dict spec_;
  std::unique_ptr<MeanPolicy> policy_;
};

}  // namespace
}  // namespace shrinkrl::python

PYBIND11_MODULE(_core, m) {
  using namespace shrinkrl::python;
  m.doc() = "The C++ core of shrinkrl's Python module (use `shrinkrl`).";
  m.attr("version") = SHRINKRL_VERSION;
  m.attr("commit") = py::str(static_cast<const char*>(shrinkrl::kGitCommit));
  py::class_<TaskHandle>(m, "Task").def_property_readonly(
      "spec", [](const TaskHandle& t) { return SpecDict(t.task->spec()); });
  m.def("load_task", &LoadTask, py::arg("name"),
        "A built-in task id or Gym id (any case), or a task file's path.");
  m.def("builtin_tasks", [] {
    py::list out;
    for (const shrinkrl::BuiltinTask& t : shrinkrl::BuiltinTasks()) {
      out.append(SpecDict(LoadTask(t.file.task.id()).task->spec()));
    }
    return out;
  });
  py::class_<PyVectorEnv>(m, "VectorEnv")
      .def(py::init<const TaskHandle&, int, uint64_t, double, int>(),
           py::arg("task"), py::arg("num_envs"), py::arg("seed"),
           py::arg("reset_noise"), py::arg("num_threads"))
      .def("reset", &PyVectorEnv::Reset, py::arg("seed"))
      .def("step", &PyVectorEnv::Step, py::arg("actions"))
      .def_property_readonly("num_envs", &PyVectorEnv::num_envs)
      .def_property_readonly("num_threads", &PyVectorEnv::num_threads)
      .def_property_readonly("spec", &PyVectorEnv::spec);
  py::class_<PyPolicy>(m, "Policy")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def("act", &PyPolicy::Act, py::arg("obs"))
      .def_property_readonly("file", &PyPolicy::file)
      .def_property_readonly("warning", &PyPolicy::warning)
      .def_property_readonly("spec", &PyPolicy::spec)
      .def_property_readonly("version", &PyPolicy::version)
      .def_property_readonly("hidden", &PyPolicy::hidden)
      .def_property_readonly("action_std", &PyPolicy::action_std);
}
