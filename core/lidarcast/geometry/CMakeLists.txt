# lidarcast_geometry: sensor geometry, range images and projection, poses, the KD-tree, Chamfer
# distance and scan registration, without LibTorch (the client library uses it too).
lidarcast_library(lidarcast_geometry ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/geometry
  chamfer.cc
  driving_regime.cc
  ego_motion.cc
  nearest_point_tree.cc
  odometry_error.cc
  point_kd_tree.cc
  range_image.cc
  range_projector.cc
  scan_odometry.cc
  scan_fit.cc
  sensor_fit.cc
  scan_statistics.cc
  sensor_config.cc
  voxel_map.cc
)
target_include_directories(lidarcast_geometry PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(lidarcast_geometry
  PUBLIC lidarcast_base Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
         absl::flat_hash_map absl::flat_hash_set
  PRIVATE nlohmann_json::nlohmann_json lidarcast_warnings Threads::Threads)
# The projection's hot loop vectorises only without errno and FP-trap semantics; it reads
# neither. No FMA contraction, so that ranges stay the reference's float32 values.
set_source_files_properties(range_projector.cc nearest_point_tree.cc PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
