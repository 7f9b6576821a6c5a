# shrinkrl::actor: environments + local policy inference producing
# trajectory chunks, and policy evaluation. Knows nothing about PPO or gRPC.
add_library(shrinkrl_actor actor_core.cc evaluate.cc grant_quota.cc)
add_library(shrinkrl::actor ALIAS shrinkrl_actor)
target_link_libraries(shrinkrl_actor PUBLIC shrinkrl::envs
                      PRIVATE shrinkrl_warnings)
add_subdirectory(rpc)
