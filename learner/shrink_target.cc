#include "learner/shrink_target.h"

#include <cmath>
#include <utility>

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
  StsTarget(GradientSmoother* history, StsHistory mode, double rho)
      : history_(*history), mode_(mode), rho_(rho) {}

  // No history yet (the first update): plain PPO.
  std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& /*policy*/) override {
    if (history_.empty()) return std::nullopt;
    return history_.Target();
  }

  void AfterStep(const Eigen::VectorXd& gradient) override {
    if (mode_ == StsHistory::kInner) {
      history_.Add(gradient, rho_);
    } else if (sum_.size() == 0) {
      sum_ = gradient;
    } else {
      sum_ += gradient;
    }
  }

  void AfterUpdate(int inner_steps) override {
    if (mode_ != StsHistory::kBatch) return;
    history_.Add(sum_ / inner_steps, std::pow(rho_, inner_steps));
  }

 private:
  GradientSmoother& history_;
  const StsHistory mode_;
  const double rho_;
  Eigen::VectorXd sum_;  // Of this update's gradients (batch history).
};

class MbsTarget final : public ShrinkTarget {
 public:
  MbsTarget(PpoBatch<float> imagined, const PpoOptions& options)
      : imagined_(std::move(imagined)), options_(options) {}

  std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& policy) override {
    return PpoPolicyGradient(policy, imagined_, options_, 1, &workspace_)
        .gradient;
  }

 private:
  const PpoBatch<float> imagined_;
  const PpoOptions options_;
  PpoWorkspace<float> workspace_;
};

}  // namespace

std::unique_ptr<ShrinkTarget> MakeNoTarget() {
  return std::make_unique<NoTarget>();
}

std::unique_ptr<ShrinkTarget> MakeStsTarget(GradientSmoother* history,
                                            StsHistory mode, double rho) {
  return std::make_unique<StsTarget>(history, mode, rho);
}

std::unique_ptr<ShrinkTarget> MakeMbsTarget(PpoBatch<float> imagined,
                                            const PpoOptions& options) {
  return std::make_unique<MbsTarget>(std::move(imagined), options);
}

}  // namespace shrinkrl
