find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(lidarcast_core_tests
  core/chamfer_test.cc
  core/background_work_test.cc
  core/cuda_engine_test.cc
  core/driving_regime_test.cc
  core/engine_test.cc
  core/kitti_io_test.cc
  core/losses_test.cc
  core/model_file_test.cc
  core/model_metadata_test.cc
  core/npy_test.cc
  core/odometry_error_test.cc
  core/onednn_tcnet_test.cc
  core/parallel_for_test.cc
  core/ply_test.cc
  core/projection_test.cc
  core/range_tensor_test.cc
  core/render_test.cc
  core/sensor_config_test.cc
  core/tcnet_test.cc
  core/wire_format_test.cc
)
target_link_libraries(lidarcast_core_tests PRIVATE lidarcast_train lidarcast_viz lidarcast_test_support
                      nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main lidarcast_warnings)
target_compile_definitions(lidarcast_core_tests PRIVATE LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_precompile_headers(lidarcast_core_tests PRIVATE <torch/torch.h>)
gtest_discover_tests(lidarcast_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_executable(lidarcast_sim_tests sim/baselines_test.cc sim/fusion_test.cc sim/odometry_test.cc
                                   sim/precision_test.cc
                                   sim/scan_fit_test.cc
                                   sim/sensor_fit_test.cc
                                   sim/simulator_test.cc
                                   sim/trainer_test.cc)
target_link_libraries(lidarcast_sim_tests PRIVATE lidarcast_sim lidarcast_train lidarcast_test_support
                      nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main lidarcast_warnings)
target_compile_definitions(lidarcast_sim_tests PRIVATE LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(lidarcast_sim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Recorded drives: PCD and PLY files written by PCL, PointCloud2 layouts, TF chains, ROS bags
# written by Debian's rosbag library (when this build reads bags). No LibTorch.
set(drive_tests drive/point_cloud2_test.cc drive/point_cloud_files_test.cc
                drive/transform_buffer_test.cc)
if(LIDARCAST_WITH_ROSBAG)
  list(APPEND drive_tests drive/rosbag_drive_test.cc)
endif()
add_executable(lidarcast_drive_tests ${drive_tests})
target_include_directories(lidarcast_drive_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(lidarcast_drive_tests PRIVATE lidarcast_drive GTest::gtest GTest::gtest_main
                      lidarcast_warnings)
if(LIDARCAST_WITH_ROSBAG)
  target_link_libraries(lidarcast_drive_tests PRIVATE lidarcast_rosbag)
endif()
target_compile_definitions(lidarcast_drive_tests PRIVATE LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(lidarcast_drive_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The projection against a NumPy transcription of the reference implementation's formulas.
# Debian's python3 (with python3-numpy from setup.sh) first, not a python3 earlier on the PATH.
find_program(LIDARCAST_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(LIDARCAST_PYTHON python3)
if(LIDARCAST_PYTHON AND LIDARCAST_BUILD_TOOLS)
  add_test(NAME reference_projection
           COMMAND ${LIDARCAST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reference/check_projection.py
                   --project $<TARGET_FILE:lidarcast-project>
                   --shared ${PROJECT_SOURCE_DIR}/../shared/data/kitti_object_velodyne)
  set_tests_properties(reference_projection PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  add_test(NAME reference_tcnet_import
           COMMAND ${LIDARCAST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reference/check_tcnet_import.py
                   --model_tool $<TARGET_FILE:lidarcast-model>)
  set_tests_properties(reference_tcnet_import PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  # The Python client (client/python) against the real lidarcast-server.
  add_test(NAME python_client
           COMMAND ${LIDARCAST_PYTHON} ${PROJECT_SOURCE_DIR}/client/python/tests/test_client.py)
  set_tests_properties(python_client PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                       ENVIRONMENT "LIDARCAST_BUILD=${PROJECT_BINARY_DIR}")
  # Recorded drives (bags, PCD, PLY) through the Python package and the C++ tools alike.
  add_test(NAME recorded_drives
           COMMAND ${LIDARCAST_PYTHON} ${PROJECT_SOURCE_DIR}/client/python/tests/test_drives.py)
  set_tests_properties(recorded_drives PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                       ENVIRONMENT "LIDARCAST_BUILD=${PROJECT_BINARY_DIR}")
endif()

if(LIDARCAST_BUILD_TOOLS)
  add_test(NAME tools_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/tools_cli_test.sh
                                  ${PROJECT_BINARY_DIR}/tools)
  set_tests_properties(tools_cli PROPERTIES TIMEOUT 300)
endif()

if(LIDARCAST_BUILD_SERVER)
  add_executable(lidarcast_server_tests
    server/batcher_test.cc
    server/hostile_client_test.cc
    server/server_process_test.cc
    server/service_test.cc
    server/log_rate_limiter_test.cc
    server/model_registry_test.cc
    server/model_versions_test.cc
    server/scan_gap_test.cc
    server/heap_release_test.cc
    server/sensor_mismatch_test.cc
    server/server_startup_test.cc
    server/session_store_test.cc
    server/stream_test.cc
  )
  target_link_libraries(lidarcast_server_tests PRIVATE lidarcast_server_test_support
                        lidarcast_server_startup lidarcast_proto GTest::gtest GTest::gtest_main lidarcast_warnings)
  target_compile_definitions(lidarcast_server_tests PRIVATE
                             LIDARCAST_SERVER_BINARY="$<TARGET_FILE:lidarcast-server>"
                             LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(lidarcast_server_tests lidarcast-server)
  # The hostile-clients test on the real binary measures a calm sensor's latency: alone.
  set(serial_tests "ServerProcess.HostileClients*")
  gtest_discover_tests(lidarcast_server_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${serial_tests}"
                       PROPERTIES TIMEOUT 300)
  gtest_discover_tests(lidarcast_server_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${serial_tests}"
                       PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

if(LIDARCAST_BUILD_SERVER)
  add_executable(lidarcast_client_tests client/client_test.cc)
  target_link_libraries(lidarcast_client_tests PRIVATE lidarcast_client lidarcast_server_test_support
                        GTest::gtest GTest::gtest_main lidarcast_warnings)
  gtest_discover_tests(lidarcast_client_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()

if(LIDARCAST_WITH_ROS_NODE)
  # lidarcast-ros: its pure logic (gtest), then the node under a real roscore against the real
  # server, fed by rosbag play of a drive written with python3-rosbag (skipped without ros-core).
  add_executable(lidarcast_ros_node_tests client/ros_node_test.cc)
  target_link_libraries(lidarcast_ros_node_tests PRIVATE lidarcast_ros GTest::gtest
                        GTest::gtest_main lidarcast_warnings)
  gtest_discover_tests(lidarcast_ros_node_tests TEST_PREFIX "ros_node." DISCOVERY_TIMEOUT 60)
  if(LIDARCAST_PYTHON AND LIDARCAST_BUILD_TOOLS)
    foreach(case drive odometry rates drops server_restart loop malformed)
      add_test(NAME ros_node_${case}
               COMMAND ${LIDARCAST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/integration/ros_node_test.py
                       ${PROJECT_BINARY_DIR} ${case})
      # Rates and stalls are timed: alone.
      set_tests_properties(ros_node_${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                           RUN_SERIAL TRUE)
    endforeach()
  endif()
endif()

if(LIDARCAST_BUILD_TOOLS)
  add_subdirectory(tools)
endif()

if(LIDARCAST_BUILD_SERVER AND LIDARCAST_BUILD_TOOLS)
  add_executable(lidarcast_client_tool_tests client/loadtest_report_test.cc
                                             client/metrics_scrape_test.cc
                                             client/client_summary_test.cc
                                             client/load_inputs_test.cc
                                             client/load_run_summary_test.cc
                                             client/load_tally_test.cc
                                             client/online_evaluation_test.cc
                                             client/tool_phases_server_test.cc)
  target_link_libraries(lidarcast_client_tool_tests PRIVATE lidarcast_client_tools
                        lidarcast_server_test_support GTest::gtest GTest::gtest_main
                        lidarcast_warnings)
  gtest_discover_tests(lidarcast_client_tool_tests DISCOVERY_TIMEOUT 60)
  add_test(NAME loadtest_integration
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/loadtest_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(loadtest_integration PROPERTIES TIMEOUT 300)
endif()

if(LIDARCAST_BUILD_SERVER AND LIDARCAST_BUILD_TOOLS)
  # Three replicas behind HAProxy with Prometheus (skipped when either is not installed).
  add_test(NAME multi_replica
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/multi_replica.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(multi_replica PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  add_test(NAME rolling_update
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/rolling_update.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(rolling_update PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  add_test(NAME rolling_update_default
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/rolling_update_default.sh
                   ${PROJECT_BINARY_DIR})
  set_tests_properties(rolling_update_default PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                       RUN_SERIAL TRUE)
endif()

if(LIDARCAST_BUILD_SERVER AND LIDARCAST_BUILD_TOOLS)
  # Bring your own sensor: fit, train, evaluate, serve beside the default, choose by sensor.
  add_test(NAME own_sensor
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/own_sensor_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(own_sensor PROPERTIES TIMEOUT 600)
  # A 128 x 2048 sensor's 223,000-point scans through the server's default limits.
  add_test(NAME large_scans
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/large_scan_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(large_scans PROPERTIES TIMEOUT 300)
  add_test(NAME tls_integration
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/tls_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(tls_integration PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()

if(LIDARCAST_BUILD_SERVER AND LIDARCAST_BUILD_TOOLS AND LIDARCAST_PYTHON)
  # The deployment files' security settings, and the real binaries with the deployment's TLS,
  # tokens and proxy on loopback.
  add_test(NAME deploy_files
           COMMAND ${LIDARCAST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/integration/deploy_files_check.py
                   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(deploy_files PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

if(LIDARCAST_PYTHON)
  # The docs describe the product (no issue numbers or work-session talk), README's size, and
  # every relative link and anchor.
  add_test(NAME docs_check
           COMMAND ${LIDARCAST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/integration/docs_check.py
                   ${PROJECT_SOURCE_DIR})
endif()

if(LIDARCAST_CAN_FUZZ)
  add_subdirectory(fuzz)
endif()
