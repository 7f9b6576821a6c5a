# shrinkrl::model_server: replay buffer, dynamics model and Imagine — the
# model server's logic, with no knowledge of the transport.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
if(NOT _sources)  # Until the first source lands.
  return()
endif()
add_library(shrinkrl_model_server ${_sources})
add_library(shrinkrl::model_server ALIAS shrinkrl_model_server)
target_link_libraries(shrinkrl_model_server PUBLIC shrinkrl::envs
                      PRIVATE shrinkrl_warnings)
add_subdirectory(rpc)
