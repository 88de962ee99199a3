# lidarcast_io: files and bytes: KITTI Odometry layout, npy, PLY, the wire format of scans.
lidarcast_library(lidarcast_io ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/io
  kitti_io.cc
  kitti_sequence.cc
  npy.cc
  ply.cc
  wire_format.cc
)
target_link_libraries(lidarcast_io PUBLIC lidarcast_geometry lidarcast_base
                      PRIVATE lidarcast_warnings)
