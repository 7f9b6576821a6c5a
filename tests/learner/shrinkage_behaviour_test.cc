// Learner-level behaviour of the shrinkage targets (docs/design.md §4): the STS
// history's contents and weights, the MBS fallback, and what α⁺ does for an
// exact (oracle), a biased and a random imagination model. Everything runs
// at small sizes on Hopper; numbers quoted in comments were measured with
// the seeds below.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "actor/actor_core.h"
#include "common/gae.h"
#include "common/ppo.h"
#include "gtest/gtest.h"
#include "learner/learner.h"
#include "model_server/model_server.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/oracle_imagination.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

std::shared_ptr<const LoadedTask> Hopper() {
  static const std::shared_ptr<const LoadedTask> task = [] {
    absl::StatusOr<std::shared_ptr<const LoadedTask>> t =
        LoadedTask::Load("hopper");
    SHRINKRL_CHECK(t.ok(), "cannot load hopper");
    return *t;
  }();
  return task;
}

TrainConfig Config(Algo algo) {
  TrainConfig c;
  c.set_env("hopper");
  c.set_algo(algo);
  c.set_batch_steps(600);
  c.set_inner_iters(3);
  c.set_subbatches(8);
  c.set_seed(11);
  return c;
}

std::unique_ptr<Learner> MakeLearner(const TrainConfig& config) {
  absl::StatusOr<std::unique_ptr<Learner>> learner =
      Learner::Create(config, Hopper());
  SHRINKRL_CHECK(learner.ok(), "Learner::Create failed");
  return *std::move(learner);
}

// `steps_per_env` steps of every env of `actor` under the learner's
// current policy.
std::vector<TrajectoryChunk> Collect(ActorCore& actor, const Learner& learner,
                                     int steps_per_env) {
  SHRINKRL_CHECK(actor.SetPolicy(learner.Snapshot()).ok(), "SetPolicy");
  return actor.Collect(steps_per_env);
}

IterationStats UpdateOk(Learner& learner, std::vector<TrajectoryChunk> batch,
                        const std::vector<TrajectoryChunk>* imagined) {
  absl::StatusOr<IterationStats> stats =
      learner.Update(std::move(batch), imagined);
  EXPECT_TRUE(stats.ok()) << stats.status();
  return stats.ok() ? *stats : IterationStats{};
}

Eigen::VectorXd Params(const Learner& learner) {
  const std::vector<float>& p = learner.Snapshot().params;
  Eigen::VectorXd out(p.size());
  for (size_t i = 0; i < p.size(); ++i) out(i) = p[i];
  return out;
}

// ---------------------------------------------------------------------------
// MBS fallback.

// Without imaginary data the MBS learner does a plain PPO iteration: the
// fallback flag is set and α⁺ (and every JS diagnostic) is empty, not 1.
TEST(MbsFallbackTest, NoImaginaryDataFallsBackWithAlphaUnset) {
  TrainConfig config = Config(TrainConfig::ppo_mbs);
  auto learner = MakeLearner(config);
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 1});
  const std::vector<TrajectoryChunk> empty;
  for (const std::vector<TrajectoryChunk>* imagined :
       {static_cast<const std::vector<TrajectoryChunk>*>(nullptr), &empty}) {
    const IterationStats s =
        UpdateOk(*learner, Collect(actor, *learner, 200), imagined);
    EXPECT_TRUE(s.fallback);
    EXPECT_FALSE(s.alpha.has_value());
    EXPECT_FALSE(s.ell_over_p.has_value());
    EXPECT_FALSE(s.alpha0.has_value());
    EXPECT_EQ(s.imagined_steps, 0);
    EXPECT_EQ(s.batch_steps, 400);
  }
}

// ---------------------------------------------------------------------------
// STS history.

// `--sts-history batch`: one entry per Update (the batch's mean gradient),
// added after its inner loop — so the first batch has no target (α⁺ empty)
// and every later one shrinks at every inner step.
TEST(StsHistoryTest, BatchHistoryGainsOneEntryPerUpdateAfterItsInnerLoop) {
  TrainConfig config = Config(TrainConfig::ppo_sts);
  auto learner = MakeLearner(config);
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 2});
  EXPECT_TRUE(learner->sts_history().empty());
  for (int b = 0; b < 3; ++b) {
    const IterationStats s =
        UpdateOk(*learner, Collect(actor, *learner, 300), nullptr);
    EXPECT_EQ(learner->sts_history().count(), b + 1) << "batch " << b;
    EXPECT_EQ(s.alpha.has_value(), b > 0) << "batch " << b;
    EXPECT_FALSE(s.fallback);
  }
}

