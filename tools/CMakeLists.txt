# lidarcast_tool_base: flags, progress bar and JSON output without LibTorch (the client tools
# use it too); lidarcast_tool_common adds what needs the network configuration.
add_library(lidarcast_tool_base STATIC
  common/json_output.cc
  common/progress_bar.cc
  common/sensor_flags.cc
  common/tool_main.cc
)
target_include_directories(lidarcast_tool_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lidarcast_tool_base
  PUBLIC lidarcast_geometry nlohmann_json::nlohmann_json absl::flags absl::flags_parse
         absl::flags_usage
  PRIVATE lidarcast_warnings)

add_library(lidarcast_tool_common STATIC common/network_flags.cc)
target_link_libraries(lidarcast_tool_common PUBLIC lidarcast_tool_base lidarcast_core
                      PRIVATE lidarcast_warnings)

function(lidarcast_tool name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE lidarcast_tool_common lidarcast_core lidarcast_viz
                        nlohmann_json::nlohmann_json lidarcast_warnings ${ARGN})
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()

lidarcast_tool(lidarcast-project lidarcast_project.cc)
lidarcast_tool(lidarcast-preprocess lidarcast_preprocess.cc)
lidarcast_tool(lidarcast-sim lidarcast_sim.cc lidarcast_sim)
lidarcast_tool(lidarcast-bench lidarcast_bench.cc)
lidarcast_tool(lidarcast-model lidarcast_model.cc)
target_compile_definitions(lidarcast-model PRIVATE LIDARCAST_VERSION="${PROJECT_VERSION}")
lidarcast_tool(lidarcast-train lidarcast_train.cc)
lidarcast_tool(lidarcast-eval lidarcast_eval.cc)
lidarcast_tool(lidarcast-compare-scans lidarcast_compare_scans.cc)
