#include "learner/run_log.h"

#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "common/file_util.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

// A CSV column: its header name and how a row of type R makes its value.
template <typename R>
struct Column {
  const char* name;
  std::string (*value)(const R&);
};

std::string Opt(const std::optional<double>& v) {
  return v ? CsvNumber(*v) : std::string();
}
std::string Flag(bool v) { return v ? "1" : "0"; }

using Row = IterationRow;
const std::vector<Column<Row>> kMetrics = {
    {"iteration", [](const Row& r) { return absl::StrCat(r.iteration); }},
    {"env_steps", [](const Row& r) { return absl::StrCat(r.env_steps); }},
    {"wall_s", [](const Row& r) { return CsvNumber(r.wall_s); }},
    {"train_return",
     [](const Row& r) {
       return r.stats->train_episodes > 0 ? CsvNumber(r.stats->train_return)
                                          : std::string();
     }},
    {"train_episodes",
     [](const Row& r) { return absl::StrCat(r.stats->train_episodes); }},
    {"alpha", [](const Row& r) { return Opt(r.stats->alpha); }},
    {"ell_over_p", [](const Row& r) { return Opt(r.stats->ell_over_p); }},
    {"ell_null_over_p",
     [](const Row& r) { return Opt(r.stats->ell_null_over_p); }},
    {"js_c", [](const Row& r) { return Opt(r.stats->js_c); }},
    {"p_tilde", [](const Row& r) { return Opt(r.stats->p_tilde); }},
    {"alpha0", [](const Row& r) { return Opt(r.stats->alpha0); }},
    {"alpha_low_frac",
     [](const Row& r) { return Opt(r.stats->clamped_low_frac); }},
    {"alpha_high_frac",
     [](const Row& r) { return Opt(r.stats->clamped_high_frac); }},
    {"rel_change", [](const Row& r) { return Opt(r.stats->relative_change); }},
    {"target_dist", [](const Row& r) { return Opt(r.stats->distance); }},
    {"imag_steps",
     [](const Row& r) { return absl::StrCat(r.stats->imagined_steps); }},
    {"fallback", [](const Row& r) { return Flag(r.stats->fallback); }},
    {"model_val_loss", [](const Row& r) { return Opt(r.model_val_loss); }},
    {"approx_kl", [](const Row& r) { return CsvNumber(r.stats->approx_kl); }},
    {"clip_frac", [](const Row& r) { return CsvNumber(r.stats->clip_frac); }},
    {"ratio_dev_first",
     [](const Row& r) { return CsvNumber(r.stats->ratio_dev_first); }},
    {"policy_loss",
     [](const Row& r) { return CsvNumber(r.stats->policy_loss); }},
    {"value_loss", [](const Row& r) { return CsvNumber(r.stats->value_loss); }},
    {"entropy", [](const Row& r) { return CsvNumber(r.stats->entropy); }},
    {"steps_per_s",
     [](const Row& r) {
       return CsvNumber(r.env_steps / std::max(r.wall_s, 1e-9));
     }},
    {"collect_s", [](const Row& r) { return CsvNumber(r.collect_s); }},
    {"update_s", [](const Row& r) { return CsvNumber(r.update_s); }},
    {"imagine_s", [](const Row& r) { return CsvNumber(r.imagine_s); }},
    {"model_wait_s", [](const Row& r) { return CsvNumber(r.model_wait_s); }},
    {"stale_steps",
     [](const Row& r) { return absl::StrCat(r.batch->stale_steps); }},
    {"policy_lag_mean",
     [](const Row& r) { return CsvNumber(r.batch->mean_lag); }},
    {"policy_lag_max",
     [](const Row& r) { return absl::StrCat(r.batch->max_lag); }},
    {"update_skipped", [](const Row& r) { return Flag(r.stats->skipped); }},
    {"eval_s", [](const Row& r) { return CsvNumber(r.eval_s); }},
    {"prev_checkpoint_s",
     [](const Row& r) { return Opt(r.prev_checkpoint_s); }},
};

