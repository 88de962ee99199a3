# The core: libraries without gRPC, one per folder under lidarcast/ (see each folder's
# CMakeLists.txt). From the bottom up:
#   base      status macros, file reading, ParallelFor, a seeded RNG
#   geometry  sensor config, range images, projection, poses, KD-tree, Chamfer, ICP (no LibTorch)
#   io        KITTI files, npy, PCD and PLY, ROS PointCloud2 layouts, the wire format
#   drive     recorded drives: KITTI sequences, PCD/PLY folders, ROS bags (with their poses)
#   model     the network config and model metadata (no LibTorch)
#   network   TCNet, its fast CPU path, model files, the caching allocator (LibTorch)
#   predict   predictors: the baselines and the engine that batches the network
#   train     losses, window datasets, the trainer, precision comparison
#   viz       PNG pictures with text
#   sim       the LiDAR sequence simulator (Embree)
foreach(library base geometry io drive model network predict train viz sim)
  add_subdirectory(lidarcast/${library})
endforeach()

if(LIDARCAST_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
