#include "deploy/cli/train_flags.h"

#include <cstdio>
#include <filesystem>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/envs/tasks.h"
#include "deploy/cli/commands.h"
#include "learner/training_loop.h"

namespace shrinkrl::cli {

absl::Status ResolveResumeIfExists(TrainConfig* c, const std::string& who) {
  const std::string dir = RunDirectory(*c);
  std::error_code ec;
  if (!std::filesystem::exists(dir + "/config.json", ec))
    return absl::OkStatus();
  absl::StatusOr<int64_t> steps = CheckpointedSteps(dir);
  if (steps.ok()) {
    if (*steps >= c->steps) {
      return absl::FailedPreconditionError(absl::StrCat(
          who, ": the run in '", dir, "' is finished (", *steps, " of --steps ",
          c->steps, "); raise --steps to extend it, or choose another --name"));
    }
    c->resume = true;
    return absl::OkStatus();
  }
  if (!absl::IsNotFound(steps.status())) return steps.status();
  const std::string aside =
      absl::StrCat(dir, ".no-checkpoint-", absl::ToUnixSeconds(absl::Now()));
  std::filesystem::rename(dir, aside, ec);
  if (ec) {
    return absl::InternalError(absl::StrCat(who, ": cannot move '", dir,
                                            "' (no checkpoint) aside to '",
                                            aside, "': ", ec.message()));
  }
  std::fprintf(stderr,
               "%s: '%s' had no readable checkpoint; moved to '%s', starting "
               "afresh\n",
               who.c_str(), dir.c_str(), aside.c_str());
  return absl::OkStatus();
}

absl::StatusOr<TrainConfig> ResolveTrainFlags(TrainFlags& f) {
  TrainConfig& c = f.config;
  // Re-apply the preset underneath the explicit flags.
  TrainConfig preset = c;
  if (absl::Status s = ApplyPreset(c.preset, &preset); !s.ok()) {
    return s;
  }
  auto take = [&](const char* flag, auto TrainConfig::*field) {
    if (f.preset_options.at(flag)->count() == 0) c.*field = preset.*field;
  };
  take("--batch-steps", &TrainConfig::batch_steps);
  take("--inner-iters", &TrainConfig::inner_iters);
  take("--minibatches", &TrainConfig::minibatches);
  take("--policy-lr", &TrainConfig::policy_lr);
  take("--value-lr", &TrainConfig::value_lr);
  take("--max-grad-norm", &TrainConfig::max_grad_norm);
  c.anneal_lr = preset.anneal_lr;
  c.adam_eps = preset.adam_eps;
  c.value_clip = preset.value_clip;
  c.reward_clip = preset.reward_clip;
  c.bootstrap_truncation = f.truncation.empty() ? preset.bootstrap_truncation
                                                : f.truncation == "bootstrap";
  c.minibatch_adv_norm = preset.minibatch_adv_norm;
  c.joint_grad_clip = preset.joint_grad_clip;
  c.value_loss_coef = preset.value_loss_coef;

  absl::StatusOr<const Task*> task = FindTask(c.env);
  if (!task.ok()) return task.status();
  c.env = (*task)->spec().id;
  if (c.env == "reacher" &&
      f.preset_options.at("--batch-steps")->count() == 0 &&
      c.preset == "paper") {
    c.batch_steps = 500;  // Table 1 of the paper.
  }
  static const std::map<std::string, Algo> kAlgos = {
      {"ppo", Algo::kPpo},
      {"ppo-sts", Algo::kPpoSts},
      {"ppo-mbs", Algo::kPpoMbs}};
  c.algo = kAlgos.at(f.algo);
  c.kl_penalty = f.ppo_form == "kl";
  c.sts_history =
      f.sts_history == "inner" ? StsHistory::kInner : StsHistory::kBatch;
  c.mbs_start_states = f.mbs_start_states == "buffer"
                           ? MbsStartStates::kBuffer
                           : MbsStartStates::kCurrent;
  absl::StatusOr<JsConstant> js = ParseJsConstant(f.js_c);
  if (!js.ok()) return js.status();
  c.js_c = *js;
  if (f.fixed_alpha >= 0.0) c.fixed_alpha = f.fixed_alpha;
  if (absl::Status s = ValidateConfig(c); !s.ok()) {
    return s;
  }
  if (f.resume_if_exists) {
    if (absl::Status s = ResolveResumeIfExists(&c, "--resume-if-exists");
        !s.ok()) {
      return s;
    }
  }
  return c;
}

void AddTrainFlags(CLI::App* cmd, TrainFlags* flags) {
  TrainConfig& c = flags->config;
  cmd->add_option("--env", c.env, "Task id (see `shrinkrl envs`)")
      ->capture_default_str();
  cmd->add_option("--algo", flags->algo, "ppo | ppo-sts | ppo-mbs")
      ->check(CLI::IsMember({"ppo", "ppo-sts", "ppo-mbs"}))
      ->capture_default_str();
  cmd->add_option("--preset", c.preset,
                  "paper | cleanrl (defaults the flags below)")
      ->check(CLI::IsMember({"paper", "cleanrl"}))
      ->capture_default_str();
  cmd->add_option("--steps", c.steps, "Training environment steps")
      ->capture_default_str();
  cmd->add_option("--seed", c.seed, "Seed of every random stream")
      ->capture_default_str();
  cmd->add_option("--name", c.name, "Run name (default <env>-<algo>-s<seed>)");
  cmd->add_option("--out", c.out, "Parent folder of run directories")
      ->capture_default_str();
  CLI::Option* resume =
      cmd->add_flag("--resume", c.resume, "Continue the run directory");
  cmd->add_flag("--resume-if-exists", flags->resume_if_exists,
                "Continue the run directory when it has a checkpoint, else "
                "start afresh (one stopped before its first checkpoint is "
                "moved aside); a finished run is refused (for restarts by a "
                "service manager)")
      ->excludes(resume);
  cmd->add_option("--actors", c.actors, "Actors")->capture_default_str();
  cmd->add_option("--envs-per-actor", c.envs_per_actor,
                  "Environments per actor")
      ->capture_default_str();
  auto& po = flags->preset_options;
  po["--batch-steps"] =
      cmd->add_option("--batch-steps", c.batch_steps,
                      "Steps per policy iteration (paper 5000, "
                      "Reacher 500; cleanrl 2048)");
  po["--inner-iters"] =
      cmd->add_option("--inner-iters", c.inner_iters,
                      "Passes over each batch (paper 30, cleanrl 10)");
  po["--minibatches"] =
      cmd->add_option("--minibatches", c.minibatches,
                      "Gradient steps per pass (paper 1, cleanrl 32)");
  po["--policy-lr"] =
      cmd->add_option("--policy-lr", c.policy_lr, "Policy Adam lr (3e-4)");
  po["--value-lr"] = cmd->add_option(
      "--value-lr", c.value_lr, "Value Adam lr (paper 1e-3, cleanrl 3e-4)");
  po["--max-grad-norm"] =
      cmd->add_option("--max-grad-norm", c.max_grad_norm,
                      "Global gradient-norm clip, 0 = off (cleanrl 0.5)");
  cmd->add_option("--truncation", flags->truncation,
                  "A time-limit cut: bootstrap from V(s') (paper) | "
                  "terminate, no bootstrap (cleanrl)")
      ->check(CLI::IsMember({"bootstrap", "terminate"}));
  cmd->add_option("--subbatches", c.subbatches, "K gradient sub-batches for Q")
      ->capture_default_str();
  cmd->add_option("--clip-epsilon", c.clip_epsilon, "PPO clip range")
      ->capture_default_str();
  cmd->add_option("--entropy-coef", c.entropy_coef, "Entropy bonus")
      ->capture_default_str();
  cmd->add_option("--ppo-form", flags->ppo_form,
                  "clip (clipped surrogate) | kl (the paper's KL penalty)")
      ->check(CLI::IsMember({"clip", "kl"}))
      ->capture_default_str();
  cmd->add_option("--kl-coef", c.kl_coef,
                  "KL-penalty coefficient (--ppo-form kl)")
      ->capture_default_str();
  cmd->add_option("--js-c", flags->js_c,
                  "whitened (p - 2) | bock (p~ - 2) | euclid | calibrated "
                  "((ell_null/p)(p - 2), needs an even --subbatches >= 4)")
      ->capture_default_str();
  cmd->add_option("--js-c-scale", c.js_c_scale, "Multiplier of the JS constant")
      ->capture_default_str();
  cmd->add_flag("--js-blockwise", c.js_blockwise,
                "One James-Stein alpha per parameter tensor");
  cmd->add_option("--fixed-alpha", flags->fixed_alpha,
                  "Fixed combination t + A (g_c - t) instead of James-Stein");
  cmd->add_option("--sts-rho", c.sts_rho, "STS recency weight")
      ->capture_default_str();
  cmd->add_option("--sts-history", flags->sts_history, "batch | inner")
      ->check(CLI::IsMember({"batch", "inner"}))
      ->capture_default_str();
  cmd->add_option("--mbs-horizon", c.mbs_horizon, "Imaginary horizon T_p")
      ->capture_default_str();
  cmd->add_option("--mbs-imagined-steps", c.mbs_imagined_steps,
                  "Imaginary steps per iteration (the paper's 25 000)")
      ->capture_default_str();
  cmd->add_option("--mbs-start-states", flags->mbs_start_states,
                  "current (forward the batch, then imagine from its states: "
                  "the paper's order) | buffer (imagine from the replay "
                  "buffer first)")
      ->check(CLI::IsMember({"current", "buffer"}))
      ->capture_default_str();
  cmd->add_flag("--mbs-strict", c.mbs_strict,
                "Wait for the model server instead of falling back");
  cmd->add_flag("--sync-model", c.sync_model,
                "Wait for each scheduled model training");
  cmd->add_option("--max-policy-lag", c.max_policy_lag,
                  "Oldest version admitted")
      ->capture_default_str();
  cmd->add_option("--grant-timeout", flags->grant_timeout_s,
                  "Seconds an actor may owe steps and send nothing before "
                  "the learner grants them to the other actors (0: never; "
                  "separate processes only)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  cmd->add_option("--eval-every-steps", c.eval_every_steps,
                  "Evaluation period in env steps")
      ->capture_default_str();
  cmd->add_option("--eval-steps", c.eval_steps,
                  "Env steps per evaluation (0 = none)")
      ->capture_default_str();
  cmd->add_option("--checkpoint-every", c.checkpoint_every,
                  "Checkpoint every N iterations (and after the last)")
      ->capture_default_str();
  cmd->add_option("--keep-checkpoint-every", c.keep_checkpoint_every,
                  "Besides the newest three, keep the checkpoints of every "
                  "N-th iteration (for gradient-study); 0 = none")
      ->capture_default_str();
  cmd->add_option("--reset-noise", c.reset_noise,
                  "Scale of the reset distribution")
      ->capture_default_str();
}

void AddTrainCommandFlags(CLI::App* cmd, TrainCommandFlags* flags) {
  AddTrainFlags(cmd, &flags->train);
  cmd->add_flag(
      "--in-process", flags->in_process,
      "Learner, model server and actors in one deterministic process");
  cmd->add_flag("--secure", flags->secure,
                "Mutual TLS and a token on every channel between the "
                "processes, from a throwaway CA, certificate and token in "
                "<run>/tls/ (0600)")
      ->excludes("--in-process");
  cmd->add_option("--metrics-port-base", flags->metrics_port_base,
                  "Give the processes --metrics-listen on 127.0.0.1: the "
                  "learner this port, the model server the next, actor i "
                  "the one 2 + i past it (0: no metrics; docs/deploy.md, "
                  "Metrics)")
      ->check(CLI::Range(0, 65535))
      ->excludes("--in-process");
}

int ExitCodeFor(const absl::Status& status) {
  const bool user = absl::IsInvalidArgument(status) ||
                    absl::IsFailedPrecondition(status) ||
                    absl::IsNotFound(status) || absl::IsUnimplemented(status);
  return user ? kExitUsage : kExitFailure;
}

}  // namespace shrinkrl::cli