// `--sts-history inner`: one entry per inner step (raw g_c), so shrinkage
// starts at the second inner step of the very first batch.
TEST(StsHistoryTest, InnerHistoryGainsOneEntryPerInnerStep) {
  TrainConfig config = Config(TrainConfig::ppo_sts);
  config.set_sts_history(TrainConfig::inner);
  config.set_inner_iters(3);
  config.set_minibatches(2);
  auto learner = MakeLearner(config);
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 2});
  for (int b = 0; b < 2; ++b) {
    const IterationStats s =
        UpdateOk(*learner, Collect(actor, *learner, 300), nullptr);
    EXPECT_EQ(learner->sts_history().count(), 6 * (b + 1)) << "batch " << b;
    EXPECT_TRUE(s.alpha.has_value()) << "batch " << b;
  }
}

// The recency weights: after b batches with M inner steps each, the batch
// history holds weights ρ^{M·age} (newest 1, oldest ρ^{M(b−1)}); the inner
// history holds ρ^{age} per inner step. Checked through the weight sum and
// the oldest weight to 1e-12 relative.
TEST(StsHistoryTest, WeightsDecayByRhoPerInnerStepNewestLargest) {
  for (TrainConfig::StsHistory history :
       {TrainConfig::batch, TrainConfig::inner}) {
    TrainConfig config = Config(TrainConfig::ppo_sts);
    config.set_sts_history(history);
    config.set_sts_rho(0.97);
    config.set_inner_iters(2);
    config.set_minibatches(2);
    const int m = InnerStepsPerBatch(config);
    auto learner = MakeLearner(config);
    ActorCore actor(Hopper(), {.num_envs = 2, .seed = 4});
    for (int b = 1; b <= 3; ++b) {
      UpdateOk(*learner, Collect(actor, *learner, 200), nullptr);
      const int entries = history == TrainConfig::batch ? b : b * m;
      const double decay = history == TrainConfig::batch
                               ? std::pow(config.sts_rho(), m)
                               : config.sts_rho();
      double sum = 0.0;
      for (int age = 0; age < entries; ++age) sum += std::pow(decay, age);
      const GradientSmoother& h = learner->sts_history();
      SCOPED_TRACE(::testing::Message() << TrainConfig::StsHistory_Name(history)
                                        << " after batch " << b);
      EXPECT_EQ(h.count(), entries);
      EXPECT_NEAR(h.weight_sum(), sum, 1e-12 * sum);
      const double oldest = std::pow(decay, entries - 1);
      EXPECT_NEAR(h.oldest_weight(), oldest, 1e-12 * oldest);
      EXPECT_EQ(h.newest_weight(), 1.0);
      if (entries > 1) {
        EXPECT_LT(h.oldest_weight(), h.newest_weight());
      }
    }
  }
}

// With one inner step per batch the history after batch 0 is exactly that
// step's raw g_c — the gradient Adam's first step followed (its first step
// is lr·g/(|g| + eps) per coordinate) — and batch 1 is shrunk towards that
// target, not towards one that includes batch 1: the logged ‖g_c − t‖ equals
// ‖g_1 − g_0‖ with g_1 recovered from the history after batch 1,
// t_1 = (ρ g_0 + g_1)/(ρ + 1).
TEST(StsHistoryTest, BatchHistoryHoldsTheRawGradientsOfPastBatchesOnly) {
  TrainConfig config = Config(TrainConfig::ppo_sts);
  config.set_inner_iters(1);
  config.set_policy_lr(1e-4);
  auto learner = MakeLearner(config);
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 5});

  const Eigen::VectorXd theta0 = Params(*learner);
  UpdateOk(*learner, Collect(actor, *learner, 300), nullptr);
  ASSERT_EQ(learner->sts_history().count(), 1);
  const Eigen::VectorXd g0 = learner->sts_history().Target();
  const Eigen::VectorXd step = Params(*learner) - theta0;
  int checked = 0;
  for (int i = 0; i < g0.size(); ++i) {
    const double expected =
        -config.policy_lr() * g0(i) / (std::abs(g0(i)) + config.adam_eps());
    // Float parameters: the change is exact up to rounding of theta.
    const double tol = 2e-7 * std::max(1.0, std::abs(theta0(i)));
    ASSERT_NEAR(step(i), expected, tol) << "parameter " << i;
    if (std::abs(g0(i)) > 1e-6) ++checked;
  }
  EXPECT_GT(checked, g0.size() / 2);

  const IterationStats s1 =
      UpdateOk(*learner, Collect(actor, *learner, 300), nullptr);
  ASSERT_TRUE(s1.distance.has_value());
  const GradientSmoother& h = learner->sts_history();
  ASSERT_EQ(h.count(), 2);
  const double rho = config.sts_rho();
  const Eigen::VectorXd g1 = h.Target() * (rho + 1.0) - rho * g0;
  EXPECT_NEAR(*s1.distance, (g1 - g0).norm(), 1e-9 * (g1 - g0).norm());
  // A target that already held batch 1 would be nearer by ρ/(ρ + 1).
  EXPECT_GT(*s1.distance, 0.0);
}

