#include "learner/learner.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/check.h"
#include "common/checkpoint.h"
#include "common/gae.h"
#include "common/shrinkage.h"
#include "common/state_codec.h"
#include "common/status_macros.h"

namespace shrinkrl {

namespace {

// Smallest block --js-blockwise shrinks on its own.
constexpr int kMinShrinkageBlock = 16;

// (x - mean) / (std + 1e-8), std unbiased: CleanRL's per-minibatch
// advantage normalization.
void NormalizeInPlace(Vector<float>& x) {
  const Eigen::Index n = x.size();
  if (n < 2) return;
  const double mean = x.cast<double>().mean();
  const double var = (x.cast<double>().array() - mean).square().sum() / (n - 1);
  x = ((x.cast<double>().array() - mean) / (std::sqrt(var) + 1e-8))
          .cast<float>()
          .matrix();
}

}  // namespace

// A batch flattened in (actor, env, step) order, with GAE done.
struct Learner::Prepared {
  PpoBatch<float> batch;        // Normalized obs, advantages normalized.
  Vector<float> returns;        // Value targets.
  Vector<float> old_values;     // V(s_t) before this batch's updates.
  RowMatrix<float> old_mean;    // Behaviour means (KL-penalty form only).
  std::vector<double> raw_obs;  // N x obs_dim, for the normalizer update.
  double adv_mean = 0.0;        // Raw advantage statistics.
  double adv_std = 1.0;
  double return_sum = 0.0;  // Of episodes ending in the batch.
  int episodes = 0;

