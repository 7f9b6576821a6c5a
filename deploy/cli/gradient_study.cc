// `shrinkrl gradient-study`: the paper's Figures 1–2 measurement (issue 14;
// docs/training.md "The gradient study"). At checkpoints of a run it
// restores the learner, collects fresh on-policy batches with the
// checkpoint's policy, and compares the inner-step-0 gradient estimators
// (g_c, the run's STS or MBS target, JS⁺ towards it, fixed α) against a
// truth from many independent batches. One thread; writes one CSV.
#include "common/gradient_study.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/checkpoint.h"
#include "common/envs/env.h"
#include "common/file_util.h"
#include "common/random.h"
#include "common/shrinkage.h"
#include "common/status_macros.h"
#include "deploy/cli/commands.h"
#include "learner/config.h"
#include "learner/in_process.h"
#include "learner/learner.h"
#include "learner/run_dir.h"
#include "model_server/model_server.h"
#include "model_server/model_state_files.h"

namespace shrinkrl::cli {
namespace {

// The fixed-α baselines: t + α(g_c − t), so α weighs g_c.
constexpr double kFixedAlphas[] = {0.25, 0.5, 0.75};

struct StudyOptions {
  std::string run;
  std::string checkpoints;  // Comma-separated iterations; "" = pick.
  int truth_batches = 100;
  int replicates = 20;
  uint64_t seed = 1;
  std::string out;  // "" = <run>/gradient-study.csv.
  // 0: the MBS target of the checkpoint's frozen model. N >= 1: of a fresh
  // model of N members (retrain_elites elites, retrain_head) trained on the
  // checkpoint's replay buffer (ModelServer::TrainFresh).
  int retrain_dynamics = 0;
  int retrain_elites = 1;
  std::string retrain_head = "mse";
};

// A failure to report: the message and the exit code.
struct Failure {
  std::string message;
  int code = kExitUsage;
};

const std::vector<std::string>& StudyColumns() {
  static const auto* columns = new std::vector<std::string>{
      "iteration",  "env_steps", "estimator",   "units",         "sq_bias",
      "sq_bias_se", "variance",  "variance_se", "mse",           "mse_se",
      "alpha_mean", "alpha_min", "alpha_max",   "truth_batches", "replicates"};
  return *columns;
}

// The main checkpoints to study, oldest first: those `list` names
// (iterations), or up to four spread over the ones present (start, early,
// middle, late; a run keeps only its newest few, see docs/training.md).
absl::StatusOr<std::vector<std::string>> ChooseCheckpoints(
    const std::string& run, const std::string& list) {
  std::vector<std::string> present = MainCheckpoints(run);
  std::reverse(present.begin(), present.end());
  if (!list.empty()) {
    std::vector<std::string> chosen;
    for (absl::string_view item : absl::StrSplit(list, ',')) {
      int64_t iteration = 0;
      if (!absl::SimpleAtoi(item, &iteration) || iteration < 0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--checkpoints: '", item,
            "' is not an iteration (expected comma-separated integers >= 0)"));
      }
      const std::string path = CheckpointPath(run, "ckpt", iteration);
      if (std::find(present.begin(), present.end(), path) == present.end()) {
        return absl::NotFoundError(
            absl::StrCat("--checkpoints: no checkpoint of iteration ",
                         iteration, " in '", run, "' (no ", path, ")"));
      }
      chosen.push_back(path);
    }
    return chosen;
  }
  if (present.empty()) {
    return absl::NotFoundError(absl::StrCat(
        "--run '", run,
        "' has no checkpoints (looked for checkpoints/ckpt-*.ckpt)"));
  }
  if (present.size() <= 4) return present;
  const size_t n = present.size();
  return std::vector<std::string>{present[0], present[n / 3],
                                  present[2 * n / 3], present[n - 1]};
}

// One estimator's R draws and the α⁺ each used (JS rows only).
struct EstimatorDraws {
  std::string name;
  std::vector<Eigen::VectorXd> draws;
  std::vector<double> alphas;
};

