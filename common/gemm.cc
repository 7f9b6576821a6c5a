#include "common/gemm.h"

#include <Eigen/Dense>
#include <atomic>
#include <cstdlib>
#include <mutex>

#if SHRINKRL_HAVE_OPENBLAS
#include <cblas.h>
#endif

namespace shrinkrl {
namespace {

using Stride = Eigen::OuterStride<>;
template <typename Scalar>
using RowMatrix =
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <typename Scalar>
void EigenGemm(bool transpose_a, bool transpose_b, int m, int n, int k,
               const Scalar* a, int lda, const Scalar* b, int ldb, Scalar beta,
               Scalar* c, int ldc) {
  using ConstMap = Eigen::Map<const RowMatrix<Scalar>, 0, Stride>;
  Eigen::Map<RowMatrix<Scalar>, 0, Stride> out(c, m, n, Stride(ldc));
  const ConstMap a_map(a, transpose_a ? k : m, transpose_a ? m : k,
                       Stride(lda));
  const ConstMap b_map(b, transpose_b ? n : k, transpose_b ? k : n,
                       Stride(ldb));
  if (beta == Scalar(0)) {
    out.setZero();
  } else if (beta != Scalar(1)) {
    out *= beta;
  }
  if (transpose_a && transpose_b) {
    out.noalias() += a_map.transpose() * b_map.transpose();
  } else if (transpose_a) {
    out.noalias() += a_map.transpose() * b_map;
  } else if (transpose_b) {
    out.noalias() += a_map * b_map.transpose();
  } else {
    out.noalias() += a_map * b_map;
  }
}

std::atomic<bool> blas_enabled{true};

#if SHRINKRL_HAVE_OPENBLAS
void OneThread() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}
#endif

}  // namespace

void Gemm(bool transpose_a, bool transpose_b, int m, int n, int k,
          const float* a, int lda, const float* b, int ldb, float beta,
          float* c, int ldc) {
#if SHRINKRL_HAVE_OPENBLAS
  if (int64_t{m} * n * k >= kBlasMinMultiplyAdds &&
      blas_enabled.load(std::memory_order_relaxed)) {
    OneThread();
    cblas_sgemm(CblasRowMajor, transpose_a ? CblasTrans : CblasNoTrans,
                transpose_b ? CblasTrans : CblasNoTrans, m, n, k, 1.0f, a, lda,
                b, ldb, beta, c, ldc);
    return;
  }
#endif
  EigenGemm(transpose_a, transpose_b, m, n, k, a, lda, b, ldb, beta, c, ldc);
}

void Gemm(bool transpose_a, bool transpose_b, int m, int n, int k,
          const double* a, int lda, const double* b, int ldb, double beta,
          double* c, int ldc) {
  EigenGemm(transpose_a, transpose_b, m, n, k, a, lda, b, ldb, beta, c, ldc);
}

void SetBlasEnabled(bool enabled) { blas_enabled = enabled; }

bool HaveBlas() { return SHRINKRL_HAVE_OPENBLAS != 0; }

std::string BlasCoreName() {
#if SHRINKRL_HAVE_OPENBLAS
  return openblas_get_corename();
#else
  return "";
#endif
}

std::string BlasKernelAdvice() {
#if SHRINKRL_HAVE_OPENBLAS && defined(__x86_64__)
  const char* forced = std::getenv("OPENBLAS_CORETYPE");
  const std::string core = BlasCoreName();
  const bool wide = core.find("Skylake") != std::string::npos ||
                    core.find("Cooperlake") != std::string::npos ||
                    core.find("SapphireRapids") != std::string::npos;
  if (forced != nullptr && !wide && __builtin_cpu_supports("avx512f")) {
    return "OPENBLAS_CORETYPE=" + std::string(forced) +
           " in the environment keeps OpenBLAS on its " + core +
           " kernel on this AVX-512 CPU; unset it to let OpenBLAS pick its "
           "own (the dynamics model trains faster, docs/benchmarks.md)";
  }
#endif
  return "";
}

}  // namespace shrinkrl
