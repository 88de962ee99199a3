function(lidarcast_benchmark name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE lidarcast_predict lidarcast_io lidarcast_test_support benchmark::benchmark
                        lidarcast_warnings)
endfunction()

lidarcast_benchmark(projection_bench projection_bench.cc)
lidarcast_benchmark(chamfer_bench chamfer_bench.cc)
target_compile_definitions(chamfer_bench PRIVATE LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
lidarcast_benchmark(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE lidarcast_sim)
lidarcast_benchmark(baselines_bench baselines_bench.cc)
target_link_libraries(baselines_bench PRIVATE lidarcast_sim)
target_compile_definitions(baselines_bench PRIVATE LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
