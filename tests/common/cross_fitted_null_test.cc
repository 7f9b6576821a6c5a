// The cross-fitted null ℓ̂_null (common/shrinkage.h CrossFittedNullEll)
// against the ℓ an exact target gets, on synthetic per-sample gradients
// cut into K contiguous sub-batches exactly as the learner cuts a batch
// (issue 14, "What ℓ/p an exact target really gets").
//
// Each repetition draws N = K·m per-sample gradients of p independent
// coordinates with true mean 0, so the exact target is 0:
//   ℓ/p      = Σ ḡ_i²/q̂_i / p          (JamesSteinShrink's ℓ, target 0),
//   ℓ̂_null/p = CrossFittedNullEll / p   (halves of K/2 sub-batches).
// Tolerances are 4 standard errors of the mean over the R repetitions,
// estimated from the repetitions themselves (so they follow R and p).
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "common/random.h"
#include "common/shrinkage.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

constexpr int kK = 16;     // Sub-batches, as the paper preset.
constexpr int kRows = 64;  // Rows per sub-batch: N = 1 024.
constexpr int kN = kK * kRows;
constexpr int kP = 400;  // Coordinates per repetition.
constexpr int kReps = 16;

// Gaussian theory: each ℓ term is a squared Student t with K − 1 degrees
// of freedom, each ℓ̂_null term one with K − 2 (q̂_A + q̂_B pools 2(K/2 − 1)).
constexpr double kExactGaussian = (kK - 1.0) / (kK - 3.0);  // 1.154
constexpr double kNullGaussian = (kK - 2.0) / (kK - 4.0);   // 1.167

// Mean and standard error over repetitions.
struct Summary {
  double mean = 0.0, se = 0.0;
};

Summary Summarize(const std::vector<double>& v) {
  double mean = 0.0;
  for (double x : v) mean += x / v.size();
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, std::sqrt(ss / (v.size() - 1) / v.size())};
}

struct Measured {
  Summary ell, null, gap;  // ℓ/p, ℓ̂_null/p, ℓ̂_null/p − ℓ/p.
};

// `noise(rng, column)` fills column (N per-sample values of one
// coordinate, in batch order) with mean-0 noise.
Measured Measure(uint64_t seed, int p,
                 const std::function<void(Rng&, std::vector<double>&)>& noise) {
  Rng rng(seed);
  std::vector<double> ell, null, gap;
  std::vector<double> column(kN);
  Eigen::MatrixXd sub(kK, p);  // Sub-batch gradients, one row each.
  for (int rep = 0; rep < kReps; ++rep) {
    for (int i = 0; i < p; ++i) {
      noise(rng, column);
      for (int j = 0; j < kK; ++j) {
        double s = 0.0;
        for (int r = 0; r < kRows; ++r) s += column[j * kRows + r];
        sub(j, i) = s / kRows;
      }
    }
    SubBatchMoments all(p), first(p), second(p);
    for (int j = 0; j < kK; ++j) {
      const Eigen::VectorXd g = sub.row(j).transpose();
      all.Add(g);
      (j < kK / 2 ? first : second).Add(g);
    }
    ShrinkageOptions options;
    options.num_subbatches = kK;
    const double e = JamesSteinShrink(all.Mean(), Eigen::VectorXd::Zero(p),
                                      all.VarianceOfMean(), options)
                         .ell /
                     p;
    const double n = CrossFittedNullEll(first, second).value() / p;
    ell.push_back(e);
    null.push_back(n);
    gap.push_back(n - e);
  }
  return {Summarize(ell), Summarize(null), Summarize(gap)};
}

void Print(const char* law, const Measured& m) {
  std::printf(
      "%s: ell/p %.4f (se %.4f)  ell_null/p %.4f (se %.4f)  gap %.4f (se "
      "%.4f)\n",
      law, m.ell.mean, m.ell.se, m.null.mean, m.null.se, m.gap.mean, m.gap.se);
}

void Gaussian(Rng& rng, std::vector<double>& column) {
  for (double& x : column) x = rng.Normal();
}

// Symmetric Pareto noise with tail index a: ±(1 − v)^(−1/a), v uniform,
// the sign from a fair coin — P(|X| > x) = x^(−a) for x >= 1; finite
// variance for a > 2, infinite kurtosis for a <= 4. Mean 0 by symmetry.
double SymmetricPareto(Rng& rng, double a) {
  const double u = rng.Uniform();
  const double v = u < 0.5 ? 2.0 * u : 2.0 * u - 1.0;
  const double magnitude = std::pow(1.0 - v, -1.0 / a);
  return u < 0.5 ? -magnitude : magnitude;
}

// Gaussian noise: ℓ̂_null/p within 4 standard errors of (K − 2)/(K − 4)
// and ℓ/p of (K − 1)/(K − 3); so the null predicts the exact target's ℓ/p
// up to the small Gaussian gap between the two (0.013 at K = 16). The null
// is also far from 1, where the full batch's own contrast (g_A − g_B)/2
// would sit (issue 14): 4 SE is about 0.1 here (Var of one t²_14 term is
// 3.54, so SE ≈ √(3.54/(p·R)) = 0.024). Measured (seed 1): ℓ/p 1.148
// (SE 0.022), ℓ̂_null/p 1.192 (SE 0.025), gap 0.043 (SE 0.037).
TEST(CrossFittedNullTest, GaussianNoiseMatchesTheStudentFactors) {
  const Measured m = Measure(1, kP, Gaussian);
  Print("gaussian", m);
  EXPECT_NEAR(m.null.mean, kNullGaussian, 4.0 * m.null.se);
  EXPECT_NEAR(m.ell.mean, kExactGaussian, 4.0 * m.ell.se);
  EXPECT_NEAR(m.gap.mean, kNullGaussian - kExactGaussian, 4.0 * m.gap.se);
  EXPECT_GT(m.null.mean - 1.0, 4.0 * m.null.se);
}