// The target during batch b's inner loop does not depend on batch b: with
// α fixed at 0 the policy follows the target alone, so two learners in the
// same state given DIFFERENT batches end in bit-identical policies with the
// batch history — and in different ones with the inner history, whose
// target takes in the current batch from its second inner step.
TEST(StsHistoryTest, BatchTargetIgnoresTheCurrentBatchInnerTargetDoesNot) {
  for (TrainConfig::StsHistory history :
       {TrainConfig::batch, TrainConfig::inner}) {
    TrainConfig config = Config(TrainConfig::ppo_sts);
    config.set_sts_history(history);
    config.set_fixed_alpha(0.0);
    config.set_inner_iters(3);
    auto a = MakeLearner(config);
    auto b = MakeLearner(config);
    ActorCore actor(Hopper(), {.num_envs = 2, .seed = 6});
    ActorCore other(Hopper(), {.num_envs = 2, .seed = 7});
    const std::vector<TrajectoryChunk> first = Collect(actor, *a, 200);
    UpdateOk(*a, first, nullptr);
    UpdateOk(*b, first, nullptr);
    ASSERT_EQ(Params(*a), Params(*b));
    UpdateOk(*a, Collect(actor, *a, 200), nullptr);
    UpdateOk(*b, Collect(other, *b, 200), nullptr);
    if (history == TrainConfig::batch) {
      EXPECT_EQ(Params(*a), Params(*b));
      // ... while each history did take in its own batch.
      EXPECT_NE(a->sts_history().Target(), b->sts_history().Target());
    } else {
      EXPECT_NE(Params(*a), Params(*b));
    }
  }
}

// ---------------------------------------------------------------------------
// MBS targets: oracle, biased oracle, untrained model.

// The oracle is the real simulator: from a real model state and the
// real (clipped) action it reproduces the real next state. Differences
// come only from MuJoCo's solver warm start, which the model state does
// not carry.
TEST(OracleTest, ReproducesRealTransitions) {
  const LoadedTask& task = *Hopper();
  const TaskSpec& spec = task.spec();
  auto learner = MakeLearner(Config(TrainConfig::ppo));
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 31});
  const std::vector<TrajectoryChunk> chunks = Collect(actor, *learner, 300);
  mjData* data = mj_makeData(task.model());
  std::vector<double> next(spec.model_state_dim());
  double worst = 0.0;
  int transitions = 0;
  for (const TrajectoryChunk& c : chunks) {
    for (int t = 0; t < c.length(); ++t) {
      ASSERT_TRUE(testing::SetSimulatorState(
                      task, task.model(),
                      std::span<const double>(c.state(t), c.state_dim), data)
                      .ok());
      for (int j = 0; j < spec.act_dim; ++j) {
        data->ctrl[j] =
            std::clamp(c.action(t)[j], spec.act_low[j], spec.act_high[j]);
      }
      for (int k = 0; k < spec.frame_skip; ++k) mj_step(task.model(), data);
      task.task().EncodeModelState(task.model(), data, next);
      for (int i = 0; i < c.state_dim; ++i) {
        worst = std::max(worst, std::abs(next[i] - c.state(t + 1)[i]) /
                                    std::max(1.0, std::abs(next[i])));
      }
      ++transitions;
    }
  }
  mj_deleteData(data);
  std::printf("oracle: %d transitions, worst relative difference %.3g\n",
              transitions, worst);
  EXPECT_EQ(transitions, 600);
  EXPECT_LT(worst, 1e-6);
}

