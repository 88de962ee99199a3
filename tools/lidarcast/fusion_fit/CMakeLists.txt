# lidarcast_fusion_fit (lidarcast/fusion_fit/): lidarcast-train-fusion's phases.
lidarcast_library(lidarcast_fusion_fit ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/fusion_fit
  constant_velocity_fallback.cc
  drive_specs.cc
  fusion_drives.cc
  fusion_lodo.cc
  fusion_model_writer.cc
  lodo_report.cc
  lodo_summary.cc
  served_selector.cc
  train_fusion_options.cc
)
target_link_libraries(lidarcast_fusion_fit PUBLIC lidarcast_train lidarcast_cli nlohmann_json::nlohmann_json
                      PRIVATE lidarcast_base lidarcast_warnings)
