// The matrix products of the MLPs: C = op(A)·op(B) + beta·C on contiguous
// row-major matrices. Large single-precision products go to OpenBLAS's
// cblas_sgemm (when the build found it: its kernels are picked at run time
// for the CPU, AVX-512 included, which the x86-64-v3 Eigen build cannot
// use); small ones and double precision stay with Eigen, which is faster
// there and keeps the finite-difference tests independent of the BLAS.
//
// Thread-safe. OpenBLAS is held to one thread per call (set once, before
// the first product): the processes run their own threads, and one thread
// keeps every product's summation order, so results repeat exactly on one
// machine.
#ifndef SHRINKRL_COMMON_GEMM_H_
#define SHRINKRL_COMMON_GEMM_H_

#include <cstdint>
#include <string>

namespace shrinkrl {

// Products with at least this many multiply-adds (m·n·k) use the BLAS.
inline constexpr int64_t kBlasMinMultiplyAdds = int64_t{1} << 16;

// C (m x n, leading dimension ldc) = op(A) (m x k) · op(B) (k x n) + beta·C,
// where op(X) is X or its transpose; lda/ldb are the row strides of A and B
// as stored.
void Gemm(bool transpose_a, bool transpose_b, int m, int n, int k,
          const float* a, int lda, const float* b, int ldb, float beta,
          float* c, int ldc);
void Gemm(bool transpose_a, bool transpose_b, int m, int n, int k,
          const double* a, int lda, const double* b, int ldb, double beta,
          double* c, int ldc);

// Whether this build calls a BLAS, and which OpenBLAS kernel ("Haswell",
// "SkylakeX", ...) it chose for this CPU; "" without one.
bool HaveBlas();
std::string BlasCoreName();
// A line for the log when the BLAS runs below what the CPU offers: an
// OPENBLAS_CORETYPE from the environment naming a kernel without AVX-512 on
// a CPU with it (some machines set one globally). "" otherwise.
std::string BlasKernelAdvice();
// Process-wide switch (default on), for benchmarks and tests that compare
// the two paths in one run.
void SetBlasEnabled(bool enabled);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_GEMM_H_