  // The per-sample rows `rows` (for minibatches).
  Prepared Rows(const std::vector<int>& rows) const {
    Prepared p;
    p.batch.obs = batch.obs(rows, Eigen::all);
    p.batch.actions = batch.actions(rows, Eigen::all);
    p.batch.old_log_prob = batch.old_log_prob(rows);
    p.batch.advantages = batch.advantages(rows);
    p.returns = returns(rows);
    p.old_values = old_values(rows);
    if (old_mean.rows() > 0) p.old_mean = old_mean(rows, Eigen::all);
    return p;
  }
};

Learner::Learner(const TrainConfig& config,
                 std::shared_ptr<const LoadedTask> task)
    : config_(config),
      task_(std::move(task)),
      policy_(task_->spec().obs_dim, task_->spec().act_dim),
      value_({task_->spec().obs_dim, 64, 64, 1}, Activation::kTanh),
      policy_adam_(
          policy_.num_params(),
          {.learning_rate = config.policy_lr(),
           .epsilon = config.adam_eps(),
           .max_grad_norm =
               config.joint_grad_clip() ? 0.0 : config.max_grad_norm()}),
      value_adam_(
          value_.num_params(),
          {.learning_rate = config.value_lr(),
           .epsilon = config.adam_eps(),
           .max_grad_norm =
               config.joint_grad_clip() ? 0.0 : config.max_grad_norm()}),
      obs_normalizer_(task_->spec().obs_dim),
      return_normalizer_(1),
      smoother_(policy_.num_params()),
      rng_(Rng(config.seed()).Fork(0x1EA7)),
      pool_(std::make_shared<ForkJoinPool>(
          ResolveThreads(config.learner_threads()))),
      workspaces_(pool_->size()) {
  Rng init = Rng(config.seed()).Fork(0x1417);
  policy_.Init(init);
  value_.OrthogonalInit(init, std::sqrt(2.0), 1.0);
  // One block per weight matrix, bias and the log-std; biases of the output
  // layer and the log-std (act_dim entries) are too small on their own.
  const Mlp<float>& net = policy_.mean_net();
  for (int l = 0; l < net.num_layers(); ++l) {
    blocks_.push_back(
        {net.weight_offset(l), net.sizes()[l] * net.sizes()[l + 1]});
    blocks_.push_back({net.bias_offset(l), net.sizes()[l + 1]});
  }
  blocks_.push_back({policy_.log_std_offset(), policy_.act_dim()});
  blocks_ = MergeSmallBlocks(std::move(blocks_), kMinShrinkageBlock);
}

absl::StatusOr<std::unique_ptr<Learner>> Learner::Create(
    const TrainConfig& config, std::shared_ptr<const LoadedTask> task) {
  RETURN_IF_ERROR(ValidateConfig(config));
  return std::unique_ptr<Learner>(new Learner(config, std::move(task)));
}

PolicySnapshot Learner::Snapshot() const {
  return MakeSnapshot(version_, policy_, obs_normalizer_);
}

void Learner::ShapeRewards(const std::vector<TrajectoryChunk>& chunks,
                           bool update_reward_scaler,
                           std::vector<double>& rewards) {
  const int n = static_cast<int>(rewards.size());
  // Reward scaling by the running std of the discounted return; imaginary
  // rewards use the real batch's scale without updating it.
  if (config_.scale_reward()) {
    if (update_reward_scaler) {
      int row = 0;
      std::vector<double> discounted(n);
      for (const TrajectoryChunk& c : chunks) {
        double& ret = stream_returns_[{c.actor_id, c.env_index}];
        for (int t = 0; t < c.length(); ++t, ++row) {
          ret = ret * config_.gamma() + rewards[row];
          discounted[row] = ret;
        }
        if (c.ends_episode()) ret = 0.0;
      }
      return_normalizer_.Update(discounted);
    }
    const double scale =
        1.0 / std::sqrt(return_normalizer_.variance()(0) + 1e-8);
    for (double& r : rewards) r *= scale;
  }
  if (config_.reward_clip() > 0) {
    for (double& r : rewards) {
      r = std::clamp(r, -config_.reward_clip(), config_.reward_clip());
    }
  }
}

Learner::Prepared Learner::Prepare(const std::vector<TrajectoryChunk>& chunks,
                                   bool update_reward_scaler,
                                   const Prepared* real) {
  const TaskSpec& spec = task_->spec();
  const int obs_dim = spec.obs_dim, act_dim = spec.act_dim;
  const int sd = spec.model_state_dim();
  int n = 0, n_states = 0;
  for (const TrajectoryChunk& c : chunks) {
    n += c.length();
    n_states += c.length() + 1;
  }
  Prepared p;
  p.raw_obs.resize(static_cast<size_t>(n) * obs_dim);
  RowMatrix<float> all_obs(n_states, obs_dim);
  p.batch.actions.resize(n, act_dim);
  p.batch.old_log_prob.resize(n);
  std::vector<double> rewards(n);
  {
    int row = 0, srow = 0;
    for (const TrajectoryChunk& c : chunks) {
      for (int t = 0; t <= c.length(); ++t) {
        for (int j = 0; j < obs_dim; ++j) {
          all_obs(srow, j) = static_cast<float>(c.states[t * sd + j]);
        }
        ++srow;
        if (t == c.length()) break;
        for (int j = 0; j < obs_dim; ++j) {
          p.raw_obs[static_cast<size_t>(row) * obs_dim + j] =
              c.states[t * sd + j];
        }
        for (int j = 0; j < act_dim; ++j) {
          p.batch.actions(row, j) =
              static_cast<float>(c.actions[t * act_dim + j]);
        }
        p.batch.old_log_prob(row) = static_cast<float>(c.log_probs[t]);
        rewards[row] = c.rewards[t];
        ++row;
      }
      if (c.ends_episode() && c.actor_id >= 0) {
        p.return_sum += c.episode_return;
        ++p.episodes;
      }
    }
  }
  if (config_.normalize_obs()) {
    obs_normalizer_.Normalize<float>(
        std::span<float>(all_obs.data(), all_obs.size()));
  }
  ShapeRewards(chunks, update_reward_scaler, rewards);
  // Values of every state, then GAE chunk by chunk.
  Mlp<float>::Workspace ws;
  value_.Forward(all_obs, &ws);
  const RowMatrix<float>& v = ws.output();
  std::vector<double> advantages(n), returns(n);
  {
    std::vector<GaeStep> steps;
    int row = 0, srow = 0;
    for (const TrajectoryChunk& c : chunks) {
      steps.assign(c.length(), {});
      for (int t = 0; t < c.length(); ++t) {
        steps[t] = {.reward = rewards[row + t],
                    .value = v(srow + t, 0),
                    .next_value = v(srow + t + 1, 0)};
      }
      // Real episodes cut by the time limit bootstrap unless the preset
      // says not to (CleanRL); imaginary rollouts (actor -1) always do.
      steps.back().terminated =
          c.terminated ||
          (c.truncated && !config_.bootstrap_truncation() && c.actor_id >= 0);
      steps.back().segment_end = true;
      ComputeGae(steps, config_.gamma(), config_.gae_lambda(),
                 std::span<double>(advantages).subspan(row, c.length()),
                 std::span<double>(returns).subspan(row, c.length()));
      row += c.length();
      srow += c.length() + 1;
    }
  }
  // Observation rows of the steps (all states minus each chunk's last).
  p.batch.obs.resize(n, obs_dim);
  {
    int row = 0, srow = 0;
    for (const TrajectoryChunk& c : chunks) {
      p.batch.obs.middleRows(row, c.length()) =
          all_obs.middleRows(srow, c.length());
      row += c.length();
      srow += c.length() + 1;
    }
  }
  p.returns = Eigen::Map<Eigen::VectorXd>(returns.data(), n).cast<float>();
  p.old_values.resize(n);
  {
    int row = 0, srow = 0;
    for (const TrajectoryChunk& c : chunks) {
      p.old_values.segment(row, c.length()) =
          v.col(0).segment(srow, c.length());
      row += c.length();
      srow += c.length() + 1;
    }
  }
  double mean = std::accumulate(advantages.begin(), advantages.end(), 0.0) / n;
  double var = 0.0;
  for (double a : advantages) var += (a - mean) * (a - mean);
  p.adv_mean = mean;
  p.adv_std = n > 1 ? std::sqrt(var / (n - 1)) : 1.0;
  // Imaginary advantages are normalized with the real batch's statistics,
  // so a scale mismatch does not read as bias (docs/design.md §4 "MBS").
  const double m = real ? real->adv_mean : p.adv_mean;
  const double s = real ? real->adv_std : p.adv_std;
  p.batch.advantages.resize(n);
  for (int i = 0; i < n; ++i) {
    p.batch.advantages(i) =
        static_cast<float>((advantages[i] - m) / (s + 1e-8));
  }
  return p;
}

ShrinkStep Learner::Shrink(const PolicyGradientStats& stats,
                           const Eigen::VectorXd& target,
                           Eigen::VectorXd* combined) const {
  if (config_.has_fixed_alpha()) {
    *combined =
        FixedAlphaCombine(stats.gradient, target, config_.fixed_alpha());
    const double norm = stats.gradient.norm();
    return {.measured = false,
            .alpha = config_.fixed_alpha(),
            .relative_change =
                norm > 0 ? (*combined - stats.gradient).norm() / norm : 0.0,
            .distance = (stats.gradient - target).norm()};
  }
  std::optional<double> null_ratio;
  if (stats.null_ell) {
    null_ratio =
        *stats.null_ell / std::max<Eigen::Index>(stats.gradient.size(), 1);
  }
  // UpdateOrPoison refused minibatches too small for the null beforehand.
  SHRINKRL_CHECK(config_.js_c() != TrainConfig::calibrated || null_ratio,
                 "--js-c calibrated without a measured cross-fitted null");
  const ShrinkageOptions options{.constant = JsConstantOf(config_),
                                 .c_scale = config_.js_c_scale(),
                                 .num_subbatches = stats.num_subbatches,
                                 .null_ell_over_p = null_ratio};
  if (config_.js_blockwise()) {
    BlockwiseShrinkageResult r = BlockwiseJamesSteinShrink(
        stats.gradient, target, stats.variance, blocks_, options);
    *combined = std::move(r.combined);
    return {.alpha = r.alpha,
            .ell_over_p = r.ell_over_p,
            .js_c = r.c,
            .p_tilde = r.p_tilde,
            .alpha0 = r.alpha0,
            .ell_null_over_p = null_ratio,
            .clamped_low = r.clamped_low_fraction,
            .clamped_high = r.clamped_high_fraction,
            .relative_change = r.relative_change,
            .distance = r.distance};
  }
  ShrinkageResult r =
      JamesSteinShrink(stats.gradient, target, stats.variance, options);
  *combined = std::move(r.combined);
  return {.alpha = r.alpha,
          .ell_over_p = r.ell / std::max(r.p, 1),
          .js_c = r.c,
          .p_tilde = r.p_tilde,
          .alpha0 = r.alpha0,
          .ell_null_over_p = null_ratio,
          .clamped_low = r.clamped_low ? 1.0 : 0.0,
          .clamped_high = r.clamped_high ? 1.0 : 0.0,
          .relative_change = r.relative_change,
          .distance = r.distance};
}

absl::StatusOr<IterationStats> Learner::Update(
    std::vector<TrajectoryChunk> batch,
    const std::vector<TrajectoryChunk>* imagined) {
  Learner before(*this);
  ASSIGN_OR_RETURN(IterationStats stats,
                   UpdateOrPoison(std::move(batch), imagined));
  if (AllFinite()) return stats;
  const int64_t next = version_;
  *this = std::move(before);
  version_ = next;
  stats.skipped = true;
  return stats;
}

bool Learner::AllFinite() const {
  const auto finite = [](const RunningNormalizer& n) {
    return n.mean().allFinite() && n.variance().allFinite();
  };
  return policy_.FlatParams().allFinite() && value_.params().allFinite() &&
         finite(obs_normalizer_) && finite(return_normalizer_);
}

absl::Status Learner::CheckAndOrder(std::vector<TrajectoryChunk>& batch) const {
  if (batch.empty()) return absl::InvalidArgumentError("empty batch");
  for (const TrajectoryChunk& c : batch) {
    if (c.policy_version > version_ ||
        c.policy_version < version_ - config_.max_policy_lag()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "chunk of version ", c.policy_version, " in the batch of version ",
          version_, " (max policy lag ", config_.max_policy_lag(), ")"));
    }
  }
  std::stable_sort(batch.begin(), batch.end(),
                   [](const TrajectoryChunk& a, const TrajectoryChunk& b) {
                     return std::pair(a.actor_id, a.env_index) <
                            std::pair(b.actor_id, b.env_index);
                   });
  return absl::OkStatus();
}

