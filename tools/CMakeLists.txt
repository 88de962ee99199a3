# The command-line tools over the core (each: --help, progress bar, JSON beside its table). Each
# main reads its flags into an options struct and calls its phases, which live in the libraries
# below (lidarcast/evaluation/, lidarcast/fusion_fit/) with their own unit tests.
add_subdirectory(lidarcast/evaluation)
add_subdirectory(lidarcast/fusion_fit)

function(lidarcast_tool name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE lidarcast_cli lidarcast_train lidarcast_viz lidarcast_base
                        nlohmann_json::nlohmann_json lidarcast_warnings ${ARGN})
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()

lidarcast_tool(lidarcast-project lidarcast_project.cc)
lidarcast_tool(lidarcast-preprocess lidarcast_preprocess.cc)
lidarcast_tool(lidarcast-sim lidarcast_sim.cc lidarcast_sim)
lidarcast_tool(lidarcast-bench lidarcast_bench.cc)
lidarcast_tool(lidarcast-model lidarcast_model.cc)
target_compile_definitions(lidarcast-model PRIVATE LIDARCAST_VERSION="${PROJECT_VERSION}")
lidarcast_tool(lidarcast-train lidarcast_train.cc)
lidarcast_tool(lidarcast-eval lidarcast_eval.cc lidarcast_evaluation)
lidarcast_tool(lidarcast-compare-scans lidarcast_compare_scans.cc)
lidarcast_tool(lidarcast-train-fusion lidarcast_train_fusion.cc lidarcast_fusion_fit)
lidarcast_tool(lidarcast-odometry lidarcast_odometry.cc)
lidarcast_tool(lidarcast-fit-sensor lidarcast_fit_sensor.cc)
