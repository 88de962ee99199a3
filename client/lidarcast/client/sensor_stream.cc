#include "lidarcast/client/sensor_stream.h"

#include <algorithm>

#include "absl/cleanup/cleanup.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast::client {
namespace {

uint64_t SequenceOf(const v1::StreamPredictResponse& r) {
  if (r.has_prediction()) return r.prediction().sequence();
  if (r.has_error()) return r.error().sequence();
  return r.warming_up().sequence();
}

StreamAnswer LocalError(uint64_t sequence, const std::string& why) {
  StreamAnswer a;
  a.sequence = sequence;
  a.response.mutable_error()->set_sequence(sequence);
  a.response.mutable_error()->set_code(static_cast<int>(grpc::StatusCode::UNAVAILABLE));
  a.response.mutable_error()->set_message(why);
  a.received = std::chrono::steady_clock::now();
  return a;
}

}  // namespace

absl::StatusOr<std::unique_ptr<SensorStream>> SensorStream::Open(Client* client,
                                                                 SensorStreamOptions options,
                                                                 Callback callback) {
  if (options.sensor_id.empty()) return absl::InvalidArgumentError("the stream needs a sensor_id");
  std::unique_ptr<SensorStream> s(
      new SensorStream(client, std::move(options), std::move(callback)));
  std::lock_guard<std::mutex> lock(s->mutex_);
  LIDARCAST_RETURN_IF_ERROR(s->OpenCallLocked());
  return s;
}

SensorStream::SensorStream(Client* client, SensorStreamOptions options, Callback callback)
    : client_(client), options_(std::move(options)), callback_(std::move(callback)) {}

SensorStream::~SensorStream() { Close(std::chrono::milliseconds(0)).IgnoreError(); }

absl::Status SensorStream::OpenCallLocked() {
  auto call = std::make_shared<Call>();
  call->context.AddMetadata(kSensorIdHeader, options_.sensor_id);
  if (!client_->options().bearer_token.empty()) {
    call->context.AddMetadata("authorization", "Bearer " + client_->options().bearer_token);
  }
  if (options_.call_deadline.count() > 0) {
    call->context.set_deadline(std::chrono::system_clock::now() + options_.call_deadline);
  }
  call->rpc = client_->stub().StreamPredict(&call->context);
  if (call->rpc == nullptr) return absl::UnavailableError("cannot open the stream");
  call_ = call;
  options_sent_ = false;
  broken_ = false;
  if (!reader_.joinable()) {
    reader_ = std::thread([this] { ReaderThread(); });
    ++reader_threads_;
  }
  reader_cv_.notify_all();
  return absl::OkStatus();
}

void SensorStream::ReaderThread() {
  std::shared_ptr<Call> last;
  while (true) {
    std::shared_ptr<Call> call;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      reader_cv_.wait(lock, [&] { return reader_stop_ || (call_ != nullptr && call_ != last); });
      if (call_ == nullptr || call_ == last) return;  // stopped, nothing new to read
      call = call_;
    }
    ReadCall(call);
    last = call;
  }
}

// A call given up for a newer one was cancelled, so its Read ends soon.
void SensorStream::ReadCall(const std::shared_ptr<Call>& call) {
  v1::StreamPredictResponse r;
  while (call->rpc->Read(&r)) {
    StreamAnswer a;
    a.sequence = SequenceOf(r);
    a.response = std::move(r);
    a.received = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (call != call_) continue;  // an answer of a call already given up
      if (replay_pending_ > 0) {
        --replay_pending_;
        continue;
      }
      if (!outstanding_.empty()) outstanding_.pop_front();
    }
    Deliver(std::move(a));
    cv_.notify_all();
    r.Clear();
  }
  std::vector<StreamAnswer> failed;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (call == call_) {
      broken_ = true;
      FailOutstandingLocked(closing_ ? "the stream was closed" : "the stream broke", &failed);
    }
  }
  for (auto& a : failed) Deliver(std::move(a));
  cv_.notify_all();
}

void SensorStream::FailOutstandingLocked(const std::string& why, std::vector<StreamAnswer>* out) {
  for (uint64_t seq : outstanding_) out->push_back(LocalError(seq, why));
  outstanding_.clear();
  replay_pending_ = 0;
}