void Learner::ShuffleForEpoch(std::vector<int>& order) {
  if (config_.minibatches() <= 1) return;
  for (int i = static_cast<int>(order.size()) - 1; i > 0; --i) {
    std::swap(order[i], order[rng_.UniformInt(i + 1)]);
  }
}

const Learner::Prepared& Learner::Minibatch(const Prepared& real,
                                            const std::vector<int>& order,
                                            int m, Prepared* sub) const {
  const int mb = config_.minibatches();
  if (mb <= 1) return real;
  const int n = real.batch.size();
  // The minibatch in batch order, so the K gradient sub-batches stay
  // contiguous pieces of the ordered batch.
  std::vector<int> rows(order.begin() + static_cast<long>(n) * m / mb,
                        order.begin() + static_cast<long>(n) * (m + 1) / mb);
  std::sort(rows.begin(), rows.end());
  *sub = real.Rows(rows);
  if (config_.minibatch_adv_norm()) NormalizeInPlace(sub->batch.advantages);
  return *sub;
}

absl::StatusOr<GradientProbe> Learner::ProbeFirstInnerStep(
    std::vector<TrajectoryChunk> batch,
    const std::vector<TrajectoryChunk>* imagined) const {
  Learner copy(*this);
  RETURN_IF_ERROR(copy.CheckAndOrder(batch));
  const Prepared real =
      copy.Prepare(batch, /*update_reward_scaler=*/true, nullptr);
  const PpoOptions ppo = ppo_options();
  std::vector<int> order(real.batch.size());
  std::iota(order.begin(), order.end(), 0);
  copy.ShuffleForEpoch(order);
  Prepared sub;
  const Prepared& view = copy.Minibatch(real, order, 0, &sub);
  GradientProbe probe;
  probe.stats = PpoPolicyGradient(policy_, view.batch, ppo,
                                  config_.subbatches(), &copy.workspaces_[0]);
  probe.target = copy.MakeTarget(real, imagined, nullptr)->ForStep(policy_);
  return probe;
}

