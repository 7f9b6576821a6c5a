# shrinkrl::rpc: the transport helpers the three processes share (server and
# channel set-up with message limits and keepalive, the health check client,
# backoff, deadlines, logging, stop signals) and who may connect (TLS,
# tokens; OpenSSL checks certificate files and makes throwaway ones). The rest of common/ stays free
# of gRPC; the services themselves live beside their cores.
add_library(shrinkrl_rpc call_metrics.cc rpc.cc security.cc)
add_library(shrinkrl::rpc ALIAS shrinkrl_rpc)
target_link_libraries(shrinkrl_rpc PUBLIC shrinkrl::common gRPC::grpc++
                      PRIVATE OpenSSL::Crypto shrinkrl_warnings)
