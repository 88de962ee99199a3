# lidarcast_train: windows of KITTI-layout sequences as tensors, the losses, the trainer, and
# the comparison of a model's precisions on held-out windows.
lidarcast_library(lidarcast_train ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/train
  fusion_training.cc
  losses.cc
  precision_comparison.cc
  trainer.cc
  window_dataset.cc
)
target_precompile_headers(lidarcast_train REUSE_FROM lidarcast_network)
target_link_libraries(lidarcast_train PUBLIC lidarcast_predict lidarcast_io lidarcast_network lidarcast_drive
                      PRIVATE lidarcast_base nlohmann_json::nlohmann_json lidarcast_warnings)