PolicyGradientStats Learner::StepGradients(const Prepared& view,
                                           const PpoOptions& ppo,
                                           ValueLoss* value) {
  PolicyGradientTasks<float> tasks(policy_, view.batch, ppo,
                                   config_.subbatches(), workspaces_);
  pool_->Run(tasks.num_subbatches() + 1, [&](int task, int worker) {
    if (task > 0) return tasks.RunSubBatch(task - 1, worker);
    *value =
        ValueLossAndGradient(value_, view.batch.obs, view.returns,
                             config_.value_clip() ? &view.old_values : nullptr,
                             config_.clip_epsilon());
  });
  return tasks.Finish();
}

PpoOptions Learner::ppo_options() const {
  return {.clip_epsilon = config_.clip_epsilon(),
          .clipped = config_.ppo_form() == TrainConfig::clip};
}

std::unique_ptr<ShrinkTarget> Learner::MakeTarget(
    const Prepared& real, const std::vector<TrajectoryChunk>* imagined,
    IterationStats* out) {
  switch (config_.algo()) {
    case TrainConfig::ppo:
      break;
    case TrainConfig::ppo_sts:
      return MakeStsTarget(&smoother_, config_.sts_history(),
                           config_.sts_rho());
    case TrainConfig::ppo_mbs: {
      if (imagined == nullptr || imagined->empty()) {
        if (out != nullptr) out->fallback = true;
        break;
      }
      Prepared imag = Prepare(*imagined, /*update_reward_scaler=*/false, &real);
      if (out != nullptr) out->imagined_steps = imag.batch.size();
      return MakeMbsTarget(std::move(imag.batch), ppo_options());
    }
  }
  return MakeNoTarget();
}

