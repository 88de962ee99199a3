// One sensor's StreamPredict session, kept alive across broken streams: push scans, get one
// answer per scan (by callback or blocking Read). When the stream breaks, the scans still
// unanswered are answered locally with UNAVAILABLE, the stream is re-opened (with backoff) and
// the last P-1 scans are sent again so that the server (or another replica) is warm at once;
// their answers are not passed on. Thread-safe.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/client/client.h"

namespace lidarcast::client {

struct SensorStreamOptions {
  std::string sensor_id;
  v1::SessionOptions session;
  int replay_scans = 4;  // P - 1 of the model (GetModelInfo) to re-warm a new stream
  // Scans pushed and not yet answered at most; Push refuses more with RESOURCE_EXHAUSTED (at
  // once, rather than waiting in a write while the server, behind, has stopped reading).
  int max_outstanding = 4;
  int max_reconnect_attempts = 20;
  std::chrono::milliseconds initial_backoff{50};
  std::chrono::milliseconds max_backoff{1000};
  // Each call of the stream ends after this long (DEADLINE_EXCEEDED; the next Push opens a new
  // one and re-warms it); 0: no deadline. Dead connections are found by the channel's keepalive
  // (ClientOptions::keepalive_time) either way.
  std::chrono::milliseconds call_deadline{0};
};

struct StreamAnswer {
  uint64_t sequence = 0;
  v1::StreamPredictResponse response;  // prediction, warming_up or error
  std::chrono::steady_clock::time_point received;
};

class SensorStream {
 public:
  using Callback = std::function<void(const StreamAnswer&)>;
  // Without a callback, answers queue for Read.
  static absl::StatusOr<std::unique_ptr<SensorStream>> Open(Client* client,
                                                            SensorStreamOptions options,
                                                            Callback callback = nullptr);
  ~SensorStream();

  // Sends a scan of this sensor; UNAVAILABLE when the stream cannot be re-established.
  absl::Status Push(const v1::Scan& scan);
  // The next answer, or nullopt after the timeout or once the stream is closed and drained.
  std::optional<StreamAnswer> Read(std::chrono::milliseconds timeout);
  // Stops sending, waits up to `timeout` for the outstanding answers, ends the stream.
  absl::Status Close(std::chrono::milliseconds timeout = std::chrono::seconds(10));

  int reconnects() const;
  int outstanding() const;  // pushed scans not answered yet
  // Threads started to read answers: one for the stream's life, however often it reconnects.
  int reader_threads() const;

 private:
  using Rpc = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;
  struct Call {
    grpc::ClientContext context;
    std::unique_ptr<Rpc> rpc;
  };
  SensorStream(Client* client, SensorStreamOptions options, Callback callback);
  absl::Status OpenCallLocked();
  absl::Status PushScan(const v1::Scan& scan, std::vector<StreamAnswer>* failed);
  absl::Status ReconnectLocked(std::unique_lock<std::mutex>& lock,
                               std::vector<StreamAnswer>* failed);
  bool Write(Call& call, const v1::Scan& scan, bool with_options);
  // The one reader thread: reads each call in turn, the current one until it ends.
  void ReaderThread();
  void ReadCall(const std::shared_ptr<Call>& call);
  void Deliver(StreamAnswer answer);
  void FailOutstandingLocked(const std::string& why, std::vector<StreamAnswer>* out);

  Client* const client_;
  const SensorStreamOptions options_;
  const Callback callback_;

  // One writer at a time; never taken by the reader. A flag under its own lock rather than a
  // std::timed_mutex, whose timed lock (pthread_mutex_clocklock) ThreadSanitizer does not see.
  class WriterSlot {
   public:
    void Acquire();
    bool AcquireWithin(std::chrono::milliseconds timeout);
    void Release();

   private:
    absl::Mutex mutex_;
    bool busy_ ABSL_GUARDED_BY(mutex_) = false;
  };
  WriterSlot writer_slot_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::shared_ptr<Call> call_;
  bool options_sent_ = false;         // the current call has had the session options
  std::deque<uint64_t> outstanding_;  // sequences pushed on the current call, unanswered
  int replay_pending_ = 0;            // answers of replayed scans still to swallow
  std::deque<v1::Scan> recent_;       // the last replay_scans scans pushed
  bool broken_ = false;
  bool closing_ = false;
  int reconnects_ = 0;
  std::deque<StreamAnswer> answers_;   // for Read
  std::condition_variable reader_cv_;  // a new call to read, or stop
  bool reader_stop_ = false;
  int reader_threads_ = 0;
  std::thread reader_;
};

}  // namespace lidarcast::client
