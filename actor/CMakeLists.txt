# shrinkrl::actor: environments + local policy inference producing
# trajectory chunks, and policy evaluation. Knows nothing about PPO or gRPC.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(shrinkrl_actor ${_sources})
add_library(shrinkrl::actor ALIAS shrinkrl_actor)
target_link_libraries(shrinkrl_actor PUBLIC shrinkrl::envs
                      PRIVATE shrinkrl_warnings)
add_subdirectory(rpc)
