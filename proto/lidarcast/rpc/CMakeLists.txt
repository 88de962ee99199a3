# lidarcast_rpc: the call metadata (x-sensor-id) and status conversion that the server and the
# client library share.
lidarcast_library(lidarcast_rpc ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/rpc grpc_status.cc)
target_link_libraries(lidarcast_rpc PUBLIC lidarcast_proto gRPC::grpc++ absl::status absl::strings
                      PRIVATE lidarcast_warnings)
