// What the training loop publishes for --metrics-listen.
#include "learner/live_stats.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(LiveTrainingStatsTest, NothingIsKnownBeforeTheFirstReport) {
  LiveTrainingStats stats;
  EXPECT_FALSE(stats.Read().has_value());
}

TEST(LiveTrainingStatsTest, AnUnsetValueKeepsTheLastOneSeen) {
  LiveTrainingStats stats;
  stats.Publish({.iteration = 0, .train_return = 10.0, .eval_return = 20.0});
  stats.Publish({.iteration = 1, .train_return = std::nullopt});
  const std::optional<TrainingState> s = stats.Read();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->iterations, 2);
  EXPECT_EQ(s->train_return, 10.0);
  EXPECT_EQ(s->eval_return, 20.0);
  EXPECT_FALSE(s->alpha.has_value());
}

TEST(LiveTrainingStatsTest, FallbacksAndImaginedStepsAddUp) {
  LiveTrainingStats stats;
  stats.Publish({.iteration = 0, .fallback = true});
  stats.Publish({.iteration = 1, .imagined_steps = 300, .imagine_seconds = 2});
  stats.Publish({.iteration = 2, .imagined_steps = 100, .imagine_seconds = 1});
  const std::optional<TrainingState> s = stats.Read();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->fallbacks, 1);
  EXPECT_EQ(s->imagined_steps, 400);
  EXPECT_EQ(s->imagined_steps_per_second, 100.0);
}

TEST(TrainingMetricsTest, FamiliesHaveSamplesOnlyOnceKnown) {
  LiveTrainingStats stats;
  metrics::Registry registry;
  AddTrainingMetrics(&registry, &stats);
  EXPECT_THAT(registry.Render(),
              HasSubstr("# TYPE shrinkrl_learner_env_steps_total counter\n"
                        "# HELP"));
  stats.Publish({.iteration = 4, .env_steps = 2500, .alpha = 0.5});
  const std::string text = registry.Render();
  EXPECT_THAT(text, HasSubstr("\nshrinkrl_learner_iteration 5\n"));
  EXPECT_THAT(text, HasSubstr("\nshrinkrl_learner_env_steps_total 2500\n"));
  EXPECT_THAT(text, HasSubstr("\nshrinkrl_learner_alpha 0.5\n"));
  EXPECT_THAT(text, Not(HasSubstr("\nshrinkrl_learner_ell_over_p ")));
  EXPECT_THAT(text, Not(HasSubstr("\nshrinkrl_learner_ell_null_over_p ")));
  stats.Publish({.iteration = 5, .ell_over_p = 3.0, .ell_null_over_p = 1.25});
  const std::string later = registry.Render();
  EXPECT_THAT(later, HasSubstr("\nshrinkrl_learner_ell_over_p 3\n"));
  EXPECT_THAT(later, HasSubstr("\nshrinkrl_learner_ell_null_over_p 1.25\n"));
}

}  // namespace
}  // namespace shrinkrl
