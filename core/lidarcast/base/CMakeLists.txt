# lidarcast_base: what every other library uses: status macros, reading whole files,
# ParallelFor, a seeded random number generator, per-CPU function clones, the allocator tuning
# of processes that predict, background threads.
lidarcast_library(lidarcast_base ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/base file_util.cc
                  allocator_tuning.cc background_thread.cc)
target_link_libraries(lidarcast_base PUBLIC absl::status absl::statusor absl::strings
                      Threads::Threads PRIVATE lidarcast_warnings)
