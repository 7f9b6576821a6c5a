# shrinkrl::model_server_rpc: the gRPC ModelServer service, a thin adapter
# over the ModelServer core.
file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
if(NOT _sources)  # Until the first source lands.
  return()
endif()
add_library(shrinkrl_model_server_rpc ${_sources})
add_library(shrinkrl::model_server_rpc ALIAS shrinkrl_model_server_rpc)
target_link_libraries(shrinkrl_model_server_rpc PUBLIC shrinkrl::model_server
                      shrinkrl::rpc PRIVATE shrinkrl_warnings)
