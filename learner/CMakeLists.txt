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