void SensorStream::Deliver(StreamAnswer answer) {
  if (callback_) {
    callback_(answer);
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  answers_.push_back(std::move(answer));
}

bool SensorStream::Write(Call& call, const v1::Scan& scan, bool with_options) {
  v1::StreamPredictRequest req;
  *req.mutable_scan() = scan;
  if (with_options) *req.mutable_options() = options_.session;
  return call.rpc->Write(req);
}

absl::Status SensorStream::ReconnectLocked(std::unique_lock<std::mutex>& lock,
                                           std::vector<StreamAnswer>* failed) {
  // Scans sent on the broken call will get no answer from it: answer them here.
  FailOutstandingLocked("the stream broke before the scan was answered", failed);
  std::chrono::milliseconds backoff = options_.initial_backoff;
  for (int attempt = 0; attempt < options_.max_reconnect_attempts; ++attempt) {
    if (closing_) return absl::CancelledError("the stream is closing");
    call_->context.TryCancel();
    LIDARCAST_RETURN_IF_ERROR(OpenCallLocked());
    ++reconnects_;
    replay_pending_ = static_cast<int>(recent_.size());
    const std::vector<v1::Scan> replay(recent_.begin(), recent_.end());
    const std::shared_ptr<Call> call = call_;
    options_sent_ = true;
    lock.unlock();  // the reader of the new call swallows the replayed answers meanwhile
    bool ok = true;
    for (size_t i = 0; i < replay.size() && ok; ++i) ok = Write(*call, replay[i], i == 0);
    lock.lock();
    if (ok && call == call_) return absl::OkStatus();
    broken_ = true;
    lock.unlock();
    std::this_thread::sleep_for(Jittered(backoff));
    backoff = std::min(options_.max_backoff, backoff * 2);
    lock.lock();
  }
  return absl::UnavailableError(
      absl::StrCat("the stream of sensor '", options_.sensor_id, "' could not be re-established"));
}

absl::Status SensorStream::Push(const v1::Scan& scan) {
  std::vector<StreamAnswer> failed;
  absl::Status status = PushScan(scan, &failed);
  for (auto& a : failed) Deliver(std::move(a));
  if (!failed.empty()) cv_.notify_all();
  return status;
}

void SensorStream::WriterSlot::Acquire() {
  absl::MutexLock lock(&mutex_);
  mutex_.Await(absl::Condition(
      +[](bool* busy) { return !*busy; }, &busy_));
  busy_ = true;
}

bool SensorStream::WriterSlot::AcquireWithin(std::chrono::milliseconds timeout) {
  absl::MutexLock lock(&mutex_);
  if (!mutex_.AwaitWithTimeout(absl::Condition(
                                   +[](bool* busy) { return !*busy; }, &busy_),
                               absl::FromChrono(timeout))) {
    return false;
  }
  busy_ = true;
  return true;
}

void SensorStream::WriterSlot::Release() {
  absl::MutexLock lock(&mutex_);
  busy_ = false;
}

// Writes happen in the writer slot only, never under mutex_: a Write may wait as long as the
// server does not read, and the reader needs mutex_ to hand out the answers the server waits to
// write.
absl::Status SensorStream::PushScan(const v1::Scan& scan, std::vector<StreamAnswer>* failed) {
  writer_slot_.Acquire();
  absl::Cleanup release = [this] { writer_slot_.Release(); };
  std::unique_lock<std::mutex> lock(mutex_);
  if (closing_) return absl::FailedPreconditionError("the stream is closed");
  if (static_cast<int>(outstanding_.size()) >= options_.max_outstanding) {
    return absl::ResourceExhaustedError(
        absl::StrCat(outstanding_.size(), " scans of sensor '", options_.sensor_id,
                     "' are unanswered, the most this stream holds; the server is behind"));
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (broken_) {
      LIDARCAST_RETURN_IF_ERROR(ReconnectLocked(lock, failed));
    }
    outstanding_.push_back(scan.sequence());
    const std::shared_ptr<Call> call = call_;
    const bool with_options = !options_sent_;
    options_sent_ = true;
    lock.unlock();
    const bool written = Write(*call, scan, with_options);
    lock.lock();
    if (written) {
      recent_.push_back(scan);
      while (static_cast<int>(recent_.size()) > options_.replay_scans) recent_.pop_front();
      return absl::OkStatus();
    }
    // Not sent. If the reader has already answered it (the call ended meanwhile), that answer
    // stands; otherwise Push's status will be its answer, after one more try on a new call.
    auto it = std::find(outstanding_.begin(), outstanding_.end(), scan.sequence());
    if (call != call_ || it == outstanding_.end()) return absl::OkStatus();
    outstanding_.erase(it);
    broken_ = true;
  }
  return absl::UnavailableError("the scan could not be sent");
}

std::optional<StreamAnswer> SensorStream::Read(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, timeout, [this] { return !answers_.empty() || (closing_ && broken_); });
  if (answers_.empty()) return std::nullopt;
  StreamAnswer a = std::move(answers_.front());
  answers_.pop_front();
  return a;
}

absl::Status SensorStream::Close(std::chrono::milliseconds timeout) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_ && call_ == nullptr) return absl::OkStatus();
    closing_ = true;
  }
  // A Push waiting in Write (the server is not reading) holds the writer slot: cancel the call
  // to cut it loose when it does not finish within the timeout.
  if (!writer_slot_.AcquireWithin(timeout)) {
    std::shared_ptr<Call> writing;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      writing = call_;
    }
    if (writing != nullptr) writing->context.TryCancel();
    writer_slot_.Acquire();
  }
  absl::Cleanup release = [this] { writer_slot_.Release(); };
  std::shared_ptr<Call> call;
  bool half_close = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (call_ == nullptr) return absl::OkStatus();  // closed by another Close meanwhile
    call = call_;
    half_close = !broken_;
  }
  if (half_close) call->rpc->WritesDone();
  {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, timeout, [this] { return outstanding_.empty() || broken_; });
    if (!outstanding_.empty()) call->context.TryCancel();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reader_stop_ = true;
  }
  reader_cv_.notify_all();
  if (reader_.joinable()) reader_.join();  // it ends when the current call does
  const grpc::Status status = call->rpc->Finish();
  std::lock_guard<std::mutex> lock(mutex_);
  call_ = nullptr;
  broken_ = true;
  cv_.notify_all();
  if (status.ok() || status.error_code() == grpc::StatusCode::CANCELLED) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

int SensorStream::reconnects() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return reconnects_;
}

int SensorStream::reader_threads() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return reader_threads_;
}

int SensorStream::outstanding() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(outstanding_.size());
}

}  // namespace lidarcast::client
