# lidarcast_model: what a model is, as plain data: the network config and the metadata a model
# file carries (network, sensor, provenance). No LibTorch.
lidarcast_library(lidarcast_model ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/model
  fusion_selector.cc
  model_metadata.cc
  network_config.cc
)
target_link_libraries(lidarcast_model PUBLIC lidarcast_geometry lidarcast_base
                      PRIVATE nlohmann_json::nlohmann_json lidarcast_warnings)