// What one MBS inner step on a fresh learner reports. Every probe starts
// from the same initial learner (same seed), so g_c and Q̂ are the same for
// every probe of one real batch; only the target differs.
struct Probe {
  double alpha = 0.0, ell = 0.0, ell0 = 0.0, c = 0.0;
  double ell_null_over_p = 0.0;  // The real batch's cross-fitted null.
  int p = 0, imagined_steps = 0;
  double ell_over_p() const { return ell / p; }
};

TrainConfig MbsConfig() {
  TrainConfig c = Config(TrainConfig::ppo_mbs);
  c.set_batch_steps(2000);
  c.set_inner_iters(1);  // One inner step: exactly g_c at the actors' policy.
  c.set_subbatches(16);
  return c;
}

Probe RunProbe(const std::vector<TrajectoryChunk>& real,
               const std::vector<TrajectoryChunk>& imagined) {
  auto learner = MakeLearner(MbsConfig());
  const IterationStats s = UpdateOk(*learner, real, &imagined);
  EXPECT_FALSE(s.fallback);
  EXPECT_TRUE(s.alpha.has_value() && s.ell_over_p.has_value() &&
              s.alpha0.has_value() && s.js_c.has_value());
  Probe out;
  out.p = static_cast<int>(learner->Snapshot().params.size());
  out.alpha = s.alpha.value_or(-1.0);
  out.ell = s.ell_over_p.value_or(0.0) * out.p;
  out.c = s.js_c.value_or(0.0);
  // α₀ = 1 − c/ℓ₀ with ℓ₀ = p(K−1)/(K−3), the expected ℓ of an exact target.
  out.ell0 = out.c / (1.0 - s.alpha0.value_or(0.0));
  out.imagined_steps = s.imagined_steps;
  out.ell_null_over_p = s.ell_null_over_p.value_or(0.0);
  return out;
}

double JsAlpha(double c, double ell) {
  return std::clamp(1.0 - c / ell, 0.0, 1.0);
}

// One real batch R (2 000 steps) of the initial policy, and an independent
// batch S of the same policy whose states seed the imaginary rollouts (in a
// run the replay buffer holds earlier batches, never the current one).
struct MbsSetup {
  std::vector<TrajectoryChunk> real, starts;
  PolicySnapshot snapshot;
};

const MbsSetup& MbsData() {
  static const MbsSetup* setup = [] {
    auto* s = new MbsSetup;
    auto learner = MakeLearner(MbsConfig());
    s->snapshot = learner->Snapshot();
    ActorCore actor(Hopper(), {.num_envs = 5, .seed = 21});
    ActorCore other(Hopper(), {.num_envs = 5, .seed = 22});
    s->real = Collect(actor, *learner, 1000);
    s->starts = Collect(other, *learner, 1000);
    return s;
  }();
  return *setup;
}

// Imaginary rollouts of the initial policy in the real simulator (the
// model server's start-state rule and horizon T_p = 30), optionally biased.
std::vector<TrajectoryChunk> Oracle(uint64_t seed, double reward_scale = 1.0) {
  absl::StatusOr<std::vector<TrajectoryChunk>> chunks =
      testing::OracleImagine(*Hopper(), MbsData().snapshot, MbsData().starts,
                             {.num_steps = 7000,
                              .horizon = 30,
                              .seed = seed,
                              .reward_scale = reward_scale});
  EXPECT_TRUE(chunks.ok()) << chunks.status();
  if (!chunks.ok()) return {};
  for (const TrajectoryChunk& c : *chunks) {
    EXPECT_TRUE(ValidateChunk(c, c.state_dim, c.act_dim).ok());
  }
  return *std::move(chunks);
}

// An independent real batch of the initial policy (3 000 steps; another
// actor id, so no stream is shared with the real batch) used as a target:
// an unbiased one by construction, the calibration of the oracle.
std::vector<TrajectoryChunk> RealTarget(uint64_t seed) {
  auto learner = MakeLearner(MbsConfig());
  ActorCore actor(Hopper(), {.actor_id = 3, .num_envs = 5, .seed = seed});
  return Collect(actor, *learner, 600);
}

