# lidarcast-server: the gRPC service over the predictors. lidarcast_server (lidarcast/server/)
# is everything but main, for the tests and the benchmark.
lidarcast_library(lidarcast_server ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/server lidarcast/server
  lidarcast/server/authoriser.cc
  lidarcast/server/batcher.cc
  lidarcast/server/caller_identity.cc
  lidarcast/server/clock.cc
  lidarcast/server/heap_release.cc
  lidarcast/server/log_rate_limiter.cc
  lidarcast/server/model_registry.cc
  lidarcast/server/model_repository.cc
  lidarcast/server/periodic_thread.cc
  lidarcast/server/prediction_service.cc
  lidarcast/server/scan_codec.cc
  lidarcast/server/scan_gap.cc
  lidarcast/server/sensor_mismatch.cc
  lidarcast/server/model_versions.cc
  lidarcast/server/scan_pipeline.cc
  lidarcast/server/sensor_session.cc
  lidarcast/server/server_metrics.cc
  lidarcast/server/service_state.cc
  lidarcast/server/session_log.cc
  lidarcast/server/session_store.cc
  lidarcast/server/stream_session.cc
  lidarcast/server/structured_log.cc
  lidarcast/server/write_watchdog.cc
)
target_link_libraries(lidarcast_server
  PUBLIC lidarcast_predict lidarcast_network lidarcast_io lidarcast_geometry lidarcast_base
         lidarcast_rpc lidarcast_proto gRPC::grpc++ prometheus-cpp::core absl::time
         absl::synchronization
  PRIVATE nlohmann_json::nlohmann_json lidarcast_warnings)

# lidarcast_server_startup (lidarcast/server_startup/): main's phases: the listeners (gRPC with
# TLS, /metrics), the model served at start and the batching defaults, signals, reload, drain.
lidarcast_library(lidarcast_server_startup ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/server_startup
                  lidarcast/server_startup
  lidarcast/server_startup/lifecycle.cc
  lidarcast/server_startup/listener.cc
  lidarcast/server_startup/startup_model.cc
)
target_link_libraries(lidarcast_server_startup PUBLIC lidarcast_server prometheus-cpp::pull
                      PRIVATE gRPC::grpc++_reflection lidarcast_warnings)

add_executable(lidarcast-server server_main.cc)
target_link_libraries(lidarcast-server PRIVATE lidarcast_server_startup absl::flags
                      absl::flags_parse absl::flags_usage lidarcast_warnings)
install(TARGETS lidarcast-server RUNTIME DESTINATION bin)

if(LIDARCAST_BUILD_BENCHMARKS AND LIDARCAST_BUILD_TOOLS)
  add_executable(lidarcast-server-bench bench/server_bench.cc)
  target_link_libraries(lidarcast-server-bench PRIVATE lidarcast_server lidarcast_cli
                        lidarcast_test_support lidarcast_warnings)
endif()
