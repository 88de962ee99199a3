#include "lidarcast/cli/progress_bar.h"

#include <algorithm>
#include <cstdio>

namespace lidarcast::tools {

ProgressBar::ProgressBar(std::string label, int64_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()) {}

void ProgressBar::Update(int64_t done, const std::string& note) {
  const auto now = std::chrono::steady_clock::now();
  if (done < total_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  Draw(done, note);
}

void ProgressBar::Finish(const std::string& note) {
  if (finished_) return;
  finished_ = true;
  Draw(total_, note);
  std::fputc('\n', stderr);
}

void ProgressBar::Draw(int64_t done, const std::string& note) {
  constexpr int kWidth = 30;
  // A caller that reports more than it announced must not break the bar (or the process).
  const double frac = total_ > 0 ? std::clamp(static_cast<double>(done) / total_, 0.0, 1.0) : 1.0;
  const int filled = static_cast<int>(frac * kWidth);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
  std::string bar(filled, '#');
  bar.append(kWidth - filled, '.');
  std::fprintf(stderr, "\r%s [%s] %3d%% %lld/%lld  %.1fs elapsed, %.1fs left %s", label_.c_str(),
               bar.c_str(), static_cast<int>(frac * 100), static_cast<long long>(done),
               static_cast<long long>(total_), elapsed, eta, note.c_str());
  std::fflush(stderr);
}

}  // namespace lidarcast::tools