// n targets e_j of one kind against the real batch's g_c. At inner step 0
// the PPO gradient is a mean over samples and imaginary advantages use the
// real batch's normalization, so the g_mb of the union of the n target sets
// is their size-weighted mean ē, and Σ_j w_j ℓ_j − ℓ(ē) = Σ_j w_j ‖e_j −
// ē‖²_W exactly (W = diag(1/q̂_c)): that gives the whitened variance of one
// target, V ≈ (Σ_j w_j ℓ_j − ℓ(ē))·n/(n − 1), and D = ℓ(ē) − V/n estimates
// ‖g_c − E e‖²_W, the ℓ of the target's noise-free mean.
struct TargetStudy {
  double mean_alpha = 0.0;  // Mean α⁺ over the single targets.
  double mean_ell_over_p = 0.0;
  double variance_over_p = 0.0;  // V / p.
  double d_over_p = 0.0;         // D / p.
  double c = 0.0, alpha0 = 0.0, ell0_over_p = 0.0;
  int p = 0;
};

TargetStudy Study(
    const char* name, int n,
    const std::function<std::vector<TrajectoryChunk>(int)>& make) {
  std::vector<Probe> single;
  std::vector<TrajectoryChunk> pooled;
  for (int j = 0; j < n; ++j) {
    std::vector<TrajectoryChunk> target = make(j);
    single.push_back(RunProbe(MbsData().real, target));
    pooled.insert(pooled.end(), target.begin(), target.end());
  }
  for (int i = 0; i < static_cast<int>(pooled.size()); ++i) {
    pooled[i].actor_id = -1;
    pooled[i].env_index = i;
  }
  const Probe all = RunProbe(MbsData().real, pooled);
  TargetStudy st;
  st.p = all.p;
  st.c = all.c;
  st.alpha0 = JsAlpha(all.c, all.ell0);
  st.ell0_over_p = all.ell0 / all.p;
  double total = 0.0, weighted_ell = 0.0;
  for (const Probe& pr : single) {
    total += pr.imagined_steps;
    weighted_ell += pr.imagined_steps * pr.ell;
    st.mean_alpha += pr.alpha / n;
    st.mean_ell_over_p += pr.ell_over_p() / n;
  }
  const double v = (weighted_ell / total - all.ell) * n / (n - 1);
  st.variance_over_p = v / all.p;
  st.d_over_p = (all.ell - v / n) / all.p;
  std::printf(
      "%s: p %d, c %.0f, alpha0 %.4f (ell0/p %.4f, ell_null/p %.4f) | single "
      "targets (%d steps): mean alpha %.4f, mean ell/p %.4f | V/p %.4f, D/p "
      "%.4f\n",
      name, st.p, st.c, st.alpha0, st.ell0_over_p, all.ell_null_over_p,
      single[0].imagined_steps, st.mean_alpha, st.mean_ell_over_p,
      st.variance_over_p, st.d_over_p);
  return st;
}

// The studies share the real batch; computed once per process.
const TargetStudy& RealStudy() {
  static const TargetStudy st = Study(
      "independent real batches", 8, [](int j) { return RealTarget(500 + j); });
  return st;
}
const TargetStudy& OracleStudy() {
  static const TargetStudy st =
      Study("oracle", 8, [](int j) { return Oracle(100 + j); });
  return st;
}

// An exact-dynamics target acts as an unbiased one: its α⁺ is the α⁺ an
// unbiased target of its measured variance gets. docs/design.md's α₀ = 1 −
// c/(p(K−1)/(K−3)) assumes Gaussian sub-batch gradients; here (Hopper's
// initial policy, unnormalized observations, K = 16) the whitened distance
// of g_c from the mean of independent real batches is 3–4 p, not 1.15 p,
// so the exact-target ℓ is calibrated empirically by D_real, the D of
// independent real batches. Criterion: |mean α⁺(oracle) − clip(1 − c/(D_real
// + V_oracle))| < 0.1, and |D_oracle − D_real| < 2.5 p (D estimates from 8
// heavy-tailed draws move by about ±1 p). Measured: α⁺ 0.78 vs 0.86 (α₀ =
// 0.13), D_real/p 4.05, D_oracle/p 2.24, V_oracle/p 3.17; the oracle's
// start states and horizon make its mean differ a little from a real
// batch's. The biased oracle below has D − D_real ≈ 12 p.
TEST(MbsTargetTest, OracleModelGivesTheAlphaOfAnUnbiasedTarget) {
  const TargetStudy& real = RealStudy();
  const TargetStudy& oracle = OracleStudy();
  const double expected =
      JsAlpha(oracle.c, (real.d_over_p + oracle.variance_over_p) * oracle.p);
  EXPECT_NEAR(oracle.mean_alpha, expected, 0.1);
  EXPECT_NEAR(oracle.d_over_p, real.d_over_p, 2.5);
  // The calibration itself: an independent real batch is a target of the
  // same kind, at the α⁺ of its own variance.
  EXPECT_NEAR(real.mean_alpha,
              JsAlpha(real.c, (real.d_over_p + real.variance_over_p) * real.p),
              0.1);
  EXPECT_GT(oracle.alpha0, 0.1);  // Shrinkage could act at all.
}

