#include "deploy/cli/train_flags.h"

#include <cstdio>
#include <filesystem>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/time/clock.h"
#include "common/check.h"
#include "common/envs/env.h"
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
    if (*steps >= c->steps()) {
      return absl::FailedPreconditionError(absl::StrCat(
          who, ": the run in '", dir, "' is finished (", *steps, " of --steps ",
          c->steps(),
          "); raise --steps to extend it, or choose another --name"));
    }
    c->set_resume(true);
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
  if (absl::Status s = ApplyPreset(c.preset(), &preset); !s.ok()) {
    return s;
  }
  const auto given = [&](const char* flag) {
    return f.preset_options.at(flag)->count() > 0;
  };
  if (!given("--batch-steps")) c.set_batch_steps(preset.batch_steps());
  if (!given("--inner-iters")) c.set_inner_iters(preset.inner_iters());
  if (!given("--minibatches")) c.set_minibatches(preset.minibatches());
  if (!given("--policy-lr")) c.set_policy_lr(preset.policy_lr());
  if (!given("--value-lr")) c.set_value_lr(preset.value_lr());
  if (!given("--max-grad-norm")) c.set_max_grad_norm(preset.max_grad_norm());
  c.set_anneal_lr(preset.anneal_lr());
  c.set_adam_eps(preset.adam_eps());
  c.set_value_clip(preset.value_clip());
  c.set_reward_clip(preset.reward_clip());
  c.set_bootstrap_truncation(f.truncation.empty()
                                 ? preset.bootstrap_truncation()
                                 : f.truncation == "bootstrap");
  c.set_minibatch_adv_norm(preset.minibatch_adv_norm());
  c.set_joint_grad_clip(preset.joint_grad_clip());
  c.set_value_loss_coef(preset.value_loss_coef());

  if (!c.task_file().empty()) {
    c.set_task_file(std::filesystem::absolute(c.task_file()).string());
  }
  // --env's default names no task when a task file is given.
  const bool env_given = f.env_option != nullptr && f.env_option->count() > 0;
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(
          env_given || c.task_file().empty() ? c.env() : "", c.task_file());
  if (!task.ok()) return task.status();
  c.set_env((*task)->spec().id);
  c.set_task_hash((*task)->spec_hash());
  if (!given("--batch-steps") && c.preset() == "paper") {
    c.set_batch_steps((*task)->spec().paper_batch_steps);
  }
  if (f.fixed_alpha >= 0.0) c.set_fixed_alpha(f.fixed_alpha);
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

namespace {

using google::protobuf::FieldDescriptor;

// `flag` sets the TrainConfig field `field` of `*c` (a value of its type,
// checked by the parser; a bool field is a flag without value, an enum
// one takes its values' names with '-' for '_'); the help shows the
// field's value now, its default.
CLI::Option* AddField(CLI::App* cmd, const std::string& flag, TrainConfig* c,
                      const char* field, const std::string& help) {
  const FieldDescriptor* f = TrainConfig::descriptor()->FindFieldByName(field);
  SHRINKRL_CHECK(f != nullptr, "AddField names a TrainConfig field");
  const google::protobuf::Reflection* r = c->GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      return cmd
          ->add_option_function<int32_t>(
              flag, [=](int32_t v) { r->SetInt32(c, f, v); }, help)
          ->default_str(absl::StrCat(r->GetInt32(*c, f)));
    case FieldDescriptor::CPPTYPE_INT64:
      return cmd
          ->add_option_function<int64_t>(
              flag, [=](int64_t v) { r->SetInt64(c, f, v); }, help)
          ->default_str(absl::StrCat(r->GetInt64(*c, f)));
    case FieldDescriptor::CPPTYPE_UINT64:
      return cmd
          ->add_option_function<uint64_t>(
              flag, [=](uint64_t v) { r->SetUInt64(c, f, v); }, help)
          ->default_str(absl::StrCat(r->GetUInt64(*c, f)));
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return cmd
          ->add_option_function<double>(
              flag, [=](double v) { r->SetDouble(c, f, v); }, help)
          ->default_str(absl::StrCat(r->GetDouble(*c, f)));
    case FieldDescriptor::CPPTYPE_STRING:
      return cmd
          ->add_option_function<std::string>(
              flag, [=](const std::string& v) { r->SetString(c, f, v); }, help)
          ->default_str(r->GetString(*c, f));
    case FieldDescriptor::CPPTYPE_BOOL:
      return cmd->add_flag_function(
          flag, [=](int64_t n) { r->SetBool(c, f, n > 0); }, help);
    case FieldDescriptor::CPPTYPE_ENUM: {
      std::vector<std::string> names;
      for (int i = 0; i < f->enum_type()->value_count(); ++i) {
        names.push_back(absl::StrReplaceAll(f->enum_type()->value(i)->name(),
                                            {{"_", "-"}}));
      }
      return cmd
          ->add_option_function<std::string>(
              flag,
              [=](const std::string& v) {
                r->SetEnum(c, f,
                           f->enum_type()->FindValueByName(
                               absl::StrReplaceAll(v, {{"-", "_"}})));
              },
              help)
          ->check(CLI::IsMember(names))
          ->default_str(
              absl::StrReplaceAll(r->GetEnum(*c, f)->name(), {{"_", "-"}}));
    }
    default:
      SHRINKRL_CHECK(false, "AddField: a TrainConfig field of a flag's type");
      return nullptr;
  }
}

}  // namespace

