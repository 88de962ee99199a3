# The client library (lidarcast_client, lidarcast/client/: gRPC and the torch-free geometry and
# wire format) and its tools: lidarcast_client_tools (lidarcast/client_tools/: the two
# executables' phases: flags, drive loading, streaming and online evaluation, the load test's
# senders, tally, runs and sweep, scan dropping, latency statistics, /metrics scraping, the
# reports) and the two executables.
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
    lidarcast/client_tools/capture_period.cc
    lidarcast/client_tools/client_flags.cc
    lidarcast/client_tools/client_summary.cc
    lidarcast/client_tools/client_tool_options.cc
    lidarcast/client_tools/drive_streaming.cc
    lidarcast/client_tools/drive_to_stream.cc
    lidarcast/client_tools/evaluation_thread.cc
    lidarcast/client_tools/latency_stats.cc
    lidarcast/client_tools/load_options.cc
    lidarcast/client_tools/load_results.cc
    lidarcast/client_tools/load_run.cc
    lidarcast/client_tools/load_run_summary.cc
    lidarcast/client_tools/load_sensor_sender.cc
    lidarcast/client_tools/load_sequences.cc
    lidarcast/client_tools/load_sweep.cc
    lidarcast/client_tools/load_table.cc
    lidarcast/client_tools/load_tally.cc
    lidarcast/client_tools/loadtest_report.cc
    lidarcast/client_tools/metrics_scrape.cc
    lidarcast/client_tools/online_evaluation.cc
    lidarcast/client_tools/scan_dropper.cc
    lidarcast/client_tools/scan_hooks.cc
    lidarcast/client_tools/svg_chart.cc
  )
  target_link_libraries(lidarcast_client_tools PUBLIC lidarcast_client lidarcast_io lidarcast_cli
                        lidarcast_viz PRIVATE lidarcast_warnings)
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

# The ROS 1 node (lidarcast/ros/: PointCloud2 conversion, the drop policy, stamps, time jumps, the
# node) and lidarcast-ros, when Debian's roscpp is there (LIDARCAST_ROS_NODE).
if(LIDARCAST_WITH_ROS_NODE)
  lidarcast_library(lidarcast_ros ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/ros lidarcast/ros
    lidarcast/ros/cloud_conversion.cc
    lidarcast/ros/node_params.cc
    lidarcast/ros/node_stats.cc
    lidarcast/ros/prediction_node.cc
    lidarcast/ros/stamps.cc
    lidarcast/ros/time_jump.cc
  )
  target_link_libraries(lidarcast_ros PUBLIC lidarcast_client lidarcast_roscpp absl::status
                        absl::statusor absl::synchronization
                        PRIVATE lidarcast_io lidarcast_base lidarcast_warnings)
  add_executable(lidarcast-ros tools/lidarcast_ros_main.cc)
  target_link_libraries(lidarcast-ros PRIVATE lidarcast_ros lidarcast_warnings)
  install(TARGETS lidarcast-ros RUNTIME DESTINATION bin)
  # A ROS package for roslaunch and rosrun (ROS_PACKAGE_PATH=build/ros): package.xml, the launch
  # file and the executable side by side; installed as share/ros/lidarcast.
  set(ros_package ${PROJECT_BINARY_DIR}/ros/lidarcast)
  file(MAKE_DIRECTORY ${ros_package})
  foreach(file package.xml lidarcast.launch lidarcast.rviz)
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/ros/${file} ${ros_package}/${file} SYMBOLIC)
  endforeach()
  add_custom_command(TARGET lidarcast-ros POST_BUILD
                     COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:lidarcast-ros>
                             ${ros_package}/lidarcast-ros)
  install(FILES ros/package.xml ros/lidarcast.launch ros/lidarcast.rviz
          DESTINATION share/ros/lidarcast)
  install(CODE "file(CREATE_LINK \${CMAKE_INSTALL_PREFIX}/bin/lidarcast-ros
                \${CMAKE_INSTALL_PREFIX}/share/ros/lidarcast/lidarcast-ros SYMBOLIC)")
endif()
