#include "learner/config.h"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/imagine_types.h"
#include "common/random.h"
#include "common/status_macros.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"

namespace shrinkrl {
namespace {

absl::Status Bad(const char* flag, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(flag, " ", what));
}

}  // namespace

const char* AlgoName(Algo algo) {
  switch (algo) {
    case TrainConfig::ppo:
      return "ppo";
    case TrainConfig::ppo_sts:
      return "ppo-sts";
    case TrainConfig::ppo_mbs:
      return "ppo-mbs";
  }
  return "?";
}

JsConstant JsConstantOf(const TrainConfig& config) {
  switch (config.js_c()) {
    case TrainConfig::whitened:
      return JsConstant::kWhitened;
    case TrainConfig::bock:
      return JsConstant::kBock;
    case TrainConfig::euclid:
      return JsConstant::kEuclid;
    case TrainConfig::calibrated:
      return JsConstant::kCalibrated;
  }
  return JsConstant::kWhitened;
}

int InnerStepsPerBatch(const TrainConfig& config) {
  return config.inner_iters() * config.minibatches();
}

absl::Status ApplyPreset(const std::string& preset, TrainConfig* config) {
  config->set_preset(preset);
  if (preset == "paper") return absl::OkStatus();
  if (preset == "cleanrl") {
    // CleanRL's ppo_continuous_action.py recipe.
    config->set_batch_steps(2048);
    config->set_inner_iters(10);
    config->set_minibatches(32);
    config->set_policy_lr(3e-4);
    config->set_value_lr(3e-4);
    config->set_anneal_lr(true);
    config->set_adam_eps(1e-5);
    config->set_max_grad_norm(0.5);
    config->set_value_clip(true);
    config->set_reward_clip(10.0);
    config->set_bootstrap_truncation(false);
    config->set_minibatch_adv_norm(true);
    config->set_joint_grad_clip(true);
    config->set_value_loss_coef(0.5);
    return absl::OkStatus();
  }
  return Bad("--preset",
             absl::StrCat("must be paper or cleanrl, got '", preset, "'"));
}