// The checkpoint's model server (PPO-MBS runs), frozen: its model is not
// retrained on the study's batches (with --retrain-dynamics, a fresh model
// trained once on the checkpoint's buffer). Null when the run has no model
// state for the iteration.
absl::StatusOr<std::unique_ptr<ModelServer>> FrozenModel(
    const StudyOptions& options, const TrainConfig& config,
    std::shared_ptr<const LoadedTask> task, int64_t iteration) {
  const std::string file = CheckpointPath(options.run, "model", iteration);
  std::error_code ec;
  if (config.algo() != TrainConfig::ppo_mbs ||
      !std::filesystem::exists(file, ec)) {
    return nullptr;
  }
  ASSIGN_OR_RETURN(const proto::Checkpoint state, ModelStateFiles::Read(file));
  ModelServerOptions server_options = InProcessModelServerOptions(config);
  if (options.retrain_dynamics > 0) {
    server_options.ensemble = {.members = options.retrain_dynamics,
                               .elites = options.retrain_elites};
    server_options.model.gaussian = options.retrain_head == "gaussian";
  }
  ASSIGN_OR_RETURN(std::unique_ptr<ModelServer> server,
                   ModelServer::Create(std::move(task), server_options));
  const absl::Status s = options.retrain_dynamics > 0
                             ? server->TrainFresh(state)
                             : server->FromCheckpoint(state);
  if (!s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("model checkpoint '", file, "': ", s.message()));
  }
  return server;
}

// Collects `count` batches with `actors` and probes inner step 0 of each.
// With `model`, each batch's transitions are added to its buffer and the
// MBS target is imagined from the batch's own states (the paper's order,
// --mbs-start-states current) with the run's horizon and step count.
absl::StatusOr<std::vector<GradientProbe>> ProbeBatches(
    const Learner& learner, BatchSource& actors, int count,
    const TrainConfig& config, ModelServer* model, Rng& seeds) {
  std::vector<GradientProbe> probes;
  const PolicySnapshot snapshot = learner.Snapshot();
  for (int i = 0; i < count; ++i) {
    ASSIGN_OR_RETURN(CollectedBatch batch, actors.Collect(snapshot));
    std::optional<std::vector<TrajectoryChunk>> imagined;
    if (model != nullptr) {
      int steps = 0;
      for (const TrajectoryChunk& c : batch.chunks) {
        RETURN_IF_ERROR(model->AddTransitions(c));
        steps += c.length();
      }
      absl::StatusOr<std::vector<TrajectoryChunk>> rollouts =
          model->Imagine({.policy = snapshot,
                          .num_steps = config.mbs_imagined_steps(),
                          .horizon = config.mbs_horizon(),
                          .seed = seeds.Next(),
                          .start_from_newest = steps});
      if (rollouts.ok()) {
        imagined = std::move(*rollouts);
      } else if (!absl::IsFailedPrecondition(rollouts.status())) {
        return rollouts.status();
      }  // No model trained yet: no target, as the learner falls back.
    }
    ASSIGN_OR_RETURN(GradientProbe probe, learner.ProbeFirstInnerStep(
                                              std::move(batch.chunks),
                                              imagined ? &*imagined : nullptr));
    probes.push_back(std::move(probe));
  }
  return probes;
}

// The truth: the mean of the truth batches' g_c, the variance of that mean
// (their sample variance / T, subtracted by EstimateError), and the
// whitening variances: the mean over the truth batches of Q̂.
struct Truth {
  StudyTruth truth;
  Eigen::VectorXd q;
};

Truth MakeTruth(const std::vector<GradientProbe>& probes) {
  const double t = static_cast<double>(probes.size());
  SubBatchMoments moments(probes.front().stats.gradient.size());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(moments.size());
  for (const GradientProbe& p : probes) {
    moments.Add(p.stats.gradient);
    q += p.stats.variance / t;
  }
  return {.truth = {.mean = moments.Mean(),
                    .variance_of_mean = moments.VarianceOfMean()},
          .q = q};
}

// g_c, and with a target: the target, JS⁺ towards it (as the learner
// shrinks) and each fixed α.
std::vector<EstimatorDraws> Estimators(const Learner& learner,
                                       const std::vector<GradientProbe>& reps,
                                       const std::string& target_name) {
  std::vector<EstimatorDraws> out(1);
  out[0].name = "g_c";
  for (const GradientProbe& p : reps) out[0].draws.push_back(p.stats.gradient);
  for (const GradientProbe& p : reps) {
    if (!p.target) return out;  // Target rows need a target in every draw.
  }
  EstimatorDraws target, js;
  target.name = target_name;
  js.name = absl::StrCat("js_", target_name);
  std::vector<EstimatorDraws> fixed(std::size(kFixedAlphas));
  for (size_t a = 0; a < fixed.size(); ++a) {
    fixed[a].name = absl::StrCat("alpha", kFixedAlphas[a], "_", target_name);
  }
  for (const GradientProbe& p : reps) {
    target.draws.push_back(*p.target);
    Eigen::VectorXd combined;
    js.alphas.push_back(learner.Shrink(p.stats, *p.target, &combined).alpha);
    js.draws.push_back(std::move(combined));
    for (size_t a = 0; a < fixed.size(); ++a) {
      fixed[a].draws.push_back(
          FixedAlphaCombine(p.stats.gradient, *p.target, kFixedAlphas[a]));
      fixed[a].alphas.push_back(kFixedAlphas[a]);
    }
  }
  out.push_back(std::move(target));
  out.push_back(std::move(js));
  for (EstimatorDraws& f : fixed) out.push_back(std::move(f));
  return out;
}

