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

# Provenance recorded in every run directory (learner/provenance.cc).
execute_process(
  COMMAND git -C "${PROJECT_SOURCE_DIR}" describe --always --dirty --abbrev=40
  OUTPUT_VARIABLE _git_commit OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET)
if(NOT _git_commit)
  set(_git_commit "unknown")
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" _build_type_upper)
set(_cxx_flags "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_build_type_upper}}")
if(NOT SHRINKRL_PORTABLE)
  string(APPEND _cxx_flags " -march=x86-64-v3")
endif()
if(SHRINKRL_SANITIZE_FLAGS)
  string(APPEND _cxx_flags " ${SHRINKRL_SANITIZE_FLAGS}")
endif()
set_source_files_properties(provenance.cc PROPERTIES COMPILE_DEFINITIONS
  "SHRINKRL_GIT_COMMIT=\"${_git_commit}\";SHRINKRL_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";SHRINKRL_CXX_FLAGS=\"${_cxx_flags}\"")

add_subdirectory(rpc)
