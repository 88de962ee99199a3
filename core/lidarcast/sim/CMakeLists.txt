# lidarcast_sim: the LiDAR sequence simulator (procedural town, traffic, Embree ray casting),
# writing KITTI-layout drives.
lidarcast_library(lidarcast_sim ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/sim
  lidar_model.cc
  lidar_simulator.cc
  mesh.cc
  polyline.cc
  prototypes.cc
  sequence_simulation.cc
  town.cc
  town_config.cc
  traffic.cc
)
target_link_libraries(lidarcast_sim PUBLIC lidarcast_io lidarcast_geometry lidarcast_base
                      PRIVATE lidarcast_viz embree nlohmann_json::nlohmann_json
                              lidarcast_warnings Threads::Threads)
target_compile_definitions(lidarcast_sim PRIVATE LIDARCAST_EMBREE_MAJOR=${LIDARCAST_EMBREE_MAJOR})
