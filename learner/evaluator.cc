#include "learner/evaluator.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <utility>

namespace shrinkrl {

namespace {

// Below the actors and the update, which share the machine's cores with
// the evaluation: it takes the time they leave idle.
constexpr int kEvalNice = 10;

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t)
      .count();
}

}  // namespace

BackgroundEvaluator::BackgroundEvaluator(std::shared_ptr<const LoadedTask> task,
                                         int64_t eval_steps, int max_unfinished,
                                         EvalRecorder recorder)
    : task_(std::move(task)),
      eval_steps_(eval_steps),
      max_unfinished_(static_cast<size_t>(std::max(max_unfinished, 1))),
      recorder_(std::move(recorder)),
      thread_([this] { Run(); }) {}

BackgroundEvaluator::~BackgroundEvaluator() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

double BackgroundEvaluator::Submit(EvalJob job) {
  const auto start = std::chrono::steady_clock::now();
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(this, &BackgroundEvaluator::HasRoom));
  queued_.push_back(std::move(job));
  return SecondsSince(start);
}

std::vector<FinishedEval> BackgroundEvaluator::Take(bool wait_all,
                                                    double* waited) {
  const auto start = std::chrono::steady_clock::now();
  absl::MutexLock lock(&mu_);
  if (wait_all) {
    mu_.Await(absl::Condition(this, &BackgroundEvaluator::AllFinished));
  }
  if (waited != nullptr) *waited = wait_all ? SecondsSince(start) : 0.0;
  return std::exchange(finished_, {});
}

std::vector<EvalJob> BackgroundEvaluator::NotTaken() const {
  absl::MutexLock lock(&mu_);
  std::vector<EvalJob> jobs;
  for (const FinishedEval& f : finished_) jobs.push_back(f.job);
  jobs.insert(jobs.end(), queued_.begin(), queued_.end());
  return jobs;
}

void BackgroundEvaluator::Run() {
  // Linux schedules threads one by one: this lowers only this thread.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), kEvalNice);
  while (true) {
    EvalJob job;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(this, &BackgroundEvaluator::HasWork));
      if (stop_) return;
      job = queued_.front();  // Stays queued (unfinished) while it runs.
    }
    absl::StatusOr<EvalResult> result =
        EvaluatePolicy(task_, job.policy, eval_steps_, job.seed);
    if (recorder_) recorder_(job);
    absl::MutexLock lock(&mu_);
    queued_.pop_front();
    finished_.push_back({std::move(job), std::move(result)});
  }
}

}  // namespace shrinkrl
