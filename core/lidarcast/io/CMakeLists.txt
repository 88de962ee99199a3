# lidarcast_io: files and bytes: KITTI Odometry layout, npy, PCD, PLY, ROS PointCloud2 layouts,
# the wire format of scans.
lidarcast_library(lidarcast_io ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/io
  kitti_io.cc
  kitti_sequence.cc
  npy.cc
  pcd.cc
  ply.cc
  point_cloud2.cc
  scalar_field.cc
  wire_format.cc
)
target_link_libraries(lidarcast_io PUBLIC lidarcast_geometry lidarcast_base
                      PRIVATE liblzf::liblzf lidarcast_warnings)
# QuantizeRanges' loops vectorise only without FP-trap semantics (the compares become selects).
set_source_files_properties(wire_format.cc PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
