// The Hopper task the benchmarks share, loaded once per process.
#ifndef SHRINKRL_TESTS_BENCH_BENCH_HOPPER_H_
#define SHRINKRL_TESTS_BENCH_BENCH_HOPPER_H_

#include <memory>

#include "common/check.h"
#include "common/envs/env.h"

namespace shrinkrl {

inline std::shared_ptr<const LoadedTask> Hopper() {
  static const auto* task = [] {
    auto t = LoadedTask::Load("hopper");
    SHRINKRL_CHECK(t.ok(), "cannot load hopper");
    return new std::shared_ptr<const LoadedTask>(*t);
  }();
  return *task;
}

}  // namespace shrinkrl

#endif  // SHRINKRL_TESTS_BENCH_BENCH_HOPPER_H_
