// The training configuration (the TrainConfig message of
// proto/train_config.proto, where every setting's default is): the two
// presets, validation with one-line errors naming the flag, the run
// directory's config.json (protobuf's JSON mapping) and the --resume
// comparison. Thread-compatible: plain functions of values.
#ifndef SHRINKRL_LEARNER_CONFIG_H_
#define SHRINKRL_LEARNER_CONFIG_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/shrinkage.h"
#include "proto/train_config.pb.h"

namespace shrinkrl {

// proto/train_config.proto: every setting with its default, a message so
// that config.json is read, written and compared by protobuf itself.
using TrainConfig = proto::TrainConfig;
using Algo = proto::TrainConfig::Algo;

// As the flag spells it: "ppo", "ppo-sts", "ppo-mbs".
const char* AlgoName(Algo algo);
// The shrinkage code's name for config.js_c().
JsConstant JsConstantOf(const TrainConfig& config);
// Gradient steps per batch: inner iterations times minibatches.
int InnerStepsPerBatch(const TrainConfig& config);

// Applies `preset` ("paper" or "cleanrl") to the fields it governs. Call
// before user overrides.
absl::Status ApplyPreset(const std::string& preset, TrainConfig* config);

// Checks every field; the error names the flag (e.g. "--batch-steps must be
// at least 2, got 1").
absl::Status ValidateConfig(const TrainConfig& config);

// config.json: the resolved configuration in protobuf's JSON mapping,
// every field written (defaults too) in field order, without the fields
// that say how a process runs (out, resume, keep_checkpoint_every).
std::string ConfigToJson(const TrainConfig& config);

// A run's config.json, as ConfigToJson or commit ccfa45b and earlier wrote
// it (a key it lacks reads as the default): INVALID_ARGUMENT naming
// `source` and what protobuf's parser found wrong (an unknown key, a
// malformed value).
absl::StatusOr<TrainConfig> ConfigFromJson(const std::string& json,
                                           const std::string& source);

// --resume: the run's stored config.json (`stored`) must be the same
// experiment as `config`, every resolved setting but the step budget equal;
// FAILED_PRECONDITION naming the settings that differ.
absl::Status CheckSameConfig(const std::string& stored,
                             const TrainConfig& config);

// `s` as a JSON string literal (quotes and backslashes escaped).
std::string JsonQuote(const std::string& s);

// The run's name if none was given.
std::string DefaultRunName(const TrainConfig& config);

// The model server's seed for a run's seed (the same in one process and
// behind gRPC, so both runs imagine the same rollouts).
uint64_t ModelServerSeed(uint64_t run_seed);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_CONFIG_H_
