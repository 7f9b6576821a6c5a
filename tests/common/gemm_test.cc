// The MLP products (common/gemm.h): every transpose combination and beta,
// through the BLAS and through Eigen, against a double-precision product.
#include "common/gemm.h"

#include <Eigen/Dense>

#include "common/mlp.h"
#include "common/random.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

RowMatrix<float> RandomMatrix(int rows, int cols, Rng& rng) {
  RowMatrix<float> m(rows, cols);
  for (int i = 0; i < m.size(); ++i) {
    m.data()[i] = static_cast<float>(rng.Normal());
  }
  return m;
}

struct Case {
  bool transpose_a, transpose_b;
  float beta;
};

class GemmTest : public ::testing::TestWithParam<Case> {
 protected:
  void TearDown() override { SetBlasEnabled(true); }
};

// 256 x 256 x 256 is above the BLAS threshold, so the BLAS runs when enabled.
TEST_P(GemmTest, BothPathsMatchTheDoublePrecisionProduct) {
  static_assert(int64_t{256} * 256 * 256 >= kBlasMinMultiplyAdds);
  const auto [ta, tb, beta] = GetParam();
  constexpr int kM = 256, kN = 256, kK = 256;
  Rng rng(3);
  const RowMatrix<float> a =
      ta ? RandomMatrix(kK, kM, rng) : RandomMatrix(kM, kK, rng);
  const RowMatrix<float> b =
      tb ? RandomMatrix(kN, kK, rng) : RandomMatrix(kK, kN, rng);
  const RowMatrix<float> c0 = RandomMatrix(kM, kN, rng);
  const Eigen::MatrixXd da = a.cast<double>(), db = b.cast<double>();
  const Eigen::MatrixXd want = (ta ? Eigen::MatrixXd(da.transpose()) : da) *
                                   (tb ? Eigen::MatrixXd(db.transpose()) : db) +
                               beta * c0.cast<double>();
  for (bool blas : {true, false}) {
    SetBlasEnabled(blas);
    RowMatrix<float> c = c0;
    Gemm(ta, tb, kM, kN, kK, a.data(), static_cast<int>(a.cols()), b.data(),
         static_cast<int>(b.cols()), beta, c.data(), kN);
    EXPECT_LT((c.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-3)
        << "blas " << blas;
  }
}

INSTANTIATE_TEST_SUITE_P(Combinations, GemmTest,
                         ::testing::Values(Case{false, false, 0.0f},
                                           Case{true, false, 1.0f},
                                           Case{false, true, 0.0f},
                                           Case{true, true, 0.5f}));

}  // namespace
}  // namespace shrinkrl
