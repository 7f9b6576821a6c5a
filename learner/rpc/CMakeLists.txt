# shrinkrl::learner_rpc: the gRPC Learner service (batch assembly from
# actors' streams, policy broadcast) and the model server's client — the
# training loop's two seams (learner/training_loop.h) over the wire.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
if(NOT _sources)  # Until the first source lands.
  return()
endif()
add_library(shrinkrl_learner_rpc ${_sources})
add_library(shrinkrl::learner_rpc ALIAS shrinkrl_learner_rpc)
target_link_libraries(shrinkrl_learner_rpc PUBLIC shrinkrl::learner
                      shrinkrl::rpc PRIVATE shrinkrl_warnings)
