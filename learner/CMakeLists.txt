# shrinkrl::learner: batch assembly, the PPO / PPO-STS / PPO-MBS inner loop,
# evaluation, metrics and the run directory — with no knowledge of the
# transport, nor of the model server beyond common/imagine_types.h.
add_library(shrinkrl_learner
  config.cc evaluator.cc learner.cc live_stats.cc mbs_data_path.cc provenance.cc
  run_dir.cc run_log.cc shrink_target.cc training_loop.cc)
add_library(shrinkrl::learner ALIAS shrinkrl_learner)
target_link_libraries(shrinkrl_learner PUBLIC shrinkrl::actor
                      PRIVATE shrinkrl_warnings)

# shrinkrl::in_process: the loop's two seams with every component in one
# process (in_process.h): local actors and the model server's core.
add_library(shrinkrl_in_process in_process.cc)
add_library(shrinkrl::in_process ALIAS shrinkrl_in_process)
target_link_libraries(shrinkrl_in_process PUBLIC shrinkrl::learner
                      shrinkrl::model_server PRIVATE shrinkrl_warnings)

# Provenance recorded in every run directory (learner/provenance.cc). The
# commit is taken at every build, not at configure: a tree configured once
# and rebuilt after later commits still names the commit it was built from.
set(_git_commit_cc "${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc")
add_custom_target(shrinkrl_git_commit
  COMMAND "${CMAKE_COMMAND}" "-DSOURCE_DIR=${PROJECT_SOURCE_DIR}"
          "-DOUTPUT=${_git_commit_cc}"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake"
  BYPRODUCTS "${_git_commit_cc}"
  COMMENT "Recording the source commit for provenance.json"
  VERBATIM)
target_sources(shrinkrl_learner PRIVATE "${_git_commit_cc}")
add_dependencies(shrinkrl_learner shrinkrl_git_commit)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _build_type_upper)
set(_cxx_flags "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_build_type_upper}}")
if(NOT SHRINKRL_PORTABLE)
  string(APPEND _cxx_flags " -march=x86-64-v3")
endif()
if(SHRINKRL_SANITIZE_FLAGS)
  string(APPEND _cxx_flags " ${SHRINKRL_SANITIZE_FLAGS}")
endif()
set_source_files_properties(provenance.cc PROPERTIES COMPILE_DEFINITIONS
  "SHRINKRL_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";SHRINKRL_CXX_FLAGS=\"${_cxx_flags}\"")

add_subdirectory(rpc)
