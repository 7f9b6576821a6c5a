// Prometheus metrics: a registry of families whose samples are read by
// callbacks at scrape time (from the status the processes already keep), and
// Render, which writes them in the text exposition format 0.0.4.
//
// Thread-safety: Add* before the registry is shared; Render may then run on
// any thread at once with the callbacks' owners, so each callback must read
// its source under that source's own lock. Histogram is thread-safe.
#ifndef SHRINKRL_COMMON_METRICS_H_
#define SHRINKRL_COMMON_METRICS_H_

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace shrinkrl::metrics {

// Label name/value pairs of one sample, in the order written.
using Labels = std::vector<std::pair<std::string, std::string>>;

enum class Type { kCounter, kGauge, kHistogram };

// Cumulative bucket counts of a Histogram at one moment.
struct HistogramValue {
  std::vector<double> bounds;     // Upper bounds, increasing; +Inf implied.
  std::vector<uint64_t> buckets;  // Observations <= bounds[i].
  uint64_t count = 0;             // All observations (the +Inf bucket).
  double sum = 0.0;
};

// A histogram of observations (e.g. call latencies in seconds).
class Histogram {
 public:
  // `bounds` increasing; default: 1 ms to 60 s, roughly ×2.5 apart.
  explicit Histogram(std::vector<double> bounds = DefaultLatencyBounds());
  void Observe(double value) ABSL_LOCKS_EXCLUDED(mu_);
  HistogramValue Read() const ABSL_LOCKS_EXCLUDED(mu_);
  static std::vector<double> DefaultLatencyBounds();

 private:
  mutable absl::Mutex mu_;
  HistogramValue value_ ABSL_GUARDED_BY(mu_);
};

// What a family callback fills at scrape time.
class SampleSink {
 public:
  // One sample of a counter or gauge family; NaN and ±Inf are allowed.
  void Add(const Labels& labels, double value);
  void Add(double value) { Add({}, value); }
  // One labelled child of a histogram family.
  void AddHistogram(const Labels& labels, const HistogramValue& value);

 private:
  friend class Registry;
  SampleSink(const std::string& name, std::string* out)
      : name_(name), out_(out) {}
  void Line(const std::string& name, const Labels& labels, double value);
  const std::string& name_;
  std::string* out_;
};

class Registry {
 public:
  using Fill = std::function<void(SampleSink&)>;
  // Adds a family. `name` is a valid metric name; counters' end in _total.
  // A family whose callback adds no sample is written without samples.
  void Add(std::string name, Type type, std::string help, Fill fill);
  // A family of one unlabelled sample, or none while `value` is nullopt
  // (e.g. no iteration finished yet).
  using Value = std::function<std::optional<double>()>;
  void AddSingle(std::string name, Type type, std::string help, Value value);
  void AddGauge(std::string name, std::string help, Value value) {
    AddSingle(std::move(name), Type::kGauge, std::move(help), std::move(value));
  }
  void AddCounter(std::string name, std::string help, Value value) {
    AddSingle(std::move(name), Type::kCounter, std::move(help),
              std::move(value));
  }
  // The exposition text of every family, in the order added.
  std::string Render() const;

 private:
  struct Family {
    std::string name;
    Type type;
    std::string help;
    Fill fill;
  };
  std::vector<Family> families_;
};

// One single-sample family of a status struct: AddFields below.
template <typename State>
struct Field {
  Type type;  // kCounter or kGauge.
  const char* name;
  const char* help;
  std::optional<double> (*get)(const State&);  // nullopt: no sample.
};

// One family per field, each sampling field.get(*read()) at every scrape;
// no sample while read() is nullopt (e.g. before the first iteration).
template <typename State, typename Read>
void AddFields(Registry* registry, Read read,
               std::initializer_list<Field<State>> fields) {
  for (const Field<State>& f : fields) {
    registry->AddSingle(f.name, f.type, f.help,
                        [read, get = f.get]() -> std::optional<double> {
                          const std::optional<State> state = read();
                          return state ? get(*state) : std::nullopt;
                        });
  }
}

// A sample value as the text format writes it: shortest round-trip decimal,
// NaN, +Inf or -Inf.
std::string FormatValue(double value);

}  // namespace shrinkrl::metrics

#endif  // SHRINKRL_COMMON_METRICS_H_
