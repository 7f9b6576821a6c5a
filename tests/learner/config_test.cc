// The run configuration's checks and its config.json for `--js-c
// calibrated` (learner/config.h; issue 14).
#include "learner/config.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "learner/training_loop.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

TrainConfig Calibrated(int subbatches) {
  TrainConfig c;
  c.algo = Algo::kPpoSts;
  c.js_c = JsConstant::kCalibrated;
  c.subbatches = subbatches;
  return c;
}

// The null needs two halves of K/2 >= 2 sub-batches: K odd or below 4 is
// refused, naming --subbatches and what it must be.
TEST(ConfigTest, CalibratedNeedsAnEvenNumberOfAtLeastFourSubbatches) {
  for (int k : {1, 2, 3, 5, 15}) {
    const absl::Status s = ValidateConfig(Calibrated(k));
    ASSERT_FALSE(s.ok()) << k;
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(s.message(), HasSubstr("--subbatches"));
    EXPECT_THAT(s.message(), HasSubstr("even and at least 4"));
    EXPECT_THAT(s.message(), HasSubstr("--js-c calibrated"));
  }
  for (int k : {4, 16, 32}) EXPECT_TRUE(ValidateConfig(Calibrated(k)).ok());
  // The other constants keep accepting any K >= 1.
  TrainConfig whitened = Calibrated(15);
  whitened.js_c = JsConstant::kWhitened;
  EXPECT_TRUE(ValidateConfig(whitened).ok());
}

// Every minibatch must have rows for K pieces (cleanrl's 64-row
// minibatches allow K up to 64).
TEST(ConfigTest, CalibratedNeedsKRowsPerMinibatch) {
  TrainConfig c = Calibrated(16);
  c.batch_steps = 200;
  c.minibatches = 20;  // 10 rows each.
  const absl::Status s = ValidateConfig(c);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("--subbatches"));
  EXPECT_THAT(s.message(), HasSubstr("--batch-steps / --minibatches (10)"));
  c.minibatches = 12;  // 16 rows.
  EXPECT_TRUE(ValidateConfig(c).ok());
}

// config.json records the constant by name, and a run's own config.json is
// the same experiment on --resume while another constant is not.
TEST(ConfigTest, CalibratedRoundTripsThroughConfigJson) {
  const TrainConfig c = Calibrated(16);
  const std::string json = ConfigToJson(c);
  EXPECT_THAT(json, HasSubstr("\"js_c\": \"calibrated\",\n"));
  EXPECT_TRUE(CheckSameConfig(json, c).ok());
  TrainConfig whitened = c;
  whitened.js_c = JsConstant::kWhitened;
  const absl::Status other = CheckSameConfig(json, whitened);
  EXPECT_EQ(other.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(other.message(), HasSubstr("calibrated"));
}

// `shrinkrl gradient-study` reads a run's config.json back: every field
// (here set away from its default) survives the round trip.
TEST(ConfigFromJsonTest, InvertsConfigToJson) {
  TrainConfig c = Calibrated(8);
  c.env = "walker2d";
  c.name = "a \"quoted\" name";
  c.seed = 18'446'744'073'709'551'615ULL;
  c.steps = 123'456;
  c.policy_lr = 1.0 / 3.0;
  c.fixed_alpha = 0.25;
  c.kl_penalty = true;
  c.sts_history = StsHistory::kInner;
  c.mbs_start_states = MbsStartStates::kBuffer;
  c.anneal_lr = true;
  const std::string json = ConfigToJson(c);
  absl::StatusOr<TrainConfig> back = ConfigFromJson(json, "config.json");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ConfigToJson(*back), json);
  EXPECT_EQ(back->name, c.name);
  EXPECT_EQ(back->seed, c.seed);
  EXPECT_EQ(back->policy_lr, c.policy_lr);
}

TEST(ConfigFromJsonTest, NamesTheSourceAndTheMissingKey) {
  std::string json = ConfigToJson(TrainConfig());
  const size_t at = json.find("  \"gamma\"");
  json.erase(at, json.find('\n', at) - at + 1);
  const absl::StatusOr<TrainConfig> c = ConfigFromJson(json, "run/config.json");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(c.status().message(), HasSubstr("run/config.json"));
  EXPECT_THAT(c.status().message(), HasSubstr("\"gamma\""));
}

TEST(ConfigFromJsonTest, RefusesAnUnknownKeyAndAMalformedValue) {
  const std::string json = ConfigToJson(TrainConfig());
  std::string extra = json;
  extra.insert(2, "  \"future_flag\": 1,\n");
  EXPECT_FALSE(ConfigFromJson(extra, "config.json").ok());
  std::string bad = json;
  const size_t at = bad.find("\"seed\": ") + 8;
  bad.replace(at, 1, "x");
  const absl::StatusOr<TrainConfig> c = ConfigFromJson(bad, "config.json");
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("\"seed\""));
}

}  // namespace
}  // namespace shrinkrl
