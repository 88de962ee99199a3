# lidarcast_predict: predictors of the next F scans from the last P: constant velocity, ray
# tracing, and the engine that runs a model on batches of windows.
lidarcast_library(lidarcast_predict ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/predict
  baselines.cc
  cuda_forward.cc
  engine.cc
  engine_predictor.cc
  fused_predictor.cc
  fusion_candidates.cc
  window_motion.cc
)
target_precompile_headers(lidarcast_predict REUSE_FROM lidarcast_network)
target_link_libraries(lidarcast_predict PUBLIC lidarcast_network lidarcast_geometry
                      PRIVATE lidarcast_base lidarcast_warnings)
# The fusion prior's per-pixel loops vectorise only without FP-trap semantics (as the
# projection's); no FMA contraction in the features, so that every CPU computes the same ones; the
# selector's kernel may contract (its x86-64-v3 clone uses FMA).
set_source_files_properties(fusion_candidates.cc PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off"
                            SKIP_PRECOMPILE_HEADERS ON)
set_source_files_properties(fused_predictor.cc PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=fast"
                            SKIP_PRECOMPILE_HEADERS ON)