namespace {

// The iteration's means over its inner steps: of the losses, KL, clip
// fraction and entropy (summed into `out` by the caller) over all of them,
// and of each shrinkage field over the steps that have it.
void SummarizeInnerSteps(int inner_steps, IterationStats* out_ptr) {
  IterationStats& out = *out_ptr;
  for (const InnerStepStats& st : out.inner) {
    out.approx_kl += st.approx_kl / inner_steps;
    out.clip_frac += st.clip_frac / inner_steps;
    out.policy_loss += st.policy_loss / inner_steps;
    out.value_loss += st.value_loss / inner_steps;
  }
  out.entropy /= inner_steps;
  // Over the steps that shrank (`js_only`: and measured the JS statistics).
  // The mean of a field over the inner steps that have it (a measured one
  // with js_only; an optional field only where it is set).
  auto mean = [&](auto ShrinkStep::*field,
                  bool js_only = false) -> std::optional<double> {
    double sum = 0.0;
    int count = 0;
    for (const InnerStepStats& st : out.inner) {
      if (!st.shrink || (js_only && !st.shrink->measured)) continue;
      const std::optional<double> value = (*st.shrink).*field;
      if (!value) continue;
      sum += *value;
      ++count;
    }
    if (count == 0) return std::nullopt;
    return sum / count;
  };
  out.alpha = mean(&ShrinkStep::alpha);
  out.ell_over_p = mean(&ShrinkStep::ell_over_p, true);
  out.js_c = mean(&ShrinkStep::js_c, true);
  out.p_tilde = mean(&ShrinkStep::p_tilde, true);
  out.alpha0 = mean(&ShrinkStep::alpha0, true);
  out.ell_null_over_p = mean(&ShrinkStep::ell_null_over_p);
  out.clamped_low_frac = mean(&ShrinkStep::clamped_low, true);
  out.clamped_high_frac = mean(&ShrinkStep::clamped_high, true);
  out.relative_change = mean(&ShrinkStep::relative_change);
  out.distance = mean(&ShrinkStep::distance);
}

}  // namespace

