// ActorFlags / ModelServerFlags: what the launcher writes with ToArgs is
// what the process parses back with Register, field by field.
#include "deploy/cli/process_flags.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace shrinkrl::cli {
namespace {

// Parses `args` (without a program name) into a fresh `Flags`.
template <typename Flags>
Flags Parse(const std::vector<std::string>& args) {
  CLI::App app;
  Flags parsed;
  parsed.Register(&app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);  // CLI11 takes the arguments back to front.
  return parsed;
}

TEST(ProcessFlagsTest, ActorFlagsRoundTripThroughTheirArguments) {
  const ActorFlags sent{.env = "walker2d",
                        .learner = "10.0.0.7:6000",
                        .actor_id = 3,
                        .envs_per_actor = 4,
                        .seed = 18446744073709551615u,
                        .reset_noise = 0.1,
                        .chunk_length = 64,
                        .give_up_after_s = 2.5,
                        .security = {.tls_cert = "c.pem",
                                     .tls_key = "k.pem",
                                     .tls_ca = "ca.pem",
                                     .tls_client_ca = "",
                                     .tls_server_name = "learner",
                                     .auth_token_file = "token",
                                     .refuse_insecure = false},
                        .metrics_listen = "127.0.0.1:9100"};
  const ActorFlags got = Parse<ActorFlags>(sent.ToArgs());
  EXPECT_EQ(got.env, sent.env);
  EXPECT_EQ(got.learner, sent.learner);
  EXPECT_EQ(got.actor_id, sent.actor_id);
  EXPECT_EQ(got.envs_per_actor, sent.envs_per_actor);
  EXPECT_EQ(got.seed, sent.seed);
  EXPECT_EQ(got.reset_noise, sent.reset_noise);  // Exactly.
  EXPECT_EQ(got.chunk_length, sent.chunk_length);
  EXPECT_EQ(got.give_up_after_s, sent.give_up_after_s);
  EXPECT_EQ(got.security.tls_cert, "c.pem");
  EXPECT_EQ(got.security.tls_key, "k.pem");
  EXPECT_EQ(got.security.tls_ca, "ca.pem");
  EXPECT_EQ(got.security.tls_server_name, "learner");
  EXPECT_EQ(got.security.auth_token_file, "token");
  EXPECT_EQ(got.metrics_listen, sent.metrics_listen);
}

TEST(ProcessFlagsTest, ModelServerFlagsRoundTripThroughTheirArguments) {
  const ModelServerFlags sent{.env = "hopper",
                              .listen = "0.0.0.0:0",
                              .port_file = "run/logs/model-server.port",
                              .state_dir = "run/checkpoints",
                              .seed = 7,
                              .sync_model = true,
                              .dynamics_ensemble = 5,
                              .dynamics_elites = 3,
                              .dynamics_head = "gaussian",
                              .keep_checkpoint_every = 5,
                              .security = {.tls_cert = "c.pem",
                                           .tls_key = "k.pem",
                                           .tls_ca = "",
                                           .tls_client_ca = "clients.pem",
                                           .tls_server_name = "",
                                           .auth_token_file = "token",
                                           .refuse_insecure = true},
                              .metrics_listen = ""};
  const ModelServerFlags got = Parse<ModelServerFlags>(sent.ToArgs());
  EXPECT_EQ(got.env, sent.env);
  EXPECT_EQ(got.listen, sent.listen);
  EXPECT_EQ(got.port_file, sent.port_file);
  EXPECT_EQ(got.state_dir, sent.state_dir);
  EXPECT_EQ(got.seed, sent.seed);
  EXPECT_TRUE(got.sync_model);
  EXPECT_EQ(got.dynamics_ensemble, 5);
  EXPECT_EQ(got.dynamics_elites, 3);
  EXPECT_EQ(got.dynamics_head, "gaussian");
  EXPECT_EQ(got.keep_checkpoint_every, 5);
  EXPECT_EQ(got.security.tls_client_ca, "clients.pem");
  EXPECT_TRUE(got.security.refuse_insecure);
  EXPECT_EQ(got.security.auth_token_file, "token");
  EXPECT_EQ(got.metrics_listen, "");
}

TEST(ProcessFlagsTest, DefaultsAreWhatAnEmptyCommandLineGives) {
  ActorFlags defaults;
  defaults.env = "hopper";
  const ActorFlags got = Parse<ActorFlags>({"--env", "hopper"});
  EXPECT_EQ(Parse<ActorFlags>(defaults.ToArgs()).learner, got.learner);
  EXPECT_EQ(got.actor_id, -1);
  EXPECT_EQ(got.reset_noise, 1.0);
  EXPECT_EQ(got.chunk_length, 128);
}

}  // namespace
}  // namespace shrinkrl::cli
