#include "common/fork_join_pool.h"

#include <atomic>
#include <vector>

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

TEST(ForkJoinPoolTest, EveryTaskRunsOnceOnAWorkerInRangeInEveryCall) {
  ForkJoinPool pool(3);
  ASSERT_EQ(pool.size(), 3);
  for (int call = 0; call < 200; ++call) {
    const int count = call % 37;
    std::vector<std::atomic<int>> runs(count);
    std::atomic<int> bad_worker{0};
    pool.Run(count, [&](int task, int worker) {
      runs[task].fetch_add(1);
      if (worker < 0 || worker >= pool.size()) bad_worker.fetch_add(1);
    });
    for (int i = 0; i < count; ++i) {
      ASSERT_EQ(runs[i].load(), 1) << "task " << i << " of call " << call;
    }
    ASSERT_EQ(bad_worker.load(), 0);
  }
}

TEST(ForkJoinPoolTest, RunReturnsOnlyWhenEveryTaskHasFinished) {
  ForkJoinPool pool(2);
  std::vector<int> out(64, 0);  // Plain ints: Run must publish the writes.
  pool.Run(64, [&](int task, int) {
    volatile double x = 0;
    for (int i = 0; i < 20000; ++i) x = x + i;
    out[task] = task + 1;
  });
  for (int i = 0; i < 64; ++i) EXPECT_EQ(out[i], i + 1);
}

TEST(ForkJoinPoolTest, APoolOfOneRunsTheTasksInOrderOnTheCaller) {
  ForkJoinPool pool(1);
  std::vector<int> order;
  pool.Run(5, [&](int task, int worker) {
    EXPECT_EQ(worker, 0);
    order.push_back(task);
  });
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(ForkJoinPoolTest, ZeroRequestedThreadsMeansTheMachinesAndAtLeastOne) {
  EXPECT_GE(ResolveThreads(0), 1);
  EXPECT_EQ(ResolveThreads(5), 5);
}

}  // namespace
}  // namespace shrinkrl
