// Start-up check that the CPU can run a binary built for x86-64-v3.
//
// Built without -march flags and run as an early constructor, so that a
// machine without AVX2/FMA gets a clear message instead of SIGILL somewhere
// inside Eigen.
#include <cstdio>
#include <cstdlib>

namespace {

#if defined(SHRINKRL_X86_64_V3) && (defined(__x86_64__) || defined(_M_X64))
__attribute__((constructor(101))) void CheckCpuSupportsX8664V3() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
      __builtin_cpu_supports("bmi2")) {
    return;
  }
  std::fprintf(stderr,
               "shrinkrl: this binary was built for x86-64-v3 (AVX2, FMA, "
               "BMI2) and this CPU lacks them.\nRebuild with "
               "-DSHRINKRL_PORTABLE=ON for a portable build.\n");
  std::_Exit(2);
}
#endif

}  // namespace
