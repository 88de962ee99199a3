// A one-line progress bar on stderr, redrawn at most ten times a second.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace lidarcast::tools {

class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total);
  void Update(int64_t done, const std::string& note = "");
  void Finish(const std::string& note = "");

 private:
  void Draw(int64_t done, const std::string& note);
  std::string label_;
  int64_t total_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  bool finished_ = false;
};

}  // namespace lidarcast::tools
