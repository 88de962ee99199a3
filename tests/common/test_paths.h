// Paths that tests share: a fresh temporary folder per test and the optional real KITTI frames.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace lidarcast::testing {

// Created empty for each test, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("lidarcast_test_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
};

// ../shared/data/kitti_object_velodyne beside the checkout, or $LIDARCAST_SHARED_DATA; empty when
// neither exists (tests that need it skip).
inline std::filesystem::path RealKittiFramesDir() {
  if (const char* env = std::getenv("LIDARCAST_SHARED_DATA")) {
    const std::filesystem::path p = std::filesystem::path(env) / "kitti_object_velodyne";
    if (std::filesystem::is_directory(p)) return p;
  }
  const std::filesystem::path p = std::filesystem::path(LIDARCAST_SOURCE_DIR) / ".." / "shared" /
                                  "data" / "kitti_object_velodyne";
  if (std::filesystem::is_directory(p)) return p;
  return {};
}

}  // namespace lidarcast::testing
