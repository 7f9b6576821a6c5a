# shrinkrl::actor_rpc: the actor process's transport — subscribes to the
# learner's policy versions and streams the ActorCore's chunks to it.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
if(NOT _sources)  # Until the first source lands.
  return()
endif()
add_library(shrinkrl_actor_rpc ${_sources})
add_library(shrinkrl::actor_rpc ALIAS shrinkrl_actor_rpc)
target_link_libraries(shrinkrl_actor_rpc PUBLIC shrinkrl::actor shrinkrl::rpc
                      PRIVATE shrinkrl_warnings)
