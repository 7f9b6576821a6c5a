# shrinkrl::learner: batch assembly, the PPO / PPO-STS / PPO-MBS inner loop,
# evaluation, metrics and the run directory — with no knowledge of the
# transport.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
if(NOT _sources)  # Until the first source lands.
  return()
endif()
add_library(shrinkrl_learner ${_sources})
add_library(shrinkrl::learner ALIAS shrinkrl_learner)
target_link_libraries(shrinkrl_learner PUBLIC shrinkrl::actor shrinkrl::model_server
                      PRIVATE shrinkrl_warnings)
