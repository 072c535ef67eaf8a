# Generates C++ for dem/v1/dem.proto (messages + gRPC stubs) into the build tree.
set(PROTO_SRC ${CMAKE_CURRENT_SOURCE_DIR}/dem/v1/dem.proto)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR})
set(GEN_FILES ${GEN_DIR}/dem/v1/dem.pb.cc ${GEN_DIR}/dem/v1/dem.pb.h
              ${GEN_DIR}/dem/v1/dem.grpc.pb.cc ${GEN_DIR}/dem/v1/dem.grpc.pb.h)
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
add_library(dem_proto STATIC ${GEN_FILES})
target_include_directories(dem_proto PUBLIC ${GEN_DIR})
target_compile_options(dem_proto PRIVATE -w)
target_link_libraries(dem_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
