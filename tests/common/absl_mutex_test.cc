// The locking patterns shrinkrl's servers use (absl::MutexLock around shared
// fields; a CondVar hand-off with WaitWithTimeout), on plain fields. In any
// build they check the values; in the TSan tree (-DSHRINKRL_SANITIZE=thread)
// they fail with a data-race report unless tests/sanitizers/tsan_absl_mutex.cc
// tells TSan about Debian's uninstrumented absl::Mutex.
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

TEST(AbslMutexTest, ThreadsTakingTurnsUnderAMutexSeeEachOthersWrites) {
  constexpr int kThreads = 4;
  constexpr int kRounds = 2000;
  absl::Mutex mu;
  long counter = 0;  // Plain on purpose: only the mutex orders the threads.
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < kRounds; ++i) {
        absl::MutexLock lock(&mu);
        ++counter;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  absl::MutexLock lock(&mu);
  EXPECT_EQ(counter, kThreads * kRounds);
}

TEST(AbslMutexTest, ACondVarHandOffPassesThePayload) {
  constexpr int kItems = 200;
  absl::Mutex mu;
  absl::CondVar cv;
  std::vector<int> queue;  // Guarded by mu.
  bool done = false;
  long sum = 0;
  std::thread consumer([&] {
    absl::MutexLock lock(&mu);
    while (!done || !queue.empty()) {
      if (queue.empty()) {
        cv.WaitWithTimeout(&mu, absl::Milliseconds(100));
        continue;
      }
      sum += queue.back();
      queue.pop_back();
    }
  });
  for (int i = 1; i <= kItems; ++i) {
    absl::MutexLock lock(&mu);
    queue.push_back(i);
    cv.Signal();
  }
  {
    absl::MutexLock lock(&mu);
    done = true;
    cv.SignalAll();
  }
  consumer.join();
  EXPECT_EQ(sum, kItems * (kItems + 1) / 2);
}

}  // namespace
}  // namespace shrinkrl
