cmake_minimum_required(VERSION 3.22)
project(lidarcast VERSION 0.1.0 LANGUAGES CXX)

option(LIDARCAST_BUILD_SERVER "Build lidarcast-server and the client (needs gRPC)" ON)
option(LIDARCAST_BUILD_TESTS "Build the GoogleTest suites" ON)
option(LIDARCAST_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(LIDARCAST_BUILD_TOOLS "Build the command-line tools" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  # Precompiled headers and ccache only cooperate with these settings.
  set(ENV{CCACHE_SLOPPINESS} "pch_defines,time_macros,include_file_mtime,include_file_ctime")
endif()

find_package(Threads REQUIRED)
find_package(Torch REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(absl REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
# Embree 3 (Debian 12) or 4 (Debian 13): the simulator's ray caster speaks both.
find_package(embree 4 QUIET)
if(NOT embree_FOUND)
  find_package(embree 3 REQUIRED)
endif()
string(REGEX MATCH "^[0-9]+" LIDARCAST_EMBREE_MAJOR "${embree_VERSION}")
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
# LZF, the compression of PCD's binary_compressed data (liblzf-dev).
find_package(liblzf CONFIG REQUIRED)

# ROS 1 bags for the recorded drives (core/lidarcast/drive): Debian's librosbag-storage-dev and
# the sensor_msgs, nav_msgs and tf2_msgs headers. Optional: without them the tools read KITTI
# sequences and PCD or PLY folders. Debian's rosbag headers include ROS 2's pluginlib, whose
# headers sit one folder deeper (/usr/include/pluginlib/pluginlib/...).
set(LIDARCAST_ROSBAG AUTO CACHE STRING "ROS bag support: AUTO, ON or OFF")
set(LIDARCAST_WITH_ROSBAG OFF)
if(NOT LIDARCAST_ROSBAG STREQUAL "OFF")
  find_library(ROSBAG_STORAGE_LIBRARY rosbag_storage)
  find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h)
  find_path(ROS_MESSAGES_INCLUDE_DIR sensor_msgs/PointCloud2.h)
  find_path(ROS_NAV_MSGS_INCLUDE_DIR nav_msgs/Odometry.h)
  find_path(ROS_TF2_MSGS_INCLUDE_DIR tf2_msgs/TFMessage.h)
  find_path(PLUGINLIB_INCLUDE_DIR pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
  set(ros_libraries)
  foreach(lib roscpp_serialization rostime cpp_common console_bridge)
    find_library(ROS_${lib}_LIBRARY ${lib})
    list(APPEND ros_libraries ${ROS_${lib}_LIBRARY})
  endforeach()
  if(ROSBAG_STORAGE_LIBRARY AND ROSBAG_INCLUDE_DIR AND ROS_MESSAGES_INCLUDE_DIR AND
     ROS_NAV_MSGS_INCLUDE_DIR AND ROS_TF2_MSGS_INCLUDE_DIR AND PLUGINLIB_INCLUDE_DIR AND
     ROS_roscpp_serialization_LIBRARY AND ROS_rostime_LIBRARY AND ROS_cpp_common_LIBRARY AND
     ROS_console_bridge_LIBRARY)
    set(LIDARCAST_WITH_ROSBAG ON)
    add_library(lidarcast_rosbag INTERFACE)
    get_filename_component(ros2_include ${PLUGINLIB_INCLUDE_DIR} DIRECTORY)
    set(ros2_dirs)
    foreach(dir pluginlib class_loader rcpputils rcutils ament_index_cpp)
      if(IS_DIRECTORY ${ros2_include}/${dir})
        list(APPEND ros2_dirs ${ros2_include}/${dir})
      endif()
    endforeach()
    # SYSTEM: warnings in ROS's headers are not ours.
    target_include_directories(lidarcast_rosbag SYSTEM INTERFACE ${ROSBAG_INCLUDE_DIR}
                               ${ROS_MESSAGES_INCLUDE_DIR} ${ros2_dirs})
    target_link_libraries(lidarcast_rosbag INTERFACE ${ROSBAG_STORAGE_LIBRARY} ${ros_libraries})
  elseif(LIDARCAST_ROSBAG STREQUAL "ON")
    message(FATAL_ERROR "LIDARCAST_ROSBAG=ON but librosbag-storage-dev or the message headers "
                        "(libsensor-msgs-dev, libnav-msgs-dev, libtf2-msgs-dev) are missing")
  endif()
endif()
message(STATUS "lidarcast: ROS bags ${LIDARCAST_WITH_ROSBAG}")

# The ROS 1 node (client/lidarcast/ros, lidarcast-ros): Debian's roscpp, tf2_ros and the
# sensor_msgs, nav_msgs and diagnostic_msgs headers. Optional: without them everything else builds.
set(LIDARCAST_ROS_NODE AUTO CACHE STRING "The ROS 1 node lidarcast-ros: AUTO, ON or OFF")
set(LIDARCAST_WITH_ROS_NODE OFF)
if(NOT LIDARCAST_ROS_NODE STREQUAL "OFF" AND LIDARCAST_BUILD_SERVER)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(ROS_NODE QUIET IMPORTED_TARGET roscpp tf2_ros rosconsole)
  endif()
  find_path(ROS_DIAGNOSTIC_MSGS_INCLUDE_DIR diagnostic_msgs/DiagnosticArray.h)
  find_path(ROS_NODE_MESSAGES_INCLUDE_DIR sensor_msgs/PointCloud2.h)
  find_path(ROS_NODE_NAV_MSGS_INCLUDE_DIR nav_msgs/Odometry.h)
  if(ROS_NODE_FOUND AND ROS_DIAGNOSTIC_MSGS_INCLUDE_DIR AND ROS_NODE_MESSAGES_INCLUDE_DIR AND
     ROS_NODE_NAV_MSGS_INCLUDE_DIR)
    set(LIDARCAST_WITH_ROS_NODE ON)
    add_library(lidarcast_roscpp INTERFACE)
    # SYSTEM: warnings in ROS's headers are not ours.
    target_include_directories(lidarcast_roscpp SYSTEM INTERFACE ${ROS_DIAGNOSTIC_MSGS_INCLUDE_DIR}
                               ${ROS_NODE_MESSAGES_INCLUDE_DIR} ${ROS_NODE_NAV_MSGS_INCLUDE_DIR}
                               ${ROS_NODE_INCLUDE_DIRS})
    target_link_libraries(lidarcast_roscpp INTERFACE PkgConfig::ROS_NODE)
  elseif(LIDARCAST_ROS_NODE STREQUAL "ON")
    message(FATAL_ERROR "LIDARCAST_ROS_NODE=ON but libroscpp-dev, libtf2-ros-dev or the message "
                        "headers (libsensor-msgs-dev, libnav-msgs-dev, libdiagnostic-msgs-dev) "
                        "are missing")
  endif()
endif()
message(STATUS "lidarcast: ROS node ${LIDARCAST_WITH_ROS_NODE}")

# CUDA is used only when the LibTorch found was built with it (Debian's is CPU-only).
if(TARGET torch_cuda OR TORCH_CUDA_LIBRARIES)
  set(LIDARCAST_WITH_CUDA ON)
else()
  set(LIDARCAST_WITH_CUDA OFF)
endif()
message(STATUS "lidarcast: CUDA ${LIDARCAST_WITH_CUDA}, server ${LIDARCAST_BUILD_SERVER}")

# The CPU network as one oneDNN graph (lidarcast/network/onednn_tcnet.h) needs oneDNN 2.x's
# headers: Debian 12's libdnnl-dev, the library its LibTorch itself runs on. Without it the CPU
# engine keeps FastTCNet's ATen path. Debian's dnnl-config.cmake requires OpenCL (its GPU runtime)
# and fails the whole configure without it, so it is asked only where OpenCL is there.
find_package(OpenCL QUIET)
if(OpenCL_FOUND)
  find_package(dnnl CONFIG QUIET)
else()
  message(STATUS "lidarcast: no OpenCL (ocl-icd-opencl-dev), so oneDNN's config is not asked")
endif()
if(dnnl_FOUND AND dnnl_VERSION VERSION_LESS 3)
  set(LIDARCAST_WITH_ONEDNN ON)
else()
  set(LIDARCAST_WITH_ONEDNN OFF)
endif()
message(STATUS "lidarcast: oneDNN graph ${LIDARCAST_WITH_ONEDNN} (dnnl ${dnnl_VERSION})")

# scripts/sanitize.sh: address (ASAN + UBSAN) or thread (TSAN), for the whole build.
set(LIDARCAST_SANITIZE "" CACHE STRING "Sanitizers for every target: address or thread")
if(LIDARCAST_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    # Coverage for the libFuzzer targets (tests/fuzz), which share this build.
    add_compile_options(-fsanitize=fuzzer-no-link)
    set(LIDARCAST_CAN_FUZZ ON)
  endif()
elseif(LIDARCAST_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT LIDARCAST_SANITIZE STREQUAL "")
  message(FATAL_ERROR "LIDARCAST_SANITIZE must be address, thread or empty")
endif()

add_library(lidarcast_warnings INTERFACE)
target_compile_options(lidarcast_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  # Checks the ABSL_GUARDED_BY / ABSL_EXCLUSIVE_LOCKS_REQUIRED annotations.
  target_compile_options(lidarcast_warnings INTERFACE -Wthread-safety)
endif()

# A library is a folder whose path names its include prefix (core/lidarcast/geometry/ is
# lidarcast_geometry, included as "lidarcast/geometry/..."). Each target's include path holds
# only its own folder (a link under the build tree), so a target sees the headers of exactly the
# libraries it links: including another library's header without linking it fails to compile.
#   lidarcast_library(NAME FOLDER PREFIX [SOURCES ...])   PREFIX e.g. lidarcast/geometry
function(lidarcast_library name folder prefix)
  if(ARGN)
    add_library(${name} ${ARGN})
    set(scope PUBLIC)
  else()
    add_library(${name} INTERFACE)
    set(scope INTERFACE)
  endif()
  set(stage ${PROJECT_BINARY_DIR}/include/${name})
  get_filename_component(parent ${stage}/${prefix} DIRECTORY)
  file(MAKE_DIRECTORY ${parent})
  file(CREATE_LINK ${folder} ${stage}/${prefix} SYMBOLIC)
  target_include_directories(${name} ${scope} ${stage})
  set_property(GLOBAL APPEND PROPERTY LIDARCAST_LIBRARIES ${name})
  set_target_properties(${name} PROPERTIES LIDARCAST_FOLDER ${folder} LIDARCAST_PREFIX ${prefix})
endfunction()
define_property(TARGET PROPERTY LIDARCAST_FOLDER BRIEF_DOCS "source folder" FULL_DOCS "lidarcast_library")
define_property(TARGET PROPERTY LIDARCAST_PREFIX BRIEF_DOCS "include prefix" FULL_DOCS "lidarcast_library")

find_package(benchmark QUIET)
if(LIDARCAST_BUILD_BENCHMARKS AND NOT benchmark_FOUND)
  message(STATUS "lidarcast: Google Benchmark not found, benchmarks off")
  set(LIDARCAST_BUILD_BENCHMARKS OFF)
endif()
add_subdirectory(core)
if(LIDARCAST_BUILD_TOOLS)
  add_subdirectory(cli)
endif()
if(LIDARCAST_BUILD_SERVER)
  find_package(gRPC CONFIG REQUIRED)
  find_package(prometheus-cpp CONFIG REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()
if(LIDARCAST_BUILD_TESTS OR LIDARCAST_BUILD_BENCHMARKS)
  add_subdirectory(tests/common)
endif()
if(LIDARCAST_BUILD_TOOLS)
  add_subdirectory(tools)
endif()

if(LIDARCAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Each public header compiles alone, with only its own library's include path and those of the
# libraries it links (ctest builds nothing: this is part of the test build, a failure breaks it).
if(LIDARCAST_BUILD_TESTS)
  add_custom_target(lidarcast_header_checks ALL)
  get_property(libraries GLOBAL PROPERTY LIDARCAST_LIBRARIES)
  foreach(library ${libraries})
    get_target_property(folder ${library} LIDARCAST_FOLDER)
    get_target_property(prefix ${library} LIDARCAST_PREFIX)
    file(GLOB headers RELATIVE ${folder} CONFIGURE_DEPENDS ${folder}/*.h)
    set(sources)
    foreach(header ${headers})
      string(REPLACE ".h" "" stem ${header})
      set(source ${PROJECT_BINARY_DIR}/header_check/${library}/${stem}.cc)
      file(CONFIGURE OUTPUT ${source} CONTENT "#include \"${prefix}/${header}\"\n")
      list(APPEND sources ${source})
    endforeach()
    if(sources)
      add_library(${library}_header_check OBJECT ${sources})
      target_link_libraries(${library}_header_check PRIVATE ${library} lidarcast_warnings)
      add_dependencies(lidarcast_header_checks ${library}_header_check)
    endif()
  endforeach()
endif()