absl::StatusOr<IterationStats> Learner::UpdateOrPoison(
    std::vector<TrajectoryChunk> batch,
    const std::vector<TrajectoryChunk>* imagined) {
  RETURN_IF_ERROR(CheckAndOrder(batch));
  IterationStats out;
  out.version = version_;
  Prepared real = Prepare(batch, /*update_reward_scaler=*/true, nullptr);
  const int n = real.batch.size();
  out.batch_steps = n;
  out.train_episodes = real.episodes;
  out.train_return = real.episodes > 0 ? real.return_sum / real.episodes : 0.0;
  const std::unique_ptr<ShrinkTarget> target = MakeTarget(real, imagined, &out);

  const PpoOptions ppo = ppo_options();
  const Vector<float> old_log_std = policy_.log_std();
  if (config_.ppo_form() == TrainConfig::kl) {
    Mlp<float>::Workspace ws;
    policy_.Mean(real.batch.obs, &ws);
    real.old_mean = ws.output();
  }
  if (config_.anneal_lr()) {
    const double total =
        std::ceil(static_cast<double>(config_.steps()) / config_.batch_steps());
    const double frac = std::max(0.0, 1.0 - version_ / total);
    policy_adam_.set_learning_rate(frac * config_.policy_lr());
    value_adam_.set_learning_rate(frac * config_.value_lr());
  }
  const int mb = config_.minibatches();
  // The smallest minibatch has n / mb rows; with fewer than K rows its
  // gradient has fewer pieces than K, which may leave no null to calibrate
  // with (ValidateConfig asks --batch-steps / --minibatches >= K).
  if (config_.js_c() == TrainConfig::calibrated && !config_.has_fixed_alpha() &&
      n / mb < config_.subbatches()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--js-c calibrated: a batch of ", n, " steps in ", mb,
        " minibatches has fewer rows per minibatch than --subbatches ",
        config_.subbatches()));
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  int inner_steps = 0;
  Prepared sub;
  for (int epoch = 0; epoch < config_.inner_iters(); ++epoch) {
    ShuffleForEpoch(order);
    for (int m = 0; m < mb; ++m) {
      const Prepared* view = &Minibatch(real, order, m, &sub);
      ValueLoss vl;
      const PolicyGradientStats stats = StepGradients(*view, ppo, &vl);
      if (inner_steps == 0) {
        out.ratio_dev_first = stats.max_ratio_deviation;
        out.clip_frac_first = stats.clip_fraction;
      }
      InnerStepStats step{.shrink = std::nullopt,
                          .approx_kl = stats.approx_kl,
                          .clip_frac = stats.clip_fraction,
                          .policy_loss = stats.loss};
      out.entropy += policy_.Entropy();

      Eigen::VectorXd combined = stats.gradient;
      if (const std::optional<Eigen::VectorXd> t = target->ForStep(policy_)) {
        step.shrink = Shrink(stats, *t, &combined);
      }
      target->AfterStep(stats.gradient);
      if (config_.ppo_form() == TrainConfig::kl) {
        combined +=
            KlPenaltyLossAndGradient(policy_, view->batch.obs, view->old_mean,
                                     old_log_std, config_.kl_coef())
                .gradient;
      }
      if (config_.entropy_coef() > 0) {
        combined += EntropyBonusGradient(policy_, config_.entropy_coef());
      }
      // The value loss does not depend on the policy: both gradients are
      // taken at the step's parameters, then (CleanRL) clipped together.
      step.value_loss = vl.loss;
      vl.gradient *= config_.value_loss_coef();
      if (config_.joint_grad_clip() && config_.max_grad_norm() > 0) {
        const double norm =
            std::sqrt(combined.squaredNorm() + vl.gradient.squaredNorm());
        if (norm > config_.max_grad_norm()) {
          combined *= config_.max_grad_norm() / norm;
          vl.gradient *= config_.max_grad_norm() / norm;
        }
      }
      Eigen::VectorXf flat = policy_.FlatParams();
      policy_adam_.Step<float>(flat, combined);
      policy_.SetFlatParams(flat);
      value_adam_.Step<float>(value_.params(), vl.gradient);
      out.inner.push_back(step);
      ++inner_steps;
    }
  }
  target->AfterUpdate(inner_steps);
  SummarizeInnerSteps(inner_steps, &out);
  if (config_.normalize_obs()) obs_normalizer_.Update(real.raw_obs);
  ++version_;
  return out;
}

absl::StatusOr<proto::LearnerState> LearnerStateOf(const proto::Checkpoint& c) {
  if (c.has_learner()) return c.learner();
  // Commit ccfa45b and before: blobs.
  auto blob = [&](const char* name) -> absl::StatusOr<std::string> {
    auto it = c.blobs().find(name);
    if (it == c.blobs().end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("learner checkpoint has no '", name, "'"));
    }
    return it->second;
  };
  proto::LearnerState state;
  ASSIGN_OR_RETURN(*state.mutable_env(), blob("env"));
  ASSIGN_OR_RETURN(const std::string version, blob("version"));
  int64_t v = 0;
  if (!absl::SimpleAtoi(version, &v)) {
    return absl::InvalidArgumentError("learner checkpoint: bad version");
  }
  state.set_version(v);
  ASSIGN_OR_RETURN(const std::string rng_bytes, blob("learner_rng"));
  Rng rng(0);
  RETURN_IF_ERROR(rng.Deserialize(rng_bytes));
  *state.mutable_rng() = rng.ToProto();
  ASSIGN_OR_RETURN(const std::string sts, blob("sts_history"));
  // The smoother's own bytes say its dimension; read them with one of it.
  uint64_t dim = 0;
  if (sts.size() >= 2 * sizeof(uint64_t)) {
    std::memcpy(&dim, sts.data() + sizeof(uint64_t), sizeof(dim));
  }
  if (dim > sts.size()) {
    return absl::InvalidArgumentError("learner checkpoint: bad sts_history");
  }
  GradientSmoother smoother(static_cast<int>(dim));
  RETURN_IF_ERROR(smoother.Deserialize(sts));
  *state.mutable_sts_history() = smoother.ToProto();
  ASSIGN_OR_RETURN(const std::string streams, blob("reward_streams"));
  constexpr size_t kEntry = 2 * sizeof(int) + sizeof(double);
  if (streams.size() % kEntry != 0) {
    return absl::InvalidArgumentError("learner checkpoint: bad reward streams");
  }
  for (size_t off = 0; off < streams.size(); off += kEntry) {
    int a, e;
    double r;
    std::memcpy(&a, streams.data() + off, sizeof(int));
    std::memcpy(&e, streams.data() + off + sizeof(int), sizeof(int));
    std::memcpy(&r, streams.data() + off + 2 * sizeof(int), sizeof(double));
    proto::RewardStream& stream = *state.add_reward_streams();
    stream.set_actor_id(a);
    stream.set_env_index(e);
    stream.set_discounted_return(r);
  }
  return state;
}