// Studies one checkpoint and appends its rows.
absl::Status StudyCheckpoint(const StudyOptions& options,
                             const TrainConfig& config,
                             std::shared_ptr<const LoadedTask> task,
                             const std::string& file, CsvWriter& csv) {
  const auto start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const proto::Checkpoint checkpoint, ReadCheckpoint(file));
  ASSIGN_OR_RETURN(std::unique_ptr<Learner> learner,
                   Learner::Create(config, task));
  if (absl::Status s = learner->LoadFrom(checkpoint); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", file, "': ", s.message()));
  }
  // Fresh actors per checkpoint, seeded by --seed and the iteration, so a
  // checkpoint's batches do not depend on which others are studied.
  TrainConfig actors_config = config;
  actors_config.set_seed(Rng(options.seed).Fork(checkpoint.iteration()).Next());
  std::unique_ptr<BatchSource> actors = MakeLocalActors(actors_config, task);
  ASSIGN_OR_RETURN(const std::unique_ptr<ModelServer> model,
                   FrozenModel(options, config, task, checkpoint.iteration()));
  Rng imagine_seeds = Rng(actors_config.seed()).Fork(0x1A6);
  ASSIGN_OR_RETURN(const std::vector<GradientProbe> truth_probes,
                   ProbeBatches(*learner, *actors, options.truth_batches,
                                config, nullptr, imagine_seeds));
  const Truth truth = MakeTruth(truth_probes);
  ASSIGN_OR_RETURN(const std::vector<GradientProbe> reps,
                   ProbeBatches(*learner, *actors, options.replicates, config,
                                model.get(), imagine_seeds));
  const std::string target_name =
      config.algo() == TrainConfig::ppo_mbs ? "mbs" : "sts";
  const Eigen::VectorXd euclid = Eigen::VectorXd::Ones(truth.q.size());
  const Eigen::VectorXd whitened = WhiteningWeights(truth.q);
  const std::vector<EstimatorDraws> estimators =
      Estimators(*learner, reps, target_name);
  for (const EstimatorDraws& e : estimators) {
    const AlphaSummary alpha = SummarizeAlphas(e.alphas);
    for (const auto& [units, weights] :
         {std::pair{"euclid", &euclid}, std::pair{"whitened", &whitened}}) {
      const ErrorStats s = EstimateError(e.draws, truth.truth, *weights);
      auto alpha_column = [&](double v) {
        return e.alphas.empty() ? std::string() : CsvNumber(v);
      };
      RETURN_IF_ERROR(csv.Append(
          {absl::StrCat(checkpoint.iteration()),
           absl::StrCat(checkpoint.env_steps()), e.name, units,
           CsvNumber(s.sq_bias), CsvNumber(s.sq_bias_se), CsvNumber(s.variance),
           CsvNumber(s.variance_se), CsvNumber(s.mse), CsvNumber(s.mse_se),
           alpha_column(alpha.mean), alpha_column(alpha.min),
           alpha_column(alpha.max), absl::StrCat(options.truth_batches),
           absl::StrCat(options.replicates)}));
    }
  }
  std::fprintf(
      stderr,
      "gradient-study: iteration %lld (%lld env steps): %d + %d batches of "
      "%d steps in %.1f s%s\n",
      static_cast<long long>(checkpoint.iteration()),
      static_cast<long long>(checkpoint.env_steps()), options.truth_batches,
      options.replicates, config.batch_steps(),
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count(),
      estimators.size() > 1 ? "" : " (no target: g_c only)");
  return absl::OkStatus();
}