// A biased oracle (imaginary rewards doubled) is far from g_c beyond its
// variance: D − D_real ≫ p, and α⁺ is much nearer 1 than the faithful
// oracle's (measured: D/p 16.0, α⁺ 0.956 vs 0.783).
TEST(MbsTargetTest, BiasedOracleGivesAlphaNearOne) {
  const TargetStudy& real = RealStudy();
  const TargetStudy& oracle = OracleStudy();
  const TargetStudy biased = Study("oracle, rewards x2", 8,
                                   [](int j) { return Oracle(100 + j, 2.0); });
  EXPECT_GT(biased.d_over_p - real.d_over_p, 5.0);
  EXPECT_GT(biased.mean_alpha, oracle.mean_alpha + 0.1);
  EXPECT_GT(biased.mean_alpha, 0.9);
}

// An untrained dynamics model (the real model server after one Adam step on
// 64 transitions — its first training) gives a target unrelated to g_c, so
// the shrinkage keeps almost all of g_c: α⁺ > 0.9 (measured 0.908, ℓ/p
// 10.9; with a 2 000-step real batch it was 0.889 — the bound needs a
// batch big enough that q̂_c is small next to the target's error).
TEST(MbsTargetTest, UntrainedModelGivesAlphaAboveNinetyPercent) {
  ModelServerOptions options;
  options.train_subset = 64;
  options.epochs = 1;
  options.batch_size = 64;
  options.sync_model = true;
  options.seed = 3;
  auto server = *ModelServer::Create(Hopper(), options);
  for (const TrajectoryChunk& c : MbsData().starts) {
    ASSERT_TRUE(server->AddTransitions(c).ok());
  }
  ASSERT_TRUE(server->OnPolicyIteration(0).ok());
  const ModelServerStatus status = server->Status();
  ASSERT_TRUE(status.has_model);
  absl::StatusOr<std::vector<TrajectoryChunk>> im =
      server->Imagine(ImagineRequest{.policy = MbsData().snapshot,
                                     .num_steps = 3000,
                                     .horizon = 30,
                                     .seed = 9});
  ASSERT_TRUE(im.ok()) << im.status();
  const Probe pr = RunProbe(MbsData().real, *im);
  std::printf(
      "untrained model: val loss %.3f (zero-delta %.3f), imagined %d, "
      "alpha %.4f, ell/p %.3f\n",
      status.val_loss, status.zero_delta_val_loss, pr.imagined_steps, pr.alpha,
      pr.ell_over_p());
  EXPECT_GT(pr.alpha, 0.9);
}

// ---------------------------------------------------------------------------
// The cross-fitted null ℓ̂_null and --js-c calibrated.

// Every inner step that measures the JS statistics reports ℓ̂_null/p of its
// g_c (common/shrinkage.h CrossFittedNullEll; K = 8: halves of 4), and with
// `calibrated` its c is js_c_scale·(ℓ̂_null/p)·(p − 2) of that same step.
// The null is a property of g_c, not of the constant: a whitened learner on
// the same batch measures the same null at the first shrinking step (inner
// history: step 0 has no target, so steps 0 of both runs are identical).
TEST(CalibratedConstantTest, ConstantIsTheMeasuredNullTimesPMinusTwo) {
  TrainConfig config = Config(TrainConfig::ppo_sts);
  config.set_sts_history(TrainConfig::inner);
  config.set_js_c_scale(1.5);
  TrainConfig calibrated = config;
  calibrated.set_js_c(TrainConfig::calibrated);
  auto whitened_learner = MakeLearner(config);
  auto learner = MakeLearner(calibrated);
  const int p = static_cast<int>(learner->Snapshot().params.size());
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 4});
  const std::vector<TrajectoryChunk> batch = Collect(actor, *learner, 300);
  const IterationStats s = UpdateOk(*learner, batch, nullptr);
  const IterationStats w = UpdateOk(*whitened_learner, batch, nullptr);
  ASSERT_EQ(s.inner.size(), 3u);
  EXPECT_FALSE(s.inner[0].shrink.has_value());
  double sum = 0.0;
  for (size_t k = 1; k < s.inner.size(); ++k) {
    ASSERT_TRUE(s.inner[k].shrink.has_value());
    const ShrinkStep& st = *s.inner[k].shrink;
    ASSERT_TRUE(st.ell_null_over_p.has_value()) << "step " << k;
    EXPECT_GT(*st.ell_null_over_p, 0.0);
    EXPECT_NEAR(st.js_c, 1.5 * *st.ell_null_over_p * (p - 2), 1e-9 * p);
    sum += *st.ell_null_over_p;
  }
  ASSERT_TRUE(s.ell_null_over_p.has_value());
  EXPECT_NEAR(*s.ell_null_over_p, sum / 2, 1e-12);
  ASSERT_TRUE(w.inner[1].shrink && w.inner[1].shrink->ell_null_over_p);
  EXPECT_EQ(*w.inner[1].shrink->ell_null_over_p,
            *s.inner[1].shrink->ell_null_over_p);
  EXPECT_NEAR(w.inner[1].shrink->js_c, 1.5 * (p - 2), 1e-9 * p);
  std::printf("hopper initial policy, K = 8: ell/p %.3f, ell_null/p %.3f\n",
              s.inner[1].shrink->ell_over_p,
              *s.inner[1].shrink->ell_null_over_p);
}

