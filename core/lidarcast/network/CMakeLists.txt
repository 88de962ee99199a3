# lidarcast_network: TCNet in LibTorch, its fast CPU path, model files (the weights with their
# metadata) and the caching CPU allocator. Its sources, and those of predict and train, share one
# precompiled <torch/torch.h>.
lidarcast_library(lidarcast_network ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/network
  batch_norm_folding.cc
  caching_cpu_allocator.cc
  constant_prior_outputs.cc
  fast_tcnet.cc
  model_file.cc
  onednn_tcnet.cc
  pickle_bounds.cc
  range_tensor.cc
  tcnet.cc
  torch_device.cc
  zip_directory.cc
)
target_precompile_headers(lidarcast_network PRIVATE <torch/torch.h>)
target_link_libraries(lidarcast_network PUBLIC lidarcast_model lidarcast_geometry ${TORCH_LIBRARIES}
                      PRIVATE lidarcast_base lidarcast_warnings)
if(LIDARCAST_WITH_CUDA)
  target_compile_definitions(lidarcast_network PUBLIC LIDARCAST_WITH_CUDA=1)
endif()
if(LIDARCAST_WITH_ONEDNN)
  # On the one file only, so that the precompiled header stays shared with predict and train.
  set_source_files_properties(onednn_tcnet.cc PROPERTIES COMPILE_DEFINITIONS LIDARCAST_WITH_ONEDNN=1)
  target_link_libraries(lidarcast_network PRIVATE DNNL::dnnl)
endif()
