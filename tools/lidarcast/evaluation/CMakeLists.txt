# lidarcast_evaluation (lidarcast/evaluation/): lidarcast-eval's phases: the model and the sizes,
# the drives and their windows, the window evaluator, the tables and the report.
lidarcast_library(lidarcast_evaluation ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/evaluation
  eval_drives.cc
  eval_report.cc
  eval_setup.cc
  eval_tables.cc
  window_evaluator.cc
)
target_link_libraries(lidarcast_evaluation
  PUBLIC lidarcast_predict lidarcast_geometry lidarcast_drive lidarcast_cli lidarcast_viz
         nlohmann_json::nlohmann_json
  PRIVATE lidarcast_train lidarcast_base lidarcast_warnings)
target_precompile_headers(lidarcast_evaluation REUSE_FROM lidarcast_network)
