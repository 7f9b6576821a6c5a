#include "learner/config.h"

#include <cmath>
#include <initializer_list>
#include <map>
#include <type_traits>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/random.h"
#include "common/status_macros.h"
#include "model_server/model_server.h"

namespace shrinkrl {
namespace {

absl::Status Bad(const char* flag, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(flag, " ", what));
}

}  // namespace

const char* AlgoName(Algo algo) {
  switch (algo) {
    case Algo::kPpo:
      return "ppo";
    case Algo::kPpoSts:
      return "ppo-sts";
    case Algo::kPpoMbs:
      return "ppo-mbs";
  }
  return "?";
}

const char* StsHistoryName(StsHistory history) {
  return history == StsHistory::kBatch ? "batch" : "inner";
}

const char* MbsStartStatesName(MbsStartStates start) {
  return start == MbsStartStates::kCurrent ? "current" : "buffer";
}

absl::Status ApplyPreset(const std::string& preset, TrainConfig* config) {
  config->preset = preset;
  if (preset == "paper") return absl::OkStatus();
  if (preset == "cleanrl") {
    // CleanRL's ppo_continuous_action.py recipe.
    config->batch_steps = 2048;
    config->inner_iters = 10;
    config->minibatches = 32;
    config->policy_lr = 3e-4;
    config->value_lr = 3e-4;
    config->anneal_lr = true;
    config->adam_eps = 1e-5;
    config->max_grad_norm = 0.5;
    config->value_clip = true;
    config->reward_clip = 10.0;
    config->bootstrap_truncation = false;
    config->minibatch_adv_norm = true;
    config->joint_grad_clip = true;
    config->value_loss_coef = 0.5;
    return absl::OkStatus();
  }
  return Bad("--preset",
             absl::StrCat("must be paper or cleanrl, got '", preset, "'"));
}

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
  if (c.steps < 1)
    return Bad("--steps", absl::StrCat("must be at least 1, got ", c.steps));
  if (c.actors < 1)
    return Bad("--actors", absl::StrCat("must be at least 1, got ", c.actors));
  if (c.envs_per_actor < 1) {
    return Bad("--envs-per-actor",
               absl::StrCat("must be at least 1, got ", c.envs_per_actor));
  }
  if (c.batch_steps < 2) {
    return Bad("--batch-steps",
               absl::StrCat("must be at least 2, got ", c.batch_steps));
  }
  if (c.chunk_length < 1) {
    return Bad("--chunk-length",
               absl::StrCat("must be at least 1, got ", c.chunk_length));
  }
  if (c.inner_iters < 1) {
    return Bad("--inner-iters",
               absl::StrCat("must be at least 1, got ", c.inner_iters));
  }
  if (c.minibatches < 1 || c.minibatches > c.batch_steps) {
    return Bad(
        "--minibatches",
        absl::StrCat("must be in [1, --batch-steps], got ", c.minibatches));
  }
  if (c.subbatches < 1) {
    return Bad("--subbatches",
               absl::StrCat("must be at least 1, got ", c.subbatches));
  }
  for (auto [flag, v] :
       {std::pair{"--policy-lr", c.policy_lr},
        std::pair{"--value-lr", c.value_lr},
        std::pair{"--adam-eps", c.adam_eps},
        std::pair{"--clip-epsilon", c.clip_epsilon},
        std::pair{"--mbs-horizon", double(c.mbs_horizon)},
        std::pair{"--mbs-imagined-steps", double(c.mbs_imagined_steps)},
        std::pair{"--eval-every-steps", double(c.eval_every_steps)}}) {
    if (absl::Status s = positive(flag, v); !s.ok()) return s;
  }
  if (c.mbs_imagined_steps > kMaxImagineSteps) {
    return Bad("--mbs-imagined-steps",
               absl::StrCat("must be at most ", kMaxImagineSteps,
                            " (the model server's limit per request), got ",
                            c.mbs_imagined_steps));
  }
  if (c.checkpoint_every < 1) {
    return Bad("--checkpoint-every",
               absl::StrCat("must be at least 1, got ", c.checkpoint_every));
  }
  if (c.keep_checkpoint_every < 0) {
    return Bad("--keep-checkpoint-every",
               absl::StrCat("must be at least 0 (0: keep only the newest "
                            "three), got ",
                            c.keep_checkpoint_every));
  }
  if (c.max_grad_norm < 0)
    return Bad("--max-grad-norm", "must be >= 0 (0 = off)");
  if (c.entropy_coef < 0) return Bad("--entropy-coef", "must be >= 0");
  if (c.kl_coef < 0 || !std::isfinite(c.kl_coef))
    return Bad("--kl-coef", "must be >= 0");
  if (c.reset_noise < 0) return Bad("--reset-noise", "must be >= 0");
  if (c.eval_steps < 0)
    return Bad("--eval-steps", "must be >= 0 (0 = no evaluation)");
  if (c.max_policy_lag < 0) return Bad("--max-policy-lag", "must be >= 0");
  if (c.js_c_scale < 0 || !std::isfinite(c.js_c_scale))
    return Bad("--js-c-scale", "must be >= 0");
  // The calibrated constant needs the cross-fitted null: two halves of K/2
  // sub-batches, each with its own Q̂ (at least 2 pieces), in every
  // minibatch.
  if (c.js_c == JsConstant::kCalibrated) {
    if (c.subbatches < 4 || c.subbatches % 2 != 0) {
      return Bad("--subbatches",
                 absl::StrCat("must be even and at least 4 with --js-c "
                              "calibrated (two halves of K/2 sub-batches, "
                              "each with its own variance estimate), got ",
                              c.subbatches));
    }
    if (c.batch_steps / c.minibatches < c.subbatches) {
      return Bad("--subbatches",
                 absl::StrCat("must be at most --batch-steps / --minibatches "
                              "(",
                              c.batch_steps / c.minibatches,
                              ") with --js-c calibrated, got ", c.subbatches));
    }
  }
  if (absl::Status s = unit("--gamma", c.gamma, true); !s.ok()) return s;
  if (absl::Status s = unit("--gae-lambda", c.gae_lambda, true); !s.ok())
    return s;
  if (absl::Status s = unit("--sts-rho", c.sts_rho, false); !s.ok()) return s;
  if (c.fixed_alpha) {
    if (absl::Status s = unit("--fixed-alpha", *c.fixed_alpha, true); !s.ok())
      return s;
    if (c.algo == Algo::kPpo) {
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
  return absl::StrCat(c.env, "-", AlgoName(c.algo), "-s", c.seed);
}

std::string ConfigToJson(const TrainConfig& c) {
  std::string j = "{\n";
  auto add = [&](const char* key, const std::string& value) {
    absl::StrAppend(&j, "  ", JsonQuote(key), ": ", value, ",\n");
  };
  auto num = [](double v) { return absl::StrFormat("%.17g", v); };
  auto boolean = [](bool v) { return std::string(v ? "true" : "false"); };
  add("env", JsonQuote(c.env));
  add("algo", JsonQuote(AlgoName(c.algo)));
  add("preset", JsonQuote(c.preset));
  add("steps", absl::StrCat(c.steps));
  add("seed", absl::StrCat(c.seed));
  add("name", JsonQuote(c.name));
  add("actors", absl::StrCat(c.actors));
  add("envs_per_actor", absl::StrCat(c.envs_per_actor));
  add("batch_steps", absl::StrCat(c.batch_steps));
  add("chunk_length", absl::StrCat(c.chunk_length));
  add("reset_noise", num(c.reset_noise));
  add("max_policy_lag", absl::StrCat(c.max_policy_lag));
  add("inner_iters", absl::StrCat(c.inner_iters));
  add("minibatches", absl::StrCat(c.minibatches));
  add("subbatches", absl::StrCat(c.subbatches));
  add("policy_lr", num(c.policy_lr));
  add("value_lr", num(c.value_lr));
  add("anneal_lr", boolean(c.anneal_lr));
  add("adam_eps", num(c.adam_eps));
  add("max_grad_norm", num(c.max_grad_norm));
  add("clip_epsilon", num(c.clip_epsilon));
  add("ppo_form", JsonQuote(c.kl_penalty ? "kl" : "clip"));
  add("kl_coef", num(c.kl_coef));
  add("value_clip", boolean(c.value_clip));
  add("entropy_coef", num(c.entropy_coef));
  add("gamma", num(c.gamma));
  add("gae_lambda", num(c.gae_lambda));
  add("normalize_obs", boolean(c.normalize_obs));
  add("scale_reward", boolean(c.scale_reward));
  add("reward_clip", num(c.reward_clip));
  add("bootstrap_truncation", boolean(c.bootstrap_truncation));
  add("minibatch_adv_norm", boolean(c.minibatch_adv_norm));
  add("joint_grad_clip", boolean(c.joint_grad_clip));
  add("value_loss_coef", num(c.value_loss_coef));
  add("js_c", JsonQuote(std::string(JsConstantName(c.js_c))));
  add("js_c_scale", num(c.js_c_scale));
  add("js_blockwise", boolean(c.js_blockwise));
  add("fixed_alpha", c.fixed_alpha ? num(*c.fixed_alpha) : "null");
  add("sts_rho", num(c.sts_rho));
  add("sts_history", JsonQuote(StsHistoryName(c.sts_history)));
  add("mbs_horizon", absl::StrCat(c.mbs_horizon));
  add("mbs_imagined_steps", absl::StrCat(c.mbs_imagined_steps));
  add("mbs_start_states", JsonQuote(MbsStartStatesName(c.mbs_start_states)));
  add("mbs_strict", boolean(c.mbs_strict));
  add("sync_model", boolean(c.sync_model));
  add("checkpoint_every", absl::StrCat(c.checkpoint_every));
  add("eval_every_steps", absl::StrCat(c.eval_every_steps));
  j += absl::StrCat("  \"eval_steps\": ", c.eval_steps, "\n}\n");
  return j;
}

uint64_t ModelServerSeed(uint64_t run_seed) {
  return Rng(run_seed).Fork(0x5E4).Next();
}

absl::StatusOr<TrainConfig> ConfigFromJson(const std::string& json,
                                           const std::string& source) {
  auto bad = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": ", what));
  };
  // "key" -> the raw value text (strings still quoted).
  std::map<std::string, std::string, std::less<>> values;
  for (absl::string_view line : absl::StrSplit(json, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line == "{" || line == "}") continue;
    const size_t colon = line.find("\": ");
    if (!absl::ConsumePrefix(&line, "\"") || colon == absl::string_view::npos) {
      return bad(absl::StrCat("line '", line, "' is not \"key\": value"));
    }
    values[std::string(line.substr(0, colon - 1))] =
        std::string(absl::StripSuffix(line.substr(colon + 2), ","));
  }
  absl::Status status = absl::OkStatus();
  auto raw = [&](const char* key) -> std::string {
    auto it = values.find(key);
    if (it != values.end()) return it->second;
    if (status.ok()) status = bad(absl::StrCat("no \"", key, "\""));
    return "";
  };
  auto malformed = [&](const char* key, const std::string& v) {
    if (status.ok()) status = bad(absl::StrCat("\"", key, "\": ", v));
  };
  auto str = [&](const char* key) -> std::string {
    std::string v = raw(key);
    if (v.size() < 2 || v.front() != '"' || v.back() != '"') {
      malformed(key, v);
      return "";
    }
    std::string out;
    for (size_t i = 1; i + 1 < v.size(); ++i) {
      if (v[i] == '\\' && i + 2 < v.size()) ++i;
      out += v[i];
    }
    return out;
  };
  auto read = [&](const char* key, auto* field) {
    const std::string v = raw(key);
    using T = std::remove_pointer_t<decltype(field)>;
    bool ok = false;
    if constexpr (std::is_same_v<T, bool>) {
      ok = v == "true" || v == "false";
      *field = v == "true";
    } else if constexpr (std::is_floating_point_v<T>) {
      ok = absl::SimpleAtod(v, field);
    } else {
      ok = absl::SimpleAtoi(v, field);
    }
    if (!ok) malformed(key, v);
  };
  // The value of `key` among an enum's names.
  auto choose = [&]<typename E>(const char* key, const char* (*names)(E),
                                E* field, std::initializer_list<E> options) {
    const std::string v = str(key);
    for (E option : options) {
      if (v == names(option)) {
        *field = option;
        return;
      }
    }
    malformed(key, v);
  };
  TrainConfig c;
  c.env = str("env");
  choose("algo", AlgoName, &c.algo, {Algo::kPpo, Algo::kPpoSts, Algo::kPpoMbs});
  c.preset = str("preset");
  read("steps", &c.steps);
  read("seed", &c.seed);
  c.name = str("name");
  read("actors", &c.actors);
  read("envs_per_actor", &c.envs_per_actor);
  read("batch_steps", &c.batch_steps);
  read("chunk_length", &c.chunk_length);
  read("reset_noise", &c.reset_noise);
  read("max_policy_lag", &c.max_policy_lag);
  read("inner_iters", &c.inner_iters);
  read("minibatches", &c.minibatches);
  read("subbatches", &c.subbatches);
  read("policy_lr", &c.policy_lr);
  read("value_lr", &c.value_lr);
  read("anneal_lr", &c.anneal_lr);
  read("adam_eps", &c.adam_eps);
  read("max_grad_norm", &c.max_grad_norm);
  read("clip_epsilon", &c.clip_epsilon);
  c.kl_penalty = str("ppo_form") == "kl";
  read("kl_coef", &c.kl_coef);
  read("value_clip", &c.value_clip);
  read("entropy_coef", &c.entropy_coef);
  read("gamma", &c.gamma);
  read("gae_lambda", &c.gae_lambda);
  read("normalize_obs", &c.normalize_obs);
  read("scale_reward", &c.scale_reward);
  read("reward_clip", &c.reward_clip);
  read("bootstrap_truncation", &c.bootstrap_truncation);
  read("minibatch_adv_norm", &c.minibatch_adv_norm);
  read("joint_grad_clip", &c.joint_grad_clip);
  read("value_loss_coef", &c.value_loss_coef);
  if (absl::StatusOr<JsConstant> js = ParseJsConstant(str("js_c")); js.ok()) {
    c.js_c = *js;
  } else {
    malformed("js_c", raw("js_c"));
  }
  read("js_c_scale", &c.js_c_scale);
  read("js_blockwise", &c.js_blockwise);
  if (raw("fixed_alpha") != "null") {
    double alpha = 0.0;
    read("fixed_alpha", &alpha);
    c.fixed_alpha = alpha;
  }
  read("sts_rho", &c.sts_rho);
  choose("sts_history", StsHistoryName, &c.sts_history,
         {StsHistory::kBatch, StsHistory::kInner});
  read("mbs_horizon", &c.mbs_horizon);
  read("mbs_imagined_steps", &c.mbs_imagined_steps);
  choose("mbs_start_states", MbsStartStatesName, &c.mbs_start_states,
         {MbsStartStates::kCurrent, MbsStartStates::kBuffer});
  read("mbs_strict", &c.mbs_strict);
  read("sync_model", &c.sync_model);
  read("checkpoint_every", &c.checkpoint_every);
  read("eval_every_steps", &c.eval_every_steps);
  read("eval_steps", &c.eval_steps);
  RETURN_IF_ERROR(status);
  // Anything not read above (an unknown key, another formatting) shows as
  // a difference here.
  if (ConfigToJson(c) != json) {
    return bad(
        "not in the format `shrinkrl train` writes (it does not write back "
        "to the same text)");
  }
  return c;
}

}  // namespace shrinkrl
