#include "common/metrics.h"

#include <cmath>
#include <limits>
#include <optional>

#include "gtest/gtest.h"

namespace shrinkrl::metrics {
namespace {

TEST(MetricsTest, RendersASmallRegistryExactly) {
  Registry registry;
  registry.AddCounter("shrinkrl_test_steps_total", "Steps taken.",
                      [] { return 12345678901.0; });
  registry.AddGauge("shrinkrl_test_alpha", "The shrinkage\nweight \\ a.",
                    [] { return 0.25; });
  registry.AddGauge("shrinkrl_test_unset", "Not known yet.",
                    [] { return std::optional<double>(); });
  registry.Add("shrinkrl_test_chunks_total", Type::kCounter, "Chunks.",
               [](SampleSink& sink) {
                 sink.Add({{"reason", "too_old"}}, 3);
                 sink.Add({{"reason", "a\"b\\c\nd"}, {"actor_id", "7"}}, 1);
               });
  Histogram latency({0.1, 1});
  latency.Observe(0.05);
  latency.Observe(0.5);
  latency.Observe(2);
  registry.Add("shrinkrl_test_seconds", Type::kHistogram, "Latency.",
               [&](SampleSink& sink) {
                 sink.AddHistogram({{"method", "Imagine"}}, latency.Read());
               });
  EXPECT_EQ(registry.Render(),
            "# HELP shrinkrl_test_steps_total Steps taken.\n"
            "# TYPE shrinkrl_test_steps_total counter\n"
            "shrinkrl_test_steps_total 12345678901\n"
            "# HELP shrinkrl_test_alpha The shrinkage\\nweight \\\\ a.\n"
            "# TYPE shrinkrl_test_alpha gauge\n"
            "shrinkrl_test_alpha 0.25\n"
            "# HELP shrinkrl_test_unset Not known yet.\n"
            "# TYPE shrinkrl_test_unset gauge\n"
            "# HELP shrinkrl_test_chunks_total Chunks.\n"
            "# TYPE shrinkrl_test_chunks_total counter\n"
            "shrinkrl_test_chunks_total{reason=\"too_old\"} 3\n"
            "shrinkrl_test_chunks_total{reason=\"a\\\"b\\\\c\\nd\","
            "actor_id=\"7\"} 1\n"
            "# HELP shrinkrl_test_seconds Latency.\n"
            "# TYPE shrinkrl_test_seconds histogram\n"
            "shrinkrl_test_seconds_bucket{method=\"Imagine\",le=\"0.1\"} 1\n"
            "shrinkrl_test_seconds_bucket{method=\"Imagine\",le=\"1\"} 2\n"
            "shrinkrl_test_seconds_bucket{method=\"Imagine\",le=\"+Inf\"} 3\n"
            "shrinkrl_test_seconds_sum{method=\"Imagine\"} 2.55\n"
            "shrinkrl_test_seconds_count{method=\"Imagine\"} 3\n");
}

TEST(MetricsTest, FormatsSpecialValuesAsTheTextFormatSpells) {
  EXPECT_EQ(FormatValue(std::numeric_limits<double>::quiet_NaN()), "NaN");
  EXPECT_EQ(FormatValue(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatValue(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(FormatValue(0.1), "0.1");
  EXPECT_EQ(FormatValue(-3), "-3");
}

TEST(MetricsTest, CallbacksAreReadAtEveryRender) {
  Registry registry;
  double value = 1;
  registry.AddGauge("shrinkrl_test_value", "A value.", [&] { return value; });
  const std::string first = registry.Render();
  value = 2;
  EXPECT_NE(registry.Render(), first);
  EXPECT_NE(registry.Render().find("shrinkrl_test_value 2\n"),
            std::string::npos);
}

TEST(MetricsDeathTest, ACounterNameWithoutTotalIsAProgrammerError) {
  Registry registry;
  EXPECT_DEATH(
      registry.AddCounter("shrinkrl_test_steps", "x", [] { return 1.0; }),
      "shrinkrl_test_steps");
}

}  // namespace
}  // namespace shrinkrl::metrics
