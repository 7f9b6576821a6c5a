#include "common/gae.h"

#include <vector>

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

// Five steps: an episode that terminates at step 1, then one truncated at
// step 3, then a rollout cut after step 4. gamma = 0.9, lambda = 0.5.
TEST(GaeTest, HandComputedExampleWithTerminationTruncationAndCut) {
  const std::vector<GaeStep> steps = {
      {.reward = 1.0, .value = 0.5, .next_value = 0.4},
      {.reward = 2.0,
       .value = 0.4,
       .next_value = 9.0,
       .terminated = true,
       .segment_end = true},
      {.reward = 0.0, .value = 1.0, .next_value = 2.0},
      {.reward = 1.0, .value = 2.0, .next_value = 3.0, .segment_end = true},
      {.reward = -1.0, .value = 0.0, .next_value = 1.0, .segment_end = true},
  };
  std::vector<double> adv(5), ret(5);
  ComputeGae(steps, 0.9, 0.5, adv, ret);
  // Step 1 terminates: delta = 2 - 0.4 (next value 9 ignored).
  const double a1 = 1.6;
  // Step 0: delta = 1 + 0.9 * 0.4 - 0.5 = 0.86; A = 0.86 + 0.45 * a1.
  const double a0 = 0.86 + 0.45 * a1;
  // Step 3 truncates: bootstrap from V(s_T) = 3: delta = 1 + 2.7 - 2 = 1.7.
  const double a3 = 1.7;
  // Step 2: delta = 0 + 1.8 - 1 = 0.8; A = 0.8 + 0.45 * a3.
  const double a2 = 0.8 + 0.45 * a3;
  // Step 4, cut: delta = -1 + 0.9 - 0 = -0.1.
  const double a4 = -0.1;
  const std::vector<double> expected = {a0, a1, a2, a3, a4};
  const std::vector<double> values = {0.5, 0.4, 1.0, 2.0, 0.0};
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(adv[i], expected[i], 1e-12) << "step " << i;
    EXPECT_NEAR(ret[i], expected[i] + values[i], 1e-12) << "step " << i;
  }
}

TEST(GaeTest, LambdaOneGivesDiscountedReturnMinusValue) {
  // One terminating episode: A_t = sum gamma^k r_{t+k} - V(s_t).
  const std::vector<GaeStep> steps = {
      {.reward = 1.0, .value = 0.3, .next_value = 0.2},
      {.reward = 1.0, .value = 0.2, .next_value = 0.1},
      {.reward = 1.0,
       .value = 0.1,
       .next_value = 0.0,
       .terminated = true,
       .segment_end = true}};
  std::vector<double> adv(3), ret(3);
  ComputeGae(steps, 0.5, 1.0, adv, ret);
  EXPECT_NEAR(ret[0], 1.0 + 0.5 + 0.25, 1e-12);
  EXPECT_NEAR(adv[0], 1.75 - 0.3, 1e-12);
}

}  // namespace
}  // namespace shrinkrl
