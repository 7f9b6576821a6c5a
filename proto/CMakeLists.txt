# The wire contract and the on-disk formats, compiled by protoc and the gRPC
# C++ plugin into one library that everything links.
set(SHRINKRL_PROTOS
  checkpoint.proto
)

add_library(shrinkrl_proto ${SHRINKRL_PROTOS})
add_library(shrinkrl::proto ALIAS shrinkrl_proto)
target_link_libraries(shrinkrl_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set(_gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${_gen_dir}/proto")
target_include_directories(shrinkrl_proto PUBLIC "${_gen_dir}")

protobuf_generate(TARGET shrinkrl_proto LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}/.."
  PROTOC_OUT_DIR "${_gen_dir}")
protobuf_generate(TARGET shrinkrl_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}/.."
  PROTOC_OUT_DIR "${_gen_dir}")
