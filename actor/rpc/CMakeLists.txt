# shrinkrl::actor_rpc: the actor process's transport — subscribes to the
# learner's policy versions and streams the ActorCore's chunks to it.
add_library(shrinkrl_actor_rpc actor_client.cc actor_metrics.cc)
add_library(shrinkrl::actor_rpc ALIAS shrinkrl_actor_rpc)
target_link_libraries(shrinkrl_actor_rpc PUBLIC shrinkrl::actor shrinkrl::rpc
                      PRIVATE shrinkrl_warnings)
