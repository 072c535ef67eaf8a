# Generates C++ for dem/v1/dem.proto (messages + gRPC stubs) and for the google.rpc status details
# demd sends (google/rpc/, messages only) into the build tree.
set(PROTO_SRC ${CMAKE_CURRENT_SOURCE_DIR}/dem/v1/dem.proto)
set(RPC_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/google/rpc/status.proto
               ${CMAKE_CURRENT_SOURCE_DIR}/google/rpc/error_details.proto)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR})
set(GEN_FILES ${GEN_DIR}/dem/v1/dem.pb.cc ${GEN_DIR}/dem/v1/dem.pb.h
              ${GEN_DIR}/dem/v1/dem.grpc.pb.cc ${GEN_DIR}/dem/v1/dem.grpc.pb.h)
set(RPC_GEN_FILES ${GEN_DIR}/google/rpc/status.pb.cc ${GEN_DIR}/google/rpc/status.pb.h
                  ${GEN_DIR}/google/rpc/error_details.pb.cc ${GEN_DIR}/google/rpc/error_details.pb.h)
find_program(GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
add_custom_command(
  OUTPUT ${GEN_FILES}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE}
          --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${GEN_DIR} --grpc_out=${GEN_DIR}
          --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN}
          ${PROTO_SRC}
  DEPENDS ${PROTO_SRC}
  COMMENT "protoc dem/v1/dem.proto")
add_custom_command(
  OUTPUT ${RPC_GEN_FILES}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${GEN_DIR} ${RPC_PROTOS}
  DEPENDS ${RPC_PROTOS}
  COMMENT "protoc google/rpc/{status,error_details}.proto")
add_library(dem_proto STATIC ${GEN_FILES} ${RPC_GEN_FILES})
target_include_directories(dem_proto PUBLIC ${GEN_DIR})
target_compile_options(dem_proto PRIVATE -w)
target_link_libraries(dem_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
