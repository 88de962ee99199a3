# lidarcast_drive: recorded drives as users have them (a KITTI sequence, a folder of PCD or PLY
# files, a ROS 1 bag), with their poses and timestamps; TF-style transform chains.
set(sources recorded_drive.cc transform_buffer.cc)
if(LIDARCAST_WITH_ROSBAG)
  list(APPEND sources rosbag_drive.cc)
endif()
lidarcast_library(lidarcast_drive ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/drive ${sources})
target_link_libraries(lidarcast_drive PUBLIC lidarcast_io lidarcast_geometry lidarcast_base
                      absl::status absl::statusor absl::strings absl::synchronization
                      PRIVATE lidarcast_warnings)
if(LIDARCAST_WITH_ROSBAG)
  target_link_libraries(lidarcast_drive PRIVATE lidarcast_rosbag)
  target_compile_definitions(lidarcast_drive PUBLIC LIDARCAST_WITH_ROSBAG)
endif()
