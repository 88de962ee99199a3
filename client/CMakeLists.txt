# The client library (lidarcast_client, lidarcast/client/: gRPC and the torch-free geometry and
# wire format) and its tools: lidarcast_client_tools (lidarcast/client_tools/: flags, scan
# dropping, latency statistics, /metrics scraping, the HTML report) and the two executables.
lidarcast_library(lidarcast_client ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/client lidarcast/client
  lidarcast/client/client.cc
  lidarcast/client/sensor_stream.cc
)
add_library(lidarcast::client ALIAS lidarcast_client)
target_link_libraries(lidarcast_client PUBLIC lidarcast_geometry lidarcast_rpc lidarcast_proto
                      gRPC::grpc++ absl::synchronization absl::cleanup
                      PRIVATE lidarcast_io lidarcast_base lidarcast_warnings)

if(LIDARCAST_BUILD_TOOLS)
  lidarcast_library(lidarcast_client_tools ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/client_tools
                    lidarcast/client_tools
    lidarcast/client_tools/client_flags.cc
    lidarcast/client_tools/latency_stats.cc
    lidarcast/client_tools/loadtest_report.cc
    lidarcast/client_tools/metrics_scrape.cc
    lidarcast/client_tools/scan_dropper.cc
    lidarcast/client_tools/svg_chart.cc
  )
  target_link_libraries(lidarcast_client_tools PUBLIC lidarcast_client lidarcast_io lidarcast_cli
                        PRIVATE lidarcast_warnings)
  foreach(tool lidarcast-client lidarcast-loadtest)
    string(REPLACE "-" "_" source ${tool})
    if(tool STREQUAL "lidarcast-client")
      set(source lidarcast_client_main)
    endif()
    add_executable(${tool} tools/${source}.cc)
    target_link_libraries(${tool} PRIVATE lidarcast_client_tools lidarcast_rpc lidarcast_viz
                          lidarcast_base lidarcast_warnings)
    install(TARGETS ${tool} RUNTIME DESTINATION bin)
  endforeach()
endif()

# The C++ example README.md quotes, built so that it stays true (run by the load-test test).
add_executable(lidarcast-example-stream examples/stream_a_drive.cc)
target_link_libraries(lidarcast-example-stream PRIVATE lidarcast_client lidarcast_io lidarcast_warnings)
