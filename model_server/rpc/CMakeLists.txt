# shrinkrl::model_server_rpc: the gRPC ModelServer service, a thin adapter
# over the ModelServer core.
add_library(shrinkrl_model_server_rpc model_service.cc)
add_library(shrinkrl::model_server_rpc ALIAS shrinkrl_model_server_rpc)
target_link_libraries(shrinkrl_model_server_rpc PUBLIC shrinkrl::model_server
                      shrinkrl::rpc PRIVATE shrinkrl_warnings)
