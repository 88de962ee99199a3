# libFuzzer targets for everything that parses client, server or file input. Built only in
# scripts/sanitize.sh's address build (clang, ASAN + UBSAN + coverage); run by scripts/fuzz.sh.
function(lidarcast_fuzzer name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} lidarcast_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  list(APPEND LIDARCAST_FUZZERS ${name})
  set(LIDARCAST_FUZZERS ${LIDARCAST_FUZZERS} PARENT_SCOPE)
endfunction()

lidarcast_fuzzer(npy_fuzzer lidarcast_io)
lidarcast_fuzzer(kitti_fuzzer lidarcast_io)
lidarcast_fuzzer(model_metadata_fuzzer lidarcast_model)
lidarcast_fuzzer(model_file_fuzzer lidarcast_network)
if(LIDARCAST_BUILD_SERVER)
  lidarcast_fuzzer(scan_decode_fuzzer lidarcast_server)
  lidarcast_fuzzer(prediction_decode_fuzzer lidarcast_client)
endif()
add_custom_target(lidarcast_fuzzers DEPENDS ${LIDARCAST_FUZZERS})
