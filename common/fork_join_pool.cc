#include "common/fork_join_pool.h"

#include <algorithm>

namespace shrinkrl {

ForkJoinPool::ForkJoinPool(int threads) {
  for (int w = 1; w < std::max(threads, 1); ++w) {
    threads_.emplace_back([this, w] { Loop(w); });
  }
}

ForkJoinPool::~ForkJoinPool() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  for (std::thread& t : threads_) t.join();
}

void ForkJoinPool::Run(int count,
                       absl::FunctionRef<void(int task, int worker)> task) {
  if (threads_.empty() || count <= 1) {
    for (int i = 0; i < count; ++i) task(i, 0);
    return;
  }
  {
    absl::MutexLock lock(&mu_);
    count_ = count;
    task_ = &task;
    next_.store(0, std::memory_order_relaxed);
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  Work(0);
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](int* busy) { return *busy == 0; }, &busy_));
  task_ = nullptr;
}

void ForkJoinPool::Work(int worker) {
  for (int i = next_.fetch_add(1, std::memory_order_relaxed); i < count_;
       i = next_.fetch_add(1, std::memory_order_relaxed)) {
    (*task_)(i, worker);
  }
}

void ForkJoinPool::Loop(int worker) {
  int64_t seen = 0;
  while (true) {
    {
      absl::MutexLock lock(&mu_);
      auto ready = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
        return stop_ || generation_ != seen;
      };
      mu_.Await(absl::Condition(&ready));
      if (stop_) return;
      seen = generation_;
    }
    Work(worker);
    absl::MutexLock lock(&mu_);
    --busy_;
  }
}

int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

}  // namespace shrinkrl
