#include "model_server/model_server_metrics.h"

#include <optional>

namespace shrinkrl {

void AddModelServerMetrics(metrics::Registry* registry,
                           const ModelServer* server) {
  using S = ModelServerStatus;
  using Value = std::optional<double>;
  constexpr metrics::Type kCounter = metrics::Type::kCounter;
  constexpr metrics::Type kGauge = metrics::Type::kGauge;
  metrics::AddFields<S>(
      registry, [server] { return std::optional<S>(server->Status()); },
      {{kGauge, "shrinkrl_model_server_replay_size",
        "Transitions in the replay buffer.",
        [](const S& s) -> Value { return s.buffer_size; }},
       {kCounter, "shrinkrl_model_server_transitions_added_total",
        "Real transitions received since the server's state began.",
        [](const S& s) -> Value { return s.transitions_added; }},
       {kGauge, "shrinkrl_model_server_has_model",
        "1 once a trained model can serve Imagine, else 0.",
        [](const S& s) -> Value { return s.has_model ? 1 : 0; }},
       {kCounter, "shrinkrl_model_server_trainings_total",
        "Finished model trainings (the served model's version).",
        [](const S& s) -> Value { return s.model_version; }},
       {kCounter, "shrinkrl_model_server_trainings_skipped_total",
        "Scheduled trainings skipped for too little data.",
        [](const S& s) -> Value { return s.trainings_skipped; }},
       {kGauge, "shrinkrl_model_server_training_in_flight",
        "1 while a background training runs, else 0.",
        [](const S& s) -> Value { return s.training_in_flight ? 1 : 0; }},
       {kGauge, "shrinkrl_model_server_last_iteration",
        "The newest learner iteration reported (-1: none).",
        [](const S& s) -> Value { return s.last_iteration; }},
       // Losses exist only once a model has been trained.
       {kGauge, "shrinkrl_model_server_model_val_loss",
        "Validation loss (normalized units) of the served model.",
        [](const S& s) -> Value {
          return s.has_model ? Value(s.val_loss) : std::nullopt;
        }},
       {kGauge, "shrinkrl_model_server_model_train_loss",
        "Training loss (normalized units) of the served model.",
        [](const S& s) -> Value {
          return s.has_model ? Value(s.train_loss) : std::nullopt;
        }},
       {kGauge, "shrinkrl_model_server_zero_delta_val_loss",
        "Validation loss of predicting no change, for scale.",
        [](const S& s) -> Value {
          return s.has_model ? Value(s.zero_delta_val_loss) : std::nullopt;
        }}});
}

}  // namespace shrinkrl
