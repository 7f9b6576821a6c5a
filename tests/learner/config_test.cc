// The run configuration's checks and its config.json for `--js-c
// calibrated` (learner/config.h; issue 14).
#include "learner/config.h"

#include <string>

#include "common/file_util.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "learner/training_loop.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

TrainConfig Calibrated(int subbatches) {
  TrainConfig c;
  c.set_algo(TrainConfig::ppo_sts);
  c.set_js_c(TrainConfig::calibrated);
  c.set_subbatches(subbatches);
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
  whitened.set_js_c(TrainConfig::whitened);
  EXPECT_TRUE(ValidateConfig(whitened).ok());
}

// Every minibatch must have rows for K pieces (cleanrl's 64-row
// minibatches allow K up to 64).
// How the processes run: refused values name their flag; config.json
// holds none of them, so a resume may change them.
TEST(ConfigTest, LearnerThreadsOutOfRangeAreRefusedAndNotInConfigJson) {
  TrainConfig c;
  c.set_learner_threads(-1);
  const absl::Status s = ValidateConfig(c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--learner-threads"), absl::string_view::npos)
      << s;
  c.set_learner_threads(3);
  EXPECT_TRUE(ValidateConfig(c).ok());
  EXPECT_EQ(ConfigToJson(c).find("learner_threads"), std::string::npos);
  TrainConfig other = c;
  other.set_learner_threads(1);
  EXPECT_TRUE(CheckSameConfig(ConfigToJson(c), other).ok());
}

TEST(ConfigTest, CalibratedNeedsKRowsPerMinibatch) {
  TrainConfig c = Calibrated(16);
  c.set_batch_steps(200);
  c.set_minibatches(20);  // 10 rows each.
  const absl::Status s = ValidateConfig(c);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("--subbatches"));
  EXPECT_THAT(s.message(), HasSubstr("--batch-steps / --minibatches (10)"));
  c.set_minibatches(12);  // 16 rows.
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
  whitened.set_js_c(TrainConfig::whitened);
  const absl::Status other = CheckSameConfig(json, whitened);
  EXPECT_EQ(other.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(other.message(), HasSubstr("calibrated"));
}

// `shrinkrl gradient-study` reads a run's config.json back: every field
// (here set away from its default) survives the round trip.
TEST(ConfigFromJsonTest, InvertsConfigToJson) {
  TrainConfig c = Calibrated(8);
  c.set_env("walker2d");
  c.set_name("a \"quoted\" name");
  c.set_seed(18'446'744'073'709'551'615ULL);
  c.set_steps(123'456);
  c.set_policy_lr(1.0 / 3.0);
  c.set_fixed_alpha(0.25);
  c.set_ppo_form(TrainConfig::kl);
  c.set_sts_history(TrainConfig::inner);
  c.set_mbs_start_states(TrainConfig::buffer);
  c.set_anneal_lr(true);
  const std::string json = ConfigToJson(c);
  absl::StatusOr<TrainConfig> back = ConfigFromJson(json, "config.json");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ConfigToJson(*back), json);
  EXPECT_EQ(back->name(), c.name());
  EXPECT_EQ(back->seed(), c.seed());
  EXPECT_EQ(back->policy_lr(), c.policy_lr());
}

// A key that a config.json lacks (one written before its flag existed)
// reads as the flag's default.
TEST(ConfigFromJsonTest, AKeyItLacksReadsAsTheDefault) {
  TrainConfig c;
  c.set_gamma(0.9);
  std::string json = ConfigToJson(c);
  const size_t at = json.find(" \"gamma\"");
  json.erase(at, json.find('\n', at) - at + 1);
  const absl::StatusOr<TrainConfig> back = ConfigFromJson(json, "config.json");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->gamma(), 0.99);
}

TEST(ConfigFromJsonTest, RefusesAnUnknownKeyAndAMalformedValueNamingThem) {
  const std::string json = ConfigToJson(TrainConfig());
  std::string extra = json;
  extra.insert(2, "\"future_flag\": 1,\n");
  const absl::StatusOr<TrainConfig> unknown =
      ConfigFromJson(extra, "run/config.json");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(unknown.status().message(), HasSubstr("run/config.json"));
  EXPECT_THAT(unknown.status().message(), HasSubstr("future_flag"));
  std::string bad = json;
  const size_t at = bad.find("\"batch_steps\": ") + 15;
  bad.replace(at, 1, "x");
  const absl::StatusOr<TrainConfig> c = ConfigFromJson(bad, "config.json");
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("batch_steps"));
}

// tests/data/resume-ccfa45b: the config.json of commit ccfa45b, whose
// reader was hand-written and whose algorithm names had a '-', reads as
// the run it describes, and is the same experiment as its flags.
TEST(ConfigFromJsonTest, ReadsTheConfigOfCommitCcfa45b) {
  const std::string path =
      testing::TestDataDir() + "/resume-ccfa45b/ccfa45b/config.json";
  const absl::StatusOr<std::string> text = ReadFile(path);
  ASSERT_TRUE(text.ok()) << text.status();
  const absl::StatusOr<TrainConfig> c = ConfigFromJson(*text, path);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->algo(), TrainConfig::ppo_sts);
  EXPECT_EQ(c->batch_steps(), 12);
  EXPECT_EQ(c->seed(), 3u);
  EXPECT_EQ(c->name(), "ccfa45b");
  EXPECT_FALSE(c->has_fixed_alpha()) << "null";
  TrainConfig flags;
  flags.set_algo(TrainConfig::ppo_sts);
  flags.set_batch_steps(12);
  flags.set_inner_iters(3);
  flags.set_subbatches(4);
  flags.set_eval_every_steps(48);
  flags.set_eval_steps(60);
  flags.set_seed(3);
  flags.set_steps(500);  // May differ on --resume.
  flags.set_name("ccfa45b");
  EXPECT_TRUE(CheckSameConfig(*text, flags).ok())
      << CheckSameConfig(*text, flags);
  flags.set_inner_iters(4);
  const absl::Status other = CheckSameConfig(*text, flags);
  EXPECT_EQ(other.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(other.message(), HasSubstr("inner_iters: 3 -> 4"));
}

}  // namespace
}  // namespace shrinkrl