namespace {

// The checks of the fields that say how the run's processes work: the
// checkpoint periods and the update's threads.
absl::Status ValidateProcessFields(const TrainConfig& c) {
  if (c.checkpoint_every() < 1) {
    return Bad("--checkpoint-every",
               absl::StrCat("must be at least 1, got ", c.checkpoint_every()));
  }
  if (c.keep_checkpoint_every() < 0) {
    return Bad("--keep-checkpoint-every",
               absl::StrCat("must be at least 0 (0: keep only the newest "
                            "three), got ",
                            c.keep_checkpoint_every()));
  }
  if (c.learner_threads() < 0 || c.learner_threads() > 256) {
    return Bad("--learner-threads",
               absl::StrCat("must be in [0, 256] (0: the machine's hardware "
                            "threads), got ",
                            c.learner_threads()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateConfig(const TrainConfig& c) {
  auto positive = [](const char* flag, double v) -> absl::Status {
    if (!(v > 0) || !std::isfinite(v)) {
      return Bad(flag, absl::StrCat("must be a positive number, got ", v));
    }
    return absl::OkStatus();
  };
  auto unit = [](const char* flag, double v, bool closed) -> absl::Status {
    const bool ok = closed ? (v >= 0 && v <= 1) : (v > 0 && v < 1);
    if (!ok) {
      return Bad(flag, absl::StrCat("must be in ", closed ? "[0, 1]" : "(0, 1)",
                                    ", got ", v));
    }
    return absl::OkStatus();
  };
  if (c.steps() < 1)
    return Bad("--steps", absl::StrCat("must be at least 1, got ", c.steps()));
  if (c.actors() < 1)
    return Bad("--actors",
               absl::StrCat("must be at least 1, got ", c.actors()));
  if (c.envs_per_actor() < 1) {
    return Bad("--envs-per-actor",
               absl::StrCat("must be at least 1, got ", c.envs_per_actor()));
  }
  if (c.batch_steps() < 2) {
    return Bad("--batch-steps",
               absl::StrCat("must be at least 2, got ", c.batch_steps()));
  }
  if (c.chunk_length() < 1) {
    return Bad("--chunk-length",
               absl::StrCat("must be at least 1, got ", c.chunk_length()));
  }
  if (c.inner_iters() < 1) {
    return Bad("--inner-iters",
               absl::StrCat("must be at least 1, got ", c.inner_iters()));
  }
  if (c.minibatches() < 1 || c.minibatches() > c.batch_steps()) {
    return Bad(
        "--minibatches",
        absl::StrCat("must be in [1, --batch-steps], got ", c.minibatches()));
  }
  if (c.subbatches() < 1) {
    return Bad("--subbatches",
               absl::StrCat("must be at least 1, got ", c.subbatches()));
  }
  for (auto [flag, v] :
       {std::pair{"--policy-lr", c.policy_lr()},
        std::pair{"--value-lr", c.value_lr()},
        std::pair{"--adam-eps", c.adam_eps()},
        std::pair{"--clip-epsilon", c.clip_epsilon()},
        std::pair{"--mbs-horizon", double(c.mbs_horizon())},
        std::pair{"--mbs-imagined-steps", double(c.mbs_imagined_steps())},
        std::pair{"--eval-every-steps", double(c.eval_every_steps())}}) {
    if (absl::Status s = positive(flag, v); !s.ok()) return s;
  }
  if (c.mbs_imagined_steps() > kMaxImagineSteps) {
    return Bad("--mbs-imagined-steps",
               absl::StrCat("must be at most ", kMaxImagineSteps,
                            " (the model server's limit per request), got ",
                            c.mbs_imagined_steps()));
  }
  RETURN_IF_ERROR(ValidateProcessFields(c));
  if (c.max_grad_norm() < 0)
    return Bad("--max-grad-norm", "must be >= 0 (0 = off)");
  if (c.entropy_coef() < 0) return Bad("--entropy-coef", "must be >= 0");
  if (c.kl_coef() < 0 || !std::isfinite(c.kl_coef()))
    return Bad("--kl-coef", "must be >= 0");
  if (c.reset_noise() < 0) return Bad("--reset-noise", "must be >= 0");
  if (c.eval_steps() < 0)
    return Bad("--eval-steps", "must be >= 0 (0 = no evaluation)");
  if (c.max_policy_lag() < 0) return Bad("--max-policy-lag", "must be >= 0");
  if (c.js_c_scale() < 0 || !std::isfinite(c.js_c_scale()))
    return Bad("--js-c-scale", "must be >= 0");
  // The calibrated constant needs the cross-fitted null: two halves of K/2
  // sub-batches, each with its own Q̂ (at least 2 pieces), in every
  // minibatch.
  if (c.js_c() == TrainConfig::calibrated) {
    if (c.subbatches() < 4 || c.subbatches() % 2 != 0) {
      return Bad("--subbatches",
                 absl::StrCat("must be even and at least 4 with --js-c "
                              "calibrated (two halves of K/2 sub-batches, "
                              "each with its own variance estimate), got ",
                              c.subbatches()));
    }
    if (c.batch_steps() / c.minibatches() < c.subbatches()) {
      return Bad(
          "--subbatches",
          absl::StrCat("must be at most --batch-steps / --minibatches "
                       "(",
                       c.batch_steps() / c.minibatches(),
                       ") with --js-c calibrated, got ", c.subbatches()));
    }
  }
  if (absl::Status s = unit("--gamma", c.gamma(), true); !s.ok()) return s;
  if (absl::Status s = unit("--gae-lambda", c.gae_lambda(), true); !s.ok())
    return s;
  if (absl::Status s = unit("--sts-rho", c.sts_rho(), false); !s.ok()) return s;
  if (c.dynamics_ensemble() < 1 || c.dynamics_ensemble() > 64) {
    return Bad("--dynamics-ensemble",
               absl::StrCat("must be in [1, 64] (1: the single model), got ",
                            c.dynamics_ensemble()));
  }
  if (c.dynamics_elites() < 1 || c.dynamics_elites() > c.dynamics_ensemble()) {
    return Bad(
        "--dynamics-elites",
        absl::StrCat("must be in [1, --dynamics-ensemble] = [1, ",
                     c.dynamics_ensemble(), "], got ", c.dynamics_elites()));
  }
  if (c.has_fixed_alpha()) {
    if (absl::Status s = unit("--fixed-alpha", c.fixed_alpha(), true); !s.ok())
      return s;
    if (c.algo() == TrainConfig::ppo) {
      return Bad("--fixed-alpha",
                 "needs --algo ppo-sts or ppo-mbs (a target to combine with)");
    }
  }
  return absl::OkStatus();
}

std::string JsonQuote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string DefaultRunName(const TrainConfig& c) {
  return absl::StrCat(c.env(), "-", AlgoName(c.algo()), "-s", c.seed());
}

namespace {

// What config.json holds of `c`: without the fields of one process, and
// with every field that has a default set, so that it is written (proto2
// writes only the fields that are set) and compared as a value.
TrainConfig Stored(const TrainConfig& c) {
  // How one process runs, not what the run computes (train_config.proto).
  const std::set<std::string> kOfOneProcess = {
      "out", "resume", "keep_checkpoint_every", "learner_threads",
      "video_every"};
  TrainConfig stored = c;
  using google::protobuf::FieldDescriptor;
  const google::protobuf::Reflection* r = stored.GetReflection();
  const google::protobuf::Descriptor* d = stored.GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (kOfOneProcess.contains(f->name())) {
      r->ClearField(&stored, f);
      continue;
    }
    if (r->HasField(stored, f) || !f->has_default_value()) continue;
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_INT32:
        r->SetInt32(&stored, f, r->GetInt32(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_INT64:
        r->SetInt64(&stored, f, r->GetInt64(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT64:
        r->SetUInt64(&stored, f, r->GetUInt64(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_DOUBLE:
        r->SetDouble(&stored, f, r->GetDouble(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        r->SetBool(&stored, f, r->GetBool(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_ENUM:
        r->SetEnumValue(&stored, f, r->GetEnumValue(stored, f));
        break;
      case FieldDescriptor::CPPTYPE_STRING:
        r->SetString(&stored, f, r->GetString(stored, f));
        break;
      default:
        break;
    }
  }
  return stored;
}

}  // namespace

std::string ConfigToJson(const TrainConfig& c) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  std::string json;
  // Fails only for a message JSON cannot represent, which this is not.
  (void)google::protobuf::util::MessageToJsonString(Stored(c), &json, options);
  return json;
}

absl::StatusOr<TrainConfig> ConfigFromJson(const std::string& json,
                                           const std::string& source) {
  // Commit ccfa45b and earlier spelled two algorithms as the flag does.
  const std::string text = absl::StrReplaceAll(
      json, {{"\"algo\": \"ppo-sts\"", "\"algo\": \"ppo_sts\""},
             {"\"algo\": \"ppo-mbs\"", "\"algo\": \"ppo_mbs\""}});
  TrainConfig c;
  const google::protobuf::util::Status parsed =
      google::protobuf::util::JsonStringToMessage(text, &c);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        source,
        ": not a shrinkrl config.json: ", std::string(parsed.message())));
  }
  return c;
}

absl::Status CheckSameConfig(const std::string& stored,
                             const TrainConfig& config) {
  absl::StatusOr<TrainConfig> was = ConfigFromJson(stored, "config.json");
  if (!was.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("--resume: ", was.status().message()));
  }
  if (was->has_task_hash() && config.has_task_hash() &&
      was->task_hash() != config.task_hash()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--resume: the task is not the run's: its content hash is ",
        absl::Hex(config.task_hash(), absl::kZeroPad8), ", config.json has ",
        absl::Hex(was->task_hash(), absl::kZeroPad8), " (task '", was->env(),
        "'",
        was->task_file().empty() ? "" : ", file '" + was->task_file() + "'",
        "); the task file or its MJCF file changed since the run began"));
  }
  google::protobuf::util::MessageDifferencer differ;
  // Runs that predate task_hash were of built-in tasks, named by `env`.
  differ.IgnoreField(TrainConfig::descriptor()->FindFieldByName("task_hash"));
  differ.IgnoreField(TrainConfig::descriptor()->FindFieldByName("steps"));
  // The content counts (task_hash), not where the file lies.
  differ.IgnoreField(TrainConfig::descriptor()->FindFieldByName("task_file"));
  std::string differences;
  differ.ReportDifferencesToString(&differences);
  if (differ.Compare(Stored(*was), Stored(config))) return absl::OkStatus();
  // "modified: sts_rho: 0.98 -> 0.97" lines, the stored value first.
  std::vector<std::string> changed;
  for (absl::string_view line : absl::StrSplit(differences, '\n')) {
    if (!line.empty() && !absl::StartsWith(line, "ignored: ")) {
      changed.emplace_back(line);
    }
  }
  return absl::FailedPreconditionError(
      absl::StrCat("--resume: the flags differ from the run's config.json (",
                   absl::StrJoin(changed, "; "),
                   "; stored -> now); give the run's own flags"));
}

uint64_t ModelServerSeed(uint64_t run_seed) {
  return Rng(run_seed).Fork(0x5E4).Next();
}

}  // namespace shrinkrl
