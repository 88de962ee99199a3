# Test support, for the tests and the benchmarks: synthetic scans, paths of the checkout's data,
# small models (lidarcast_test_support), and an in-process server on a real gRPC port
# (lidarcast_server_test_support).
add_library(lidarcast_test_support STATIC synthetic_scan.cc)
target_include_directories(lidarcast_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lidarcast_test_support PUBLIC lidarcast_network lidarcast_geometry
                      PRIVATE lidarcast_warnings)

if(LIDARCAST_BUILD_SERVER)
  add_library(lidarcast_server_test_support STATIC test_server.cc)
  target_link_libraries(lidarcast_server_test_support PUBLIC lidarcast_test_support lidarcast_server
                        PRIVATE lidarcast_warnings)
endif()
