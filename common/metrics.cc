#include "common/metrics.h"

#include <charconv>
#include <cmath>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl::metrics {
namespace {

bool ValidName(const std::string& name) {
  if (name.empty() || absl::ascii_isdigit(name[0])) return false;
  for (char c : name) {
    if (!absl::ascii_isalnum(c) && c != '_' && c != ':') return false;
  }
  return true;
}

// HELP text escapes backslash and newline; label values also the quote.
std::string Escape(const std::string& text, bool quote) {
  std::string out;
  for (char c : text) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '"' && quote) {
      out += "\\\"";
    } else {
      out += c;
    }
  }
  return out;
}

const char* TypeName(Type type) {
  switch (type) {
    case Type::kCounter:
      return "counter";
    case Type::kGauge:
      return "gauge";
    case Type::kHistogram:
      return "histogram";
  }
  return "untyped";
}

}  // namespace

std::string FormatValue(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  char buffer[64];
  const std::to_chars_result r =
      std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, r.ptr);
}

Histogram::Histogram(std::vector<double> bounds) {
  for (size_t i = 1; i < bounds.size(); ++i) {
    SHRINKRL_CHECK(bounds[i - 1] < bounds[i], "histogram bounds increase");
  }
  value_.buckets.assign(bounds.size(), 0);
  value_.bounds = std::move(bounds);
}

std::vector<double> Histogram::DefaultLatencyBounds() {
  return {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
          0.5,   1,      2.5,   5,    10,    30,   60};
}

void Histogram::Observe(double value) {
  absl::MutexLock lock(&mu_);
  for (size_t i = 0; i < value_.bounds.size(); ++i) {
    if (value <= value_.bounds[i]) ++value_.buckets[i];
  }
  ++value_.count;
  value_.sum += value;
}

HistogramValue Histogram::Read() const {
  absl::MutexLock lock(&mu_);
  return value_;
}

void SampleSink::Line(const std::string& name, const Labels& labels,
                      double value) {
  absl::StrAppend(out_, name);
  if (!labels.empty()) {
    *out_ += '{';
    for (size_t i = 0; i < labels.size(); ++i) {
      SHRINKRL_CHECK(ValidName(labels[i].first), labels[i].first.c_str());
      absl::StrAppend(out_, i > 0 ? "," : "", labels[i].first, "=\"",
                      Escape(labels[i].second, true), "\"");
    }
    *out_ += '}';
  }
  absl::StrAppend(out_, " ", FormatValue(value), "\n");
}

void SampleSink::Add(const Labels& labels, double value) {
  Line(name_, labels, value);
}

void SampleSink::AddHistogram(const Labels& labels,
                              const HistogramValue& value) {
  Labels with_le = labels;
  with_le.emplace_back("le", "");
  for (size_t i = 0; i < value.bounds.size(); ++i) {
    with_le.back().second = FormatValue(value.bounds[i]);
    Line(name_ + "_bucket", with_le, static_cast<double>(value.buckets[i]));
  }
  with_le.back().second = "+Inf";
  Line(name_ + "_bucket", with_le, static_cast<double>(value.count));
  Line(name_ + "_sum", labels, value.sum);
  Line(name_ + "_count", labels, static_cast<double>(value.count));
}

void Registry::Add(std::string name, Type type, std::string help, Fill fill) {
  SHRINKRL_CHECK(ValidName(name), name.c_str());
  SHRINKRL_CHECK(type != Type::kCounter || absl::EndsWith(name, "_total"),
                 name.c_str());
  families_.push_back(
      {std::move(name), type, std::move(help), std::move(fill)});
}

void Registry::AddSingle(std::string name, Type type, std::string help,
                         Value value) {
  Add(std::move(name), type, std::move(help),
      [value = std::move(value)](SampleSink& sink) {
        if (const std::optional<double> v = value()) sink.Add(*v);
      });
}

std::string Registry::Render() const {
  std::string out;
  for (const Family& f : families_) {
    absl::StrAppend(&out, "# HELP ", f.name, " ", Escape(f.help, false), "\n",
                    "# TYPE ", f.name, " ", TypeName(f.type), "\n");
    SampleSink sink(f.name, &out);
    f.fill(sink);
  }
  return out;
}

}  // namespace shrinkrl::metrics
