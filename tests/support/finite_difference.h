// Central finite differences for gradient tests (double precision).
#ifndef SHRINKRL_TESTS_SUPPORT_FINITE_DIFFERENCE_H_
#define SHRINKRL_TESTS_SUPPORT_FINITE_DIFFERENCE_H_

#include <Eigen/Dense>
#include <algorithm>
#include <functional>

namespace shrinkrl::testing {

// d f / d x at x by central differences with step h, one coordinate at a
// time; `x` is restored on return.
inline Eigen::VectorXd NumericGradient(const std::function<double()>& f,
                                       Eigen::VectorXd& x, double h = 1e-6) {
  Eigen::VectorXd g(x.size());
  for (int i = 0; i < x.size(); ++i) {
    const double saved = x(i);
    x(i) = saved + h;
    const double up = f();
    x(i) = saved - h;
    const double down = f();
    x(i) = saved;
    g(i) = (up - down) / (2 * h);
  }
  return g;
}

// ||a - b|| / max(||a||, ||b||): the relative error the tests bound.
inline double RelativeError(const Eigen::VectorXd& a,
                            const Eigen::VectorXd& b) {
  const double scale = std::max({a.norm(), b.norm(), 1e-300});
  return (a - b).norm() / scale;
}

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_FINITE_DIFFERENCE_H_
