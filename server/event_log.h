// One job's event stream (dem.v1.JobEvent), bounded in memory and safe to read from many watchers
// at once. Events are immutable once pushed and shared by pointer, so a reader copies pointers,
// never messages, under the log's own lock (never the queue's). Watchers either block (Read +
// WaitFor, the in-process handler) or register a callback (the gRPC reactor, no thread held).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "dem/v1/dem.pb.h"

namespace dem {

// One thread that runs watchers' wake-ups for every log, so that a push (on a worker, often under
// the queue's lock) never serialises or writes to a stream itself.
class Notifier {
 public:
  Notifier();
  ~Notifier();  // runs what is queued, then joins
  void Post(std::function<void()> task);

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
  std::thread thread_;
};

struct EventLogLimits {
  size_t max_events = 1024;  // per running job
  size_t max_frames = 4;     // of which mean-field frames (the largest events)
  size_t ended_events = 16;  // kept once the job has ended
};

class EventLog : public std::enable_shared_from_this<EventLog> {
 public:
  using Event = std::shared_ptr<const v1::JobEvent>;

  // `notifier` runs the wake-ups (null: on the pushing thread, for tests). It must outlive the log.
  EventLog(EventLogLimits limits, uint64_t next_seq, Notifier* notifier = nullptr)
      : limits_(limits), next_seq_(next_seq), notifier_(notifier) {}

  // Assigns the next seq, stores the event, wakes waiters; returns the seq. A terminal state
  // event ends the log (Ended() turns true) and trims it to limits.ended_events.
  uint64_t Push(v1::JobEvent event);
  // Up to `max` kept events with seq >= from, in order. When `from` is past the last event of an
  // ended log, its last event (how the job ended).
  std::vector<Event> Read(uint64_t from, size_t max) const;
  uint64_t next_seq() const;
  bool ended() const;

  // Blocks until an event with seq >= from exists, the log has ended or been closed, or `timeout`.
  void WaitFor(uint64_t from, std::chrono::milliseconds timeout) const;
  // Registers `wake`, called once (outside the log's lock, on the notifier's thread) when an
  // event with seq >= from exists or the log ends or closes. Returns 0 without registering when
  // that is already so (read again); else a handle for Unsubscribe.
  uint64_t Subscribe(uint64_t from, std::function<void()> wake);
  // Drops a callback that has not been called yet. One already handed to the notifier still runs:
  // callers guard their own lifetime (the gRPC reactor holds its state by shared_ptr).
  void Unsubscribe(uint64_t handle);
  // Server shutdown or job deleted: wakes everyone; closed() turns true.
  void Close();
  bool closed() const;

 private:
  struct Waiter {
    uint64_t from;
    std::function<void()> wake;
  };
  // Runs the waiters whose condition holds, after unlocking.
  void WakeReady(std::unique_lock<std::mutex>& lock);
  void Trim();

  const EventLogLimits limits_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::deque<Event> events_;
  uint64_t next_seq_;
  Notifier* notifier_;
  size_t frames_ = 0;
  bool ended_ = false, closed_ = false;
  uint64_t next_handle_ = 1;
  std::map<uint64_t, Waiter> waiters_;
};

}  // namespace dem