void Learner::SaveTo(proto::Checkpoint* c) const {
  c->set_kind("learner");
  const Eigen::VectorXf policy = policy_.FlatParams();
  const Eigen::VectorXf& value = value_.params();
  internal::PutTensor<float>("policy", {policy.data(), size_t(policy.size())},
                             c);
  internal::PutTensor<float>("value", {value.data(), size_t(value.size())}, c);
  *c->add_adam() = policy_adam_.ToProto("policy");
  *c->add_adam() = value_adam_.ToProto("value");
  (*c->mutable_normalizers())["obs"] = obs_normalizer_.ToProto();
  (*c->mutable_normalizers())["return"] = return_normalizer_.ToProto();
  proto::LearnerState& state = *c->mutable_learner();
  state.set_env(task_->spec().id);
  state.set_version(version_);
  *state.mutable_rng() = rng_.ToProto();
  *state.mutable_sts_history() = smoother_.ToProto();
  for (const auto& [key, ret] : stream_returns_) {
    proto::RewardStream& stream = *state.add_reward_streams();
    stream.set_actor_id(key.first);
    stream.set_env_index(key.second);
    stream.set_discounted_return(ret);
  }
}

absl::Status Learner::LoadFrom(const proto::Checkpoint& c) {
  if (c.kind() != "learner") {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint is of kind '", c.kind(), "', not 'learner'"));
  }
  ASSIGN_OR_RETURN(const std::span<const double> policy,
                   internal::GetTensor(c, "policy", policy_.num_params()));
  ASSIGN_OR_RETURN(const std::span<const double> value,
                   internal::GetTensor(c, "value", value_.num_params()));
  if (c.adam_size() != 2) {
    return absl::InvalidArgumentError("learner checkpoint needs 2 Adam states");
  }
  RETURN_IF_ERROR(policy_adam_.FromProto(c.adam(0)));
  RETURN_IF_ERROR(value_adam_.FromProto(c.adam(1)));
  for (const char* name : {"obs", "return"}) {
    auto it = c.normalizers().find(name);
    if (it == c.normalizers().end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("learner checkpoint has no '", name, "' normalizer"));
    }
    RETURN_IF_ERROR(
        (std::string(name) == "obs" ? obs_normalizer_ : return_normalizer_)
            .FromProto(it->second));
  }
  ASSIGN_OR_RETURN(const proto::LearnerState state, LearnerStateOf(c));
  RETURN_IF_ERROR(smoother_.FromProto(state.sts_history()));
  RETURN_IF_ERROR(rng_.FromProto(state.rng()));
  if (state.version() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "learner checkpoint: version ", state.version(), " is negative"));
  }
  stream_returns_.clear();
  for (const proto::RewardStream& stream : state.reward_streams()) {
    stream_returns_[{stream.actor_id(), stream.env_index()}] =
        stream.discounted_return();
  }
  version_ = state.version();
  policy_.SetFlatParams(
      Eigen::Map<const Eigen::VectorXd>(policy.data(), policy.size())
          .cast<float>());
  value_.params() =
      Eigen::Map<const Eigen::VectorXd>(value.data(), value.size())
          .cast<float>();
  return absl::OkStatus();
}

}  // namespace shrinkrl
