#include "learner/shrink_target.h"

#include <cmath>
#include <thread>
#include <utility>
#include <vector>

namespace shrinkrl {
namespace {

class NoTarget final : public ShrinkTarget {
 public:
  std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& /*policy*/) override {
    return std::nullopt;
  }
};

class StsTarget final : public ShrinkTarget {
 public:
  StsTarget(GradientSmoother* history, TrainConfig::StsHistory mode, double rho)
      : history_(*history), mode_(mode), rho_(rho) {}

  // No history yet (the first update): plain PPO.
  std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& /*policy*/) override {
    if (history_.empty()) return std::nullopt;
    return history_.Target();
  }

  void AfterStep(const Eigen::VectorXd& gradient) override {
    if (mode_ == TrainConfig::inner) {
      history_.Add(gradient, rho_);
    } else if (sum_.size() == 0) {
      sum_ = gradient;
    } else {
      sum_ += gradient;
    }
  }

  void AfterUpdate(int inner_steps) override {
    if (mode_ != TrainConfig::batch) return;
    history_.Add(sum_ / inner_steps, std::pow(rho_, inner_steps));
  }

 private:
  GradientSmoother& history_;
  const TrainConfig::StsHistory mode_;
  const double rho_;
  Eigen::VectorXd sum_;  // Of this update's gradients (batch history).
};

// Rows [begin, begin + rows) of `batch`.
PpoBatch<float> RowsOf(const PpoBatch<float>& batch, int begin, int rows) {
  return {.obs = batch.obs.middleRows(begin, rows),
          .actions = batch.actions.middleRows(begin, rows),
          .old_log_prob = batch.old_log_prob.segment(begin, rows),
          .advantages = batch.advantages.segment(begin, rows)};
}

class MbsTarget final : public ShrinkTarget {
 public:
  MbsTarget(PpoBatch<float> imagined, const PpoOptions& options)
      : options_(options) {
    const int n = imagined.size();
    if (n < 2 * kMbsMinRowsPerThread) {
      pieces_.push_back(std::move(imagined));
    } else {
      pieces_.push_back(RowsOf(imagined, 0, n / 2));
      pieces_.push_back(RowsOf(imagined, n / 2, n - n / 2));
    }
    workspaces_.resize(pieces_.size());
  }

  // One piece: the gradient of the whole batch. Two: each half's mean
  // gradient on its own thread, weighted by its rows (the same mean, summed
  // in another order; the split depends only on the row count).
  std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& policy) override {
    const auto gradient = [&](int i) {
      return PpoPolicyGradient(policy, pieces_[i], options_, 1, &workspaces_[i])
          .gradient;
    };
    if (pieces_.size() == 1) return gradient(0);
    Eigen::VectorXd second;
    std::thread helper([&] { second = gradient(1); });
    const Eigen::VectorXd first = gradient(0);
    helper.join();
    const double n0 = pieces_[0].size(), n1 = pieces_[1].size();
    return (n0 * first + n1 * second) / (n0 + n1);
  }

 private:
  const PpoOptions options_;
  std::vector<PpoBatch<float>> pieces_;
  std::vector<PpoWorkspace<float>> workspaces_;
};

}  // namespace

std::unique_ptr<ShrinkTarget> MakeNoTarget() {
  return std::make_unique<NoTarget>();
}

std::unique_ptr<ShrinkTarget> MakeStsTarget(GradientSmoother* history,
                                            TrainConfig::StsHistory mode,
                                            double rho) {
  return std::make_unique<StsTarget>(history, mode, rho);
}

std::unique_ptr<ShrinkTarget> MakeMbsTarget(PpoBatch<float> imagined,
                                            const PpoOptions& options) {
  return std::make_unique<MbsTarget>(std::move(imagined), options);
}

}  // namespace shrinkrl
