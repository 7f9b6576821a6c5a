# The wire contract and the on-disk formats, compiled by protoc and the gRPC
# C++ plugin into one library that everything links. Generated files keep the
# repository-relative path: #include "proto/checkpoint.pb.h".
set(SHRINKRL_PROTOS
  checkpoint.proto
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
    DEPENDS ${_proto} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${_proto}"
    VERBATIM)
  list(APPEND _generated ${_outs})
endforeach()

add_library(shrinkrl_proto ${_generated})
add_library(shrinkrl::proto ALIAS shrinkrl_proto)
target_include_directories(shrinkrl_proto PUBLIC "${_gen_dir}")
target_link_libraries(shrinkrl_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