void AddTrainFlags(CLI::App* cmd, TrainFlags* flags) {
  TrainConfig* c = &flags->config;
  flags->env_option = AddField(cmd, "--env", c, "env",
                               "Built-in task id (see `shrinkrl envs`)");
  AddField(cmd, "--task", c, "task_file",
           "Task file (docs/tasks.md) instead of a built-in --env (given "
           "both, --env must name the file's task)");
  AddField(cmd, "--algo", c, "algo", "ppo | ppo-sts | ppo-mbs");
  AddField(cmd, "--preset", c, "preset",
           "paper | cleanrl (defaults the flags below)")
      ->check(CLI::IsMember({"paper", "cleanrl"}));
  AddField(cmd, "--steps", c, "steps", "Training environment steps");
  AddField(cmd, "--seed", c, "seed", "Seed of every random stream");
  AddField(cmd, "--name", c, "name", "Run name (default <env>-<algo>-s<seed>)");
  AddField(cmd, "--out", c, "out", "Parent folder of run directories");
  CLI::Option* resume =
      AddField(cmd, "--resume", c, "resume", "Continue the run directory");
  cmd->add_flag("--resume-if-exists", flags->resume_if_exists,
                "Continue the run directory when it has a checkpoint, else "
                "start afresh (one stopped before its first checkpoint is "
                "moved aside); a finished run is refused (for restarts by a "
                "service manager)")
      ->excludes(resume);
  AddField(cmd, "--actors", c, "actors", "Actors");
  AddField(cmd, "--envs-per-actor", c, "envs_per_actor",
           "Environments per actor");
  // The preset decides these defaults: the help names both presets'.
  auto& po = flags->preset_options;
  po["--batch-steps"] = AddField(cmd, "--batch-steps", c, "batch_steps",
                                 "Steps per policy iteration (paper 5000, "
                                 "Reacher 500; cleanrl 2048)");
  po["--inner-iters"] =
      AddField(cmd, "--inner-iters", c, "inner_iters",
               "Passes over each batch (paper 30, cleanrl 10)");
  po["--minibatches"] =
      AddField(cmd, "--minibatches", c, "minibatches",
               "Gradient steps per pass (paper 1, cleanrl 32)");
  po["--policy-lr"] =
      AddField(cmd, "--policy-lr", c, "policy_lr", "Policy Adam lr (3e-4)");
  po["--value-lr"] = AddField(cmd, "--value-lr", c, "value_lr",
                              "Value Adam lr (paper 1e-3, cleanrl 3e-4)");
  po["--max-grad-norm"] =
      AddField(cmd, "--max-grad-norm", c, "max_grad_norm",
               "Global gradient-norm clip, 0 = off (cleanrl 0.5)");
  for (auto& [flag, option] : po) option->default_str("");
  cmd->add_option("--truncation", flags->truncation,
                  "A time-limit cut: bootstrap from V(s') (paper) | "
                  "terminate, no bootstrap (cleanrl)")
      ->check(CLI::IsMember({"bootstrap", "terminate"}));
  AddField(cmd, "--subbatches", c, "subbatches",
           "K gradient sub-batches for Q");
  AddField(cmd, "--clip-epsilon", c, "clip_epsilon", "PPO clip range");
  AddField(cmd, "--entropy-coef", c, "entropy_coef", "Entropy bonus");
  AddField(cmd, "--ppo-form", c, "ppo_form",
           "clip (clipped surrogate) | kl (the paper's KL penalty)");
  AddField(cmd, "--kl-coef", c, "kl_coef",
           "KL-penalty coefficient (--ppo-form kl)");
  AddField(cmd, "--js-c", c, "js_c",
           "whitened (p - 2) | bock (p~ - 2) | euclid | calibrated "
           "((ell_null/p)(p - 2), needs an even --subbatches >= 4)");
  AddField(cmd, "--js-c-scale", c, "js_c_scale",
           "Multiplier of the JS constant");
  AddField(cmd, "--js-blockwise", c, "js_blockwise",
           "One James-Stein alpha per parameter tensor");
  cmd->add_option("--fixed-alpha", flags->fixed_alpha,
                  "Fixed combination t + A (g_c - t) instead of James-Stein");
  AddField(cmd, "--sts-rho", c, "sts_rho", "STS recency weight");
  AddField(cmd, "--sts-history", c, "sts_history", "batch | inner");
  AddField(cmd, "--mbs-horizon", c, "mbs_horizon", "Imaginary horizon T_p");
  AddField(cmd, "--mbs-imagined-steps", c, "mbs_imagined_steps",
           "Imaginary steps per iteration (the paper's 25 000)");
  AddField(cmd, "--mbs-start-states", c, "mbs_start_states",
           "current (forward the batch, then imagine from its states: "
           "the paper's order) | buffer (imagine from the replay "
           "buffer first)");
  AddField(cmd, "--mbs-strict", c, "mbs_strict",
           "Wait for the model server instead of falling back");
  AddField(cmd, "--sync-model", c, "sync_model",
           "Wait for each scheduled model training");
  AddField(cmd, "--dynamics-ensemble", c, "dynamics_ensemble",
           "Dynamics models in the ensemble, trained in parallel, each on "
           "its own bootstrap of the data (1: the single model)");
  AddField(cmd, "--dynamics-elites", c, "dynamics_elites",
           "Ensemble members of the lowest validation error that imagine "
           "(one drawn per rollout step)");
  AddField(cmd, "--dynamics-head", c, "dynamics_head",
           "mse (the change of state) | gaussian (its mean and bounded "
           "log-variance, negative log-likelihood)");
  AddField(cmd, "--max-policy-lag", c, "max_policy_lag",
           "Oldest version admitted");
  cmd->add_option("--grant-timeout", flags->grant_timeout_s,
                  "Seconds an actor may owe steps and send nothing before "
                  "the learner grants them to the other actors (0: never; "
                  "separate processes only)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  AddField(cmd, "--eval-every-steps", c, "eval_every_steps",
           "Evaluation period in env steps");
  AddField(cmd, "--eval-steps", c, "eval_steps",
           "Env steps per evaluation (0 = none)");
  AddField(cmd, "--checkpoint-every", c, "checkpoint_every",
           "Checkpoint every N iterations (and after the last)");
  AddField(cmd, "--keep-checkpoint-every", c, "keep_checkpoint_every",
           "Besides the newest three, keep the checkpoints of every "
           "N-th iteration (for gradient-study); 0 = none");
  AddField(cmd, "--learner-threads", c, "learner_threads",
           "Threads of the update (in-process also of the actors' "
           "stepping); 0 = the machine's hardware threads (results do "
           "not depend on it)");
  AddField(cmd, "--reset-noise", c, "reset_noise",
           "Scale of the reset distribution");
  AddField(cmd, "--video-every", c, "video_every",
           "Record one episode of every N-th evaluation into "
           "videos/iter-<i>.mp4 (0 = none; changes nothing the run "
           "computes)")
      ->check(CLI::NonNegativeNumber);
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
