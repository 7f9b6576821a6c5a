# shrinkrl::learner_rpc: the gRPC Learner service (batch assembly from
# actors' streams, policy broadcast) and the model server's client — the
# training loop's two seams (learner/training_loop.h) over the wire.
add_library(shrinkrl_learner_rpc
  batch_book.cc learner_metrics.cc learner_service.cc remote_model.cc
  update_queue.cc)
add_library(shrinkrl::learner_rpc ALIAS shrinkrl_learner_rpc)
target_link_libraries(shrinkrl_learner_rpc PUBLIC shrinkrl::learner
                      shrinkrl::rpc PRIVATE shrinkrl_warnings)
