# The command-line tools' phases as library functions (the mains only read flags and call them).

add_executable(lidarcast_evaluation_tests evaluation_test.cc)
target_link_libraries(lidarcast_evaluation_tests PRIVATE lidarcast_evaluation lidarcast_io
                      lidarcast_test_support nlohmann_json::nlohmann_json GTest::gtest
                      GTest::gtest_main lidarcast_warnings)
gtest_discover_tests(lidarcast_evaluation_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
target_compile_definitions(lidarcast_evaluation_tests PRIVATE
                           LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(lidarcast_fusion_fit_tests fusion_fit_test.cc)
target_link_libraries(lidarcast_fusion_fit_tests PRIVATE lidarcast_fusion_fit lidarcast_sim
                      lidarcast_test_support GTest::gtest GTest::gtest_main lidarcast_warnings)
target_compile_definitions(lidarcast_fusion_fit_tests PRIVATE
                           LIDARCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(lidarcast_fusion_fit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
