# The wire contract and the on-disk formats, compiled by protoc and the gRPC
# C++ plugin into one library that everything links. Generated files keep the
# repository-relative path: #include "proto/checkpoint.pb.h".
set(SHRINKRL_PROTOS
  checkpoint.proto
  messages.proto
  learner.proto
  model_server.proto
  task.proto
  train_config.proto
)

set(_gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${_gen_dir}/proto")
set(_generated)
foreach(_proto IN LISTS SHRINKRL_PROTOS)
  get_filename_component(_name "${_proto}" NAME_WE)
  set(_out "${_gen_dir}/proto/${_name}")
  set(_outs "${_out}.pb.cc" "${_out}.pb.h" "${_out}.grpc.pb.cc" "${_out}.grpc.pb.h")
  add_custom_command(
    OUTPUT ${_outs}
    COMMAND protobuf::protoc
      --cpp_out=${_gen_dir} --grpc_out=${_gen_dir}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      -I ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${_proto}
    DEPENDS ${SHRINKRL_PROTOS} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${_proto}"
    VERBATIM)
  list(APPEND _generated ${_outs})
endforeach()

# The gRPC health service's messages, for `shrinkrl health` (the servers use
# gRPC's built-in implementation): Debian's grpc-proto ships health.proto.
find_file(SHRINKRL_HEALTH_PROTO grpc/health/v1/health.proto
  PATHS /usr/share/grpc-proto REQUIRED NO_DEFAULT_PATH)
get_filename_component(_health_root "${SHRINKRL_HEALTH_PROTO}" DIRECTORY)
get_filename_component(_health_root "${_health_root}/../../.." ABSOLUTE)
set(_out "${_gen_dir}/grpc/health/v1/health")
set(_outs "${_out}.pb.cc" "${_out}.pb.h" "${_out}.grpc.pb.cc" "${_out}.grpc.pb.h")
add_custom_command(
  OUTPUT ${_outs}
  COMMAND protobuf::protoc
    --cpp_out=${_gen_dir} --grpc_out=${_gen_dir}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    -I ${_health_root} ${SHRINKRL_HEALTH_PROTO}
  DEPENDS ${SHRINKRL_HEALTH_PROTO} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc grpc/health/v1/health.proto"
  VERBATIM)
list(APPEND _generated ${_outs})

add_library(shrinkrl_proto ${_generated})
add_library(shrinkrl::proto ALIAS shrinkrl_proto)
target_include_directories(shrinkrl_proto PUBLIC "${_gen_dir}")
target_link_libraries(shrinkrl_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
