// A fixed set of threads that run the tasks of one call at a time. The
// caller's thread works too, and Run returns when every task is done.
// Which worker runs which task varies from call to call: a task's result
// must depend only on its index, and a worker's index only names its
// scratch space. One caller at a time; the pool itself is not copied.
#ifndef SHRINKRL_COMMON_FORK_JOIN_POOL_H_
#define SHRINKRL_COMMON_FORK_JOIN_POOL_H_

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/functional/function_ref.h"
#include "absl/synchronization/mutex.h"

namespace shrinkrl {

class ForkJoinPool {
 public:
  // `threads` >= 1 workers: the caller's thread and threads - 1 of its own.
  explicit ForkJoinPool(int threads);
  ~ForkJoinPool();
  ForkJoinPool(const ForkJoinPool&) = delete;
  ForkJoinPool& operator=(const ForkJoinPool&) = delete;

  int size() const { return static_cast<int>(threads_.size()) + 1; }

  // Runs task(i, worker) once for each i in [0, count), worker in
  // [0, size()), tasks in index order per worker; returns when all are done.
  void Run(int count, absl::FunctionRef<void(int task, int worker)> task);

 private:
  void Work(int worker);
  void Loop(int worker);

  absl::Mutex mu_;
  int64_t generation_ ABSL_GUARDED_BY(mu_) = 0;  // One per Run.
  int busy_ ABSL_GUARDED_BY(mu_) = 0;            // Own threads in this Run.
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  // The current Run's; set before its generation is published.
  int count_ = 0;
  absl::FunctionRef<void(int, int)>* task_ = nullptr;
  std::atomic<int> next_{0};
  std::vector<std::thread> threads_;
};

// The threads a process may use for work it spreads out: `requested`, or
// with 0, the machine's hardware threads (at least 1).
int ResolveThreads(int requested);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_FORK_JOIN_POOL_H_
