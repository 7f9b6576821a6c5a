// The target t that an inner step's PPO gradient g_c is shrunk towards
// (docs/design.md §4), one implementation per algorithm, so that
// Learner::Update runs one inner loop for all three:
// - PPO: none, every step is plain PPO;
// - PPO-STS: the history's recency-weighted average of past gradients,
//   which each step (`--sts-history inner`) or each update (`batch`) feeds;
// - PPO-MBS: the PPO gradient of the update's imaginary batch at the step's
//   parameters.
//
// Threading: a target is made, used and dropped by the learner's update
// thread within one Update (or one ProbeFirstInnerStep); the MBS target
// runs a helper thread inside ForStep, joined before it returns.
#ifndef SHRINKRL_LEARNER_SHRINK_TARGET_H_
#define SHRINKRL_LEARNER_SHRINK_TARGET_H_

#include <Eigen/Dense>
#include <memory>
#include <optional>

#include "common/gaussian_policy.h"
#include "common/grad_smoother.h"
#include "common/ppo.h"
#include "learner/config.h"

namespace shrinkrl {

class ShrinkTarget {
 public:
  virtual ~ShrinkTarget() = default;

  // The target of an inner step at `policy`'s parameters; nullopt: none,
  // the step is plain PPO.
  virtual std::optional<Eigen::VectorXd> ForStep(
      const GaussianPolicy<float>& policy) = 0;
  // The step's own g_c, once the step has used its target.
  virtual void AfterStep(const Eigen::VectorXd& /*gradient*/) {}
  // After the update's last inner step (`inner_steps` > 0 of them).
  virtual void AfterUpdate(int /*inner_steps*/) {}
};

// PPO, and PPO-MBS on an iteration that fell back.
std::unique_ptr<ShrinkTarget> MakeNoTarget();

// PPO-STS over `history` (the learner's, which it updates with ρ =
// `rho` per inner step, or with the update's mean gradient and ρ^M).
std::unique_ptr<ShrinkTarget> MakeStsTarget(GradientSmoother* history,
                                            TrainConfig::StsHistory mode,
                                            double rho);

// PPO-MBS: the clipped-surrogate gradient of `imagined` (its advantages
// normalized with the real batch's statistics) with one sub-batch. It keeps
// its own workspaces, so the real batch's and the imaginary batch's
// buffers are not resized against each other at every step. A batch of at
// least 2 · kMbsMinRowsPerThread rows is split into two halves computed on
// two threads (the learner's and a helper started per step): on two cores
// the actors wait during the update, so the second core is free unless
// the model server is training on it.
inline constexpr int kMbsMinRowsPerThread = 2048;
std::unique_ptr<ShrinkTarget> MakeMbsTarget(PpoBatch<float> imagined,
                                            const PpoOptions& options);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_SHRINK_TARGET_H_