// ℓ̂_null needs two halves of at least 2 sub-batches: K odd (7) or 2 leave
// it unset while the other JS statistics are measured; --fixed-alpha
// measures none of them.
TEST(CalibratedConstantTest, NullIsUnsetForOddOrTinyKAndFixedAlpha) {
  ActorCore actor(Hopper(), {.num_envs = 2, .seed = 4});
  for (const auto& [subbatches, fixed] :
       {std::pair{7, false}, std::pair{2, false}, std::pair{8, true}}) {
    TrainConfig config = Config(TrainConfig::ppo_sts);
    config.set_sts_history(TrainConfig::inner);
    config.set_subbatches(subbatches);
    if (fixed) config.set_fixed_alpha(0.5);
    auto learner = MakeLearner(config);
    const IterationStats s =
        UpdateOk(*learner, Collect(actor, *learner, 300), nullptr);
    EXPECT_FALSE(s.ell_null_over_p.has_value()) << subbatches;
    EXPECT_EQ(s.ell_over_p.has_value(), !fixed) << subbatches;
    for (const InnerStepStats& st : s.inner) {
      if (st.shrink) {
        EXPECT_FALSE(st.shrink->ell_null_over_p.has_value());
      }
    }
  }
}

// The learner refuses a batch whose minibatches have fewer rows than K
// under `calibrated` (ValidateConfig keeps a run's batches from that), so
// no step is left without a null to calibrate with.
TEST(CalibratedConstantTest, MinibatchesSmallerThanKAreRefused) {
  TrainConfig config = Config(TrainConfig::ppo_sts);
  config.set_js_c(TrainConfig::calibrated);
  config.set_subbatches(16);
  config.set_minibatches(4);
  config.set_batch_steps(64);
  auto learner = MakeLearner(config);
  ActorCore actor(Hopper(), {.num_envs = 1, .seed = 4});
  const absl::StatusOr<IterationStats> s =
      learner->Update(Collect(actor, *learner, 40), nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--subbatches"), std::string::npos)
      << s.status();
}

// ---------------------------------------------------------------------------
// The gradient the learner feeds to Adam.

// The initial learner's PPO batch and policy rebuilt from public pieces
// only (seeded init, GAE, reward scaling by the discounted-return std,
// advantage normalization; docs/design.md §4), independently of
// Learner::Prepare.
struct Replica {
  GaussianPolicy<float> policy{11, 3};
  PpoBatch<float> batch;
};

Replica ReplicateInitialBatch(const TrainConfig& config,
                              std::vector<TrajectoryChunk> chunks) {
  const TaskSpec& spec = Hopper()->spec();
  const int obs_dim = spec.obs_dim, act_dim = spec.act_dim;
  std::stable_sort(chunks.begin(), chunks.end(),
                   [](const TrajectoryChunk& a, const TrajectoryChunk& b) {
                     return std::pair(a.actor_id, a.env_index) <
                            std::pair(b.actor_id, b.env_index);
                   });
  Replica r;
  r.policy = GaussianPolicy<float>(obs_dim, act_dim);
  Rng init = Rng(config.seed()).Fork(0x1417);
  r.policy.Init(init);
  Mlp<float> value({obs_dim, 64, 64, 1}, Activation::kTanh);
  value.OrthogonalInit(init, std::sqrt(2.0), 1.0);

  // Reward scale: the std of the discounted return per stream, over this
  // batch (the first one the scaler sees).
  std::vector<double> discounted;
  std::map<std::pair<int, int>, double> streams;
  for (const TrajectoryChunk& c : chunks) {
    double& ret = streams[{c.actor_id, c.env_index}];
    for (double rew : c.rewards)
      discounted.push_back(ret = ret * config.gamma() + rew);
    if (c.ends_episode()) ret = 0.0;
  }
  RunningNormalizer returns(1);
  returns.Update(discounted);
  const double scale = 1.0 / std::sqrt(returns.variance()(0) + 1e-8);

  int n = 0;
  for (const TrajectoryChunk& c : chunks) n += c.length();
  r.batch.obs.resize(n, obs_dim);
  r.batch.actions.resize(n, act_dim);
  r.batch.old_log_prob.resize(n);
  std::vector<double> adv(n), ret(n);
  int row = 0;
  Mlp<float>::Workspace ws;
  for (const TrajectoryChunk& c : chunks) {
    const int t_len = c.length();
    // The initial observation normalizer is the identity.
    RowMatrix<float> obs(t_len + 1, obs_dim);
    for (int t = 0; t <= t_len; ++t) {
      for (int j = 0; j < obs_dim; ++j) obs(t, j) = c.state(t)[j];
    }
    value.Forward(obs, &ws);
    std::vector<GaeStep> steps(t_len);
    for (int t = 0; t < t_len; ++t) {
      steps[t] = {.reward = c.rewards[t] * scale,
                  .value = ws.output()(t, 0),
                  .next_value = ws.output()(t + 1, 0)};
      r.batch.obs.row(row + t) = obs.row(t);
      for (int j = 0; j < act_dim; ++j) {
        r.batch.actions(row + t, j) = c.action(t)[j];
      }
      r.batch.old_log_prob(row + t) = c.log_probs[t];
    }
    steps.back().terminated = c.terminated;
    ComputeGae(steps, config.gamma(), config.gae_lambda(),
               std::span<double>(adv).subspan(row, t_len),
               std::span<double>(ret).subspan(row, t_len));
    row += t_len;
  }
  NormalizeAdvantages(adv);
  r.batch.advantages = Eigen::Map<Eigen::VectorXd>(adv.data(), n).cast<float>();
  return r;
}

// PPO with one inner step: the parameter change is Adam's first step,
// −lr·g/(|g| + eps) per coordinate, for g the clipped-surrogate gradient
// of the batch as rebuilt independently above — so the learner feeds Adam
// the right gradient, with the right sign, of the right data.
TEST(LearnerGradientTest, FirstPpoStepFollowsTheIndependentBatchGradient) {
  TrainConfig config = Config(TrainConfig::ppo);
  config.set_inner_iters(1);
  config.set_policy_lr(1e-4);
  auto learner = MakeLearner(config);
  ActorCore actor(
      Hopper(), {.actor_id = 1, .num_envs = 3, .seed = 8, .chunk_length = 64});
  const std::vector<TrajectoryChunk> batch = Collect(actor, *learner, 300);
  const Eigen::VectorXd theta0 = Params(*learner);
  const Replica replica = ReplicateInitialBatch(config, batch);
  ASSERT_EQ(replica.policy.FlatParams().cast<double>(), theta0);
  const PolicyGradientStats g = PpoPolicyGradient(
      replica.policy, replica.batch, {.clip_epsilon = config.clip_epsilon()},
      config.subbatches());
  EXPECT_LT(g.max_ratio_deviation, 1e-5);

  UpdateOk(*learner, batch, nullptr);
  const Eigen::VectorXd step = Params(*learner) - theta0;
  int moved = 0;
  for (int i = 0; i < theta0.size(); ++i) {
    const double gi = g.gradient(i);
    const double expected =
        -config.policy_lr() * gi / (std::abs(gi) + config.adam_eps());
    const double tol =
        2e-7 * std::max(1.0, std::abs(theta0(i))) + 1e-3 * config.policy_lr();
    ASSERT_NEAR(step(i), expected, tol) << "parameter " << i << ", g " << gi;
    if (std::abs(expected) > 0.5 * config.policy_lr()) ++moved;
  }
  EXPECT_GT(moved, theta0.size() / 2);
}

}  // namespace
}  // namespace shrinkrl
