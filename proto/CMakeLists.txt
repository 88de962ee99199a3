# lidarcast_proto: the generated Protobuf and gRPC code of the lidarcast.v1 API and of the
# standard grpc.health.v1 protocol (for clients; the server uses gRPC's built-in service).
find_program(GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${GEN_DIR})
set(GEN_SOURCES)
foreach(proto lidarcast/v1/lidarcast grpc/health/v1/health)
  set(outputs ${GEN_DIR}/${proto}.pb.cc ${GEN_DIR}/${proto}.grpc.pb.cc ${GEN_DIR}/${proto}.pb.h
              ${GEN_DIR}/${proto}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${GEN_DIR}
            --grpc_out=${GEN_DIR} --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN}
            ${CMAKE_CURRENT_SOURCE_DIR}/${proto}.proto
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}.proto
    COMMENT "protoc ${proto}.proto")
  list(APPEND GEN_SOURCES ${GEN_DIR}/${proto}.pb.cc ${GEN_DIR}/${proto}.grpc.pb.cc)
endforeach()
add_library(lidarcast_proto ${GEN_SOURCES})
target_include_directories(lidarcast_proto SYSTEM PUBLIC ${GEN_DIR})
target_link_libraries(lidarcast_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# lidarcast_rpc: what the server and the client share beyond the generated code: call metadata
# names, absl <-> gRPC status conversion.
add_subdirectory(lidarcast/rpc)