// One inner step of an iteration.
struct InnerRow {
  int64_t iteration;
  size_t step;
  const InnerStepStats& stats;
};
// A shrinkage statistic of the inner step: empty without a target, and for
// `measured_only` ones also when the step did not measure the JS statistics.
template <double ShrinkStep::*field, bool measured_only = false>
std::string Shrink(const InnerRow& r) {
  const std::optional<ShrinkStep>& s = r.stats.shrink;
  return s && (s->measured || !measured_only) ? CsvNumber((*s).*field)
                                              : std::string();
}
const std::vector<Column<InnerRow>> kInner = {
    {"iteration", [](const InnerRow& r) { return absl::StrCat(r.iteration); }},
    {"inner_step", [](const InnerRow& r) { return absl::StrCat(r.step); }},
    {"alpha", Shrink<&ShrinkStep::alpha>},
    {"ell_over_p", Shrink<&ShrinkStep::ell_over_p, true>},
    {"ell_null_over_p",
     [](const InnerRow& r) {
       return r.stats.shrink ? Opt(r.stats.shrink->ell_null_over_p)
                             : std::string();
     }},
    {"alpha0", Shrink<&ShrinkStep::alpha0, true>},
    {"rel_change", Shrink<&ShrinkStep::relative_change>},
    {"target_dist", Shrink<&ShrinkStep::distance>},
    {"approx_kl",
     [](const InnerRow& r) { return CsvNumber(r.stats.approx_kl); }},
    {"clip_frac",
     [](const InnerRow& r) { return CsvNumber(r.stats.clip_frac); }},
    {"policy_loss",
     [](const InnerRow& r) { return CsvNumber(r.stats.policy_loss); }},
    {"value_loss",
     [](const InnerRow& r) { return CsvNumber(r.stats.value_loss); }},
};

const std::vector<Column<EvalRow>> kEval = {
    {"iteration", [](const EvalRow& r) { return absl::StrCat(r.iteration); }},
    {"env_steps", [](const EvalRow& r) { return absl::StrCat(r.env_steps); }},
    {"wall_s", [](const EvalRow& r) { return CsvNumber(r.wall_s); }},
    {"eval_return_mean",
     [](const EvalRow& r) { return CsvNumber(r.eval.return_mean); }},
    {"eval_return_std",
     [](const EvalRow& r) { return CsvNumber(r.eval.return_std); }},
    {"episodes",
     [](const EvalRow& r) { return absl::StrCat(r.eval.episodes); }},
};

template <typename R>
std::vector<std::string> Names(const std::vector<Column<R>>& columns) {
  std::vector<std::string> names;
  for (const Column<R>& c : columns) names.push_back(c.name);
  return names;
}

template <typename R>
absl::Status Append(CsvWriter& file, const std::vector<Column<R>>& columns,
                    const R& row) {
  std::vector<std::string> values;
  values.reserve(columns.size());
  for (const Column<R>& c : columns) values.push_back(c.value(row));
  return file.Append(values);
}

// Drops the rows of iterations after `last` (the first column).
absl::Status TruncateCsv(const std::string& path, int64_t last) {
  ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  std::string kept;
  bool header = true;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    int64_t iteration = 0;
    const absl::string_view first = line.substr(0, line.find(','));
    if (header || (absl::SimpleAtoi(first, &iteration) && iteration <= last)) {
      absl::StrAppend(&kept, line, "\n");
    }
    header = false;
  }
  return WriteFileAtomically(path, kept);
}

}  // namespace

absl::StatusOr<std::unique_ptr<RunLog>> RunLog::Open(
    const std::string& dir, std::optional<ResumePoint> resumed) {
  const std::string metrics = dir + "/metrics.csv", inner = dir + "/inner.csv",
                    evals = dir + "/eval.csv";
  if (resumed) {
    RETURN_IF_ERROR(TruncateCsv(metrics, resumed->iteration));
    RETURN_IF_ERROR(TruncateCsv(inner, resumed->iteration));
    RETURN_IF_ERROR(TruncateCsv(
        evals,
        std::min(
            resumed->iteration,
            resumed->first_pending_eval.value_or(resumed->iteration + 1) - 1)));
  }
  ASSIGN_OR_RETURN(auto m, CsvWriter::Open(metrics, Names(kMetrics)));
  ASSIGN_OR_RETURN(auto i, CsvWriter::Open(inner, Names(kInner)));
  ASSIGN_OR_RETURN(auto e, CsvWriter::Open(evals, Names(kEval)));
  return std::unique_ptr<RunLog>(
      new RunLog(std::move(m), std::move(i), std::move(e)));
}

absl::Status RunLog::AppendIteration(const IterationRow& row) {
  RETURN_IF_ERROR(Append(*metrics_, kMetrics, row));
  for (size_t k = 0; k < row.stats->inner.size(); ++k) {
    RETURN_IF_ERROR(Append(*inner_, kInner,
                           InnerRow{row.iteration, k, row.stats->inner[k]}));
  }
  return absl::OkStatus();
}

absl::Status RunLog::AppendEval(const EvalRow& row) {
  return Append(*evals_, kEval, row);
}

}  // namespace shrinkrl
