# lidarcast_cli (lidarcast/cli/): what every command-line program shares, without LibTorch:
# --help and flag parsing, progress bars, JSON reports, sensor, network and drive flags.
lidarcast_library(lidarcast_cli ${CMAKE_CURRENT_SOURCE_DIR}/lidarcast/cli lidarcast/cli
  lidarcast/cli/dataset_list.cc
  lidarcast/cli/drive_flags.cc
  lidarcast/cli/json_output.cc
  lidarcast/cli/network_flags.cc
  lidarcast/cli/progress_bar.cc
  lidarcast/cli/sensor_flags.cc
  lidarcast/cli/tool_main.cc
)
target_link_libraries(lidarcast_cli
  PUBLIC lidarcast_drive lidarcast_model lidarcast_geometry nlohmann_json::nlohmann_json absl::flags
         absl::flags_parse absl::flags_usage
  PRIVATE lidarcast_base lidarcast_io lidarcast_warnings)