std::optional<Failure> RunStudy(const StudyOptions& options) {
  if (options.retrain_dynamics > 0 &&
      options.retrain_elites > options.retrain_dynamics) {
    return Failure{absl::StrCat("--retrain-elites ", options.retrain_elites,
                                ": expected at most --retrain-dynamics (",
                                options.retrain_dynamics, ")")};
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(options.run, ec)) {
    return Failure{absl::StrCat("--run '", options.run,
                                "' is not a directory (expected a run "
                                "directory written by `shrinkrl train`)")};
  }
  const std::string config_file = options.run + "/config.json";
  absl::StatusOr<std::string> json = ReadFile(config_file);
  if (!json.ok()) {
    return Failure{absl::StrCat("--run '", options.run, "' has no readable ",
                                "config.json (", json.status().message(), ")")};
  }
  absl::StatusOr<TrainConfig> config = ConfigFromJson(*json, config_file);
  if (!config.ok()) return Failure{std::string(config.status().message())};
  absl::StatusOr<std::vector<std::string>> files =
      ChooseCheckpoints(options.run, options.checkpoints);
  if (!files.ok()) return Failure{std::string(files.status().message())};
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(config->env(), config->task_file());
  if (!task.ok()) {
    return Failure{std::string(task.status().message()), kExitFailure};
  }
  const std::string out =
      options.out.empty() ? options.run + "/gradient-study.csv" : options.out;
  // A fresh file: CsvWriter appends, and rows of an earlier study with
  // other settings must not mix with these.
  std::filesystem::remove(out, ec);
  absl::StatusOr<std::unique_ptr<CsvWriter>> csv =
      CsvWriter::Open(out, StudyColumns());
  if (!csv.ok()) {
    return Failure{absl::StrCat("--out: ", csv.status().message())};
  }
  for (const std::string& file : *files) {
    if (absl::Status s = StudyCheckpoint(options, *config, *task, file, **csv);
        !s.ok()) {
      return Failure{std::string(s.message()),
                     absl::IsInvalidArgument(s) ? kExitUsage : kExitFailure};
    }
  }
  std::printf("wrote %s\n", out.c_str());
  return std::nullopt;
}

}  // namespace

void AddGradientStudyCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<StudyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "gradient-study",
      "The paper's gradient study (Figures 1-2): at checkpoints of a run, "
      "the squared bias, variance and MSE of the inner-step-0 gradient "
      "estimators (g_c; for PPO-STS runs the STS target, JS+ towards it and "
      "t + A (g_c - t) for A = 0.25, 0.5, 0.75; for PPO-MBS runs the same "
      "with the MBS target of the checkpoint's frozen model) against a "
      "truth from fresh batches of the checkpoint's policy, in Euclidean "
      "and whitened units (docs/training.md)");
  cmd->add_option("--run", options->run, "A run directory (runs/<name>)")
      ->required();
  cmd->add_option("--checkpoints", options->checkpoints,
                  "Comma-separated iterations to study (default: up to four "
                  "spread over the checkpoints present)");
  cmd->add_option("--truth-batches", options->truth_batches,
                  "Batches whose mean gradient is the truth (its own "
                  "variance is subtracted)")
      ->check(CLI::Range(2, 1'000'000))
      ->capture_default_str();
  cmd->add_option("--replicates", options->replicates,
                  "Independent ordinary batches R per estimator")
      ->check(CLI::Range(3, 1'000'000))
      ->capture_default_str();
  cmd->add_option("--seed", options->seed,
                  "Seed of the study's actors (independent of the run's)")
      ->capture_default_str();
  cmd->add_option("--retrain-dynamics", options->retrain_dynamics,
                  "PPO-MBS runs: imagine with a fresh dynamics model of this "
                  "many ensemble members trained on the checkpoint's replay "
                  "buffer instead of the checkpoint's own model (0)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  cmd->add_option("--retrain-elites", options->retrain_elites,
                  "Elites of the --retrain-dynamics ensemble")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--retrain-head", options->retrain_head,
                  "Head of the --retrain-dynamics members: mse | gaussian")
      ->check(CLI::IsMember({"mse", "gaussian"}))
      ->capture_default_str();
  cmd->add_option(
      "--out", options->out,
      "CSV to write, replacing it (default <run>/gradient-study.csv)");
  cmd->callback([options, exit_code] {
    if (std::optional<Failure> f = RunStudy(*options)) {
      std::fprintf(stderr, "shrinkrl gradient-study: %s\n", f->message.c_str());
      *exit_code = f->code;
      return;
    }
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