// Heavy-tailed i.i.d. noise: symmetric Pareto with tail index 2.2 (the
// tails of a Student t with 2.2 degrees of freedom: finite variance,
// infinite kurtosis). Heavy tails alone do not inflate ℓ: an exact
// target's ℓ/p stays within 4 standard errors of the Gaussian
// (K − 1)/(K − 3) (the simulation, N = 4 992 and p = 1 000, saw
// ≈ 1.15 too); and the null tracks it: ℓ̂_null/p − ℓ/p within 4 standard
// errors of the Gaussian gap. Measured (seed 2): ℓ/p 1.181 (SE 0.031),
// ℓ̂_null/p 1.126 (SE 0.022): the null reads a little low under heavy
// tails (the simulation: ≈ 1.13), gap −0.055 (SE 0.037).
TEST(CrossFittedNullTest, HeavyTailedNoiseIsTrackedByTheNull) {
  const Measured m = Measure(2, 250, [](Rng& rng, std::vector<double>& column) {
    for (double& x : column) x = SymmetricPareto(rng, 2.2);
  });
  Print("pareto 2.2", m);
  EXPECT_NEAR(m.ell.mean, kExactGaussian, 4.0 * m.ell.se);
  EXPECT_NEAR(m.gap.mean, kNullGaussian - kExactGaussian, 4.0 * m.gap.se);
}

// How much Q̂ underestimates the variance of a mean of n sub-batch means
// with correlation matrix C (unit variances): Var(mean) = S/n² with S =
// Σ_jk C_jk, while E Σ_j (x_j − x̄)² = n − S/n, so E q̂ = (n − S/n)/((n − 1)n)
// and Var(mean)/E q̂ = (n − 1)S/(n² − S) (1 when C is the identity).
double UnderestimateFactor(int n, double s) {
  return (n - 1) * s / (static_cast<double>(n) * n - s);
}

// Within-trajectory correlation: AR(1) noise e_t = ρ e_{t−1} + √(1 − ρ²) z_t
// with ρ = 0.95 (correlation time (1 + ρ)/(1 − ρ) = 39 steps), in
// trajectories of 4 sub-batches (256 steps), each started from the
// stationary law. Neighbouring contiguous sub-batches of a trajectory are
// then correlated, r_d = ρ^{m(d−1)}·ρ(1 − ρ^m)²/(1 − ρ)² / Var(sum of m)
// at lag d (r_1 = 0.1995 for m = 64), so their spread underestimates the
// variance of their mean: Q̂ is too small, and an exact target's ℓ/p rises
// above the i.i.d. value. The halves A and B are two trajectories each,
// independent of each other, but each half's own Q̂ is too small in the
// same way, so ℓ̂_null/p rises too. Prediction: the Gaussian Student factor
// times UnderestimateFactor, n = 16 for ℓ and n = 8 (one half) for the
// null: ℓ/p ≈ 1.154·1.334 = 1.540, ℓ̂_null/p ≈ 1.167·1.367 = 1.595 (a
// first-order prediction: it treats the Student factor and the
// correlation as separable). Asserted: each within 4 standard errors of
// its prediction, and each above its i.i.d. value by more than 4 standard
// errors — the null flags the underestimate without knowing the truth.
TEST(CrossFittedNullTest, CorrelatedSamplesRaiseTheNullWithTheExactTarget) {
  constexpr double kRho = 0.95;
  constexpr int kPerTrajectory = 4;  // Sub-batches per trajectory.
  const Measured m = Measure(3, kP, [&](Rng& rng, std::vector<double>& column) {
    const double innovation = std::sqrt(1.0 - kRho * kRho);
    double e = 0.0;
    for (int t = 0; t < kN; ++t) {
      e = t % (kPerTrajectory * kRows) == 0
              ? rng.Normal()
              : kRho * e + innovation * rng.Normal();
      column[t] = e;
    }
  });
  Print("ar(1) 0.95", m);
  // Σ C_jk over the sub-batches of one trajectory.
  const double rho_m = std::pow(kRho, kRows);
  const double lag_cov =
      kRho * (1.0 - rho_m) * (1.0 - rho_m) / ((1.0 - kRho) * (1.0 - kRho));
  const double sum_var =
      kRows * (1.0 + kRho) / (1.0 - kRho) -
      2.0 * kRho * (1.0 - rho_m) / ((1.0 - kRho) * (1.0 - kRho));
  double trajectory_s = kPerTrajectory;
  for (int d = 1; d < kPerTrajectory; ++d) {
    trajectory_s +=
        2.0 * (kPerTrajectory - d) * std::pow(rho_m, d - 1) * lag_cov / sum_var;
  }
  const double ell_predicted =
      kExactGaussian *
      UnderestimateFactor(kK, trajectory_s * kK / kPerTrajectory);
  const double null_predicted =
      kNullGaussian *
      UnderestimateFactor(kK / 2, trajectory_s * kK / 2 / kPerTrajectory);
  std::printf("predicted: ell/p %.4f ell_null/p %.4f\n", ell_predicted,
              null_predicted);
  EXPECT_NEAR(m.ell.mean, ell_predicted, 4.0 * m.ell.se);
  EXPECT_NEAR(m.null.mean, null_predicted, 4.0 * m.null.se);
  EXPECT_GT(m.ell.mean - kExactGaussian, 4.0 * m.ell.se);
  EXPECT_GT(m.null.mean - kNullGaussian, 4.0 * m.null.se);
}

}  // namespace
}  // namespace shrinkrl
