// Which scans go to the server when they come faster than it answers: at most max_in_flight are
// sent and unanswered, at most max_pending wait to be sent, and a new scan beyond that pushes
// out the oldest waiting one (counted). A robot wants the newest scan predicted, never a queue
// that grows while the server is behind or gone. Not thread-safe: the node holds it under its
// lock.
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>

namespace lidarcast::ros_node {

template <typename Scan>
class ScanAdmission {
 public:
  ScanAdmission(int max_in_flight, int max_pending)
      : max_in_flight_(std::max(1, max_in_flight)), max_pending_(std::max(1, max_pending)) {}

  // Queues a scan to send; returns the scans it pushed out (0 or 1).
  int Offer(Scan scan) {
    int dropped = 0;
    while (static_cast<int>(pending_.size()) >= max_pending_) {
      pending_.pop_front();
      ++dropped;
    }
    pending_.push_back(std::move(scan));
    dropped_ += dropped;
    return dropped;
  }

  bool CanSend() const { return !pending_.empty() && in_flight_ < max_in_flight_; }

  // The oldest waiting scan when fewer than max_in_flight are unanswered, counted in flight.
  std::optional<Scan> TakeToSend() {
    if (!CanSend()) return std::nullopt;
    Scan scan = std::move(pending_.front());
    pending_.pop_front();
    ++in_flight_;
    return scan;
  }

  // A scan sent earlier has its answer.
  void Answered() { in_flight_ = std::max(0, in_flight_ - 1); }
  // A scan taken to send could not be sent: it will get no answer. Counted as dropped.
  void Unsent() {
    Answered();
    ++dropped_;
  }
  // Drops every waiting scan (a new window: they belong to the old one); returns how many.
  int DropPending() {
    const int dropped = static_cast<int>(pending_.size());
    pending_.clear();
    dropped_ += dropped;
    return dropped;
  }

  int in_flight() const { return in_flight_; }
  int pending() const { return static_cast<int>(pending_.size()); }
  int64_t dropped() const { return dropped_; }
  int max_in_flight() const { return max_in_flight_; }

 private:
  const int max_in_flight_;
  const int max_pending_;
  std::deque<Scan> pending_;
  int in_flight_ = 0;
  int64_t dropped_ = 0;
};

}  // namespace lidarcast::ros_node
