# shrinkrl::model_server: replay buffer, dynamics model and Imagine — the
# model server's logic, with no knowledge of the transport.
add_library(shrinkrl_model_server
  dynamics_ensemble.cc dynamics_model.cc model_server.cc model_server_metrics.cc
  legacy_checkpoint.cc model_state_files.cc replay_buffer.cc)
add_library(shrinkrl::model_server ALIAS shrinkrl_model_server)
target_link_libraries(shrinkrl_model_server PUBLIC shrinkrl::envs
                      PRIVATE shrinkrl_warnings)
add_subdirectory(rpc)
