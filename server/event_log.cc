#include "server/event_log.h"

#include <algorithm>

namespace dem {
namespace {

bool IsTerminalEvent(const v1::JobEvent& e) {
  return e.has_state() &&
         (e.state() == v1::JOB_STATE_SUCCEEDED || e.state() == v1::JOB_STATE_FAILED ||
          e.state() == v1::JOB_STATE_CANCELLED);
}

}  // namespace

Notifier::Notifier() {
  thread_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mu_);
    while (true) {
      cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
      if (tasks_.empty()) return;  // stop_ and nothing left
      std::function<void()> task = std::move(tasks_.front());
      tasks_.pop_front();
      lock.unlock();
      task();
      lock.lock();
    }
  });
}

Notifier::~Notifier() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Notifier::Post(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
}

uint64_t EventLog::Push(v1::JobEvent event) {
  std::unique_lock<std::mutex> lock(mu_);
  const uint64_t seq = next_seq_++;
  event.set_seq(seq);
  const bool terminal = IsTerminalEvent(event);
  if (event.has_frame()) ++frames_;
  events_.push_back(std::make_shared<const v1::JobEvent>(std::move(event)));
  if (terminal) ended_ = true;
  Trim();
  cv_.notify_all();
  WakeReady(lock);
  return seq;
}

void EventLog::Trim() {
  // Oldest frames first: they are the large events and only the latest ones matter to a watcher.
  for (auto it = events_.begin(); it != events_.end() && frames_ > limits_.max_frames;) {
    if ((*it)->has_frame()) {
      it = events_.erase(it);
      --frames_;
    } else {
      ++it;
    }
  }
  if (!ended_) {
    while (events_.size() > limits_.max_events) {
      if (events_.front()->has_frame()) --frames_;
      events_.pop_front();
    }
    return;
  }
  // An ended job keeps its last frame (its final mean fields) and its last other events.
  const auto last_frame =
      std::find_if(events_.rbegin(), events_.rend(), [](const Event& e) { return e->has_frame(); });
  const Event frame = last_frame != events_.rend() ? *last_frame : nullptr;
  std::deque<Event> kept;
  for (auto it = events_.rbegin(); it != events_.rend(); ++it) {
    if ((*it)->has_frame()) continue;
    if (kept.size() + (frame ? 1 : 0) >= limits_.ended_events) break;
    kept.push_front(*it);
  }
  if (frame) {
    auto pos = std::lower_bound(kept.begin(), kept.end(), frame->seq(),
                                [](const Event& e, uint64_t s) { return e->seq() < s; });
    kept.insert(pos, frame);
  }
  events_ = std::move(kept);
  frames_ = frame ? 1 : 0;
}

std::vector<EventLog::Event> EventLog::Read(uint64_t from, size_t max) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Event> out;
  auto it = std::lower_bound(events_.begin(), events_.end(), from,
                             [](const Event& e, uint64_t s) { return e->seq() < s; });
  for (; it != events_.end() && out.size() < max; ++it) out.push_back(*it);
  if (out.empty() && ended_ && !events_.empty() && from >= next_seq_) out.push_back(events_.back());
  return out;
}

uint64_t EventLog::next_seq() const {
  std::lock_guard<std::mutex> lock(mu_);
  return next_seq_;
}

bool EventLog::ended() const {
  std::lock_guard<std::mutex> lock(mu_);
  return ended_;
}

bool EventLog::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

void EventLog::WaitFor(uint64_t from, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || ended_ || next_seq_ > from; });
}

uint64_t EventLog::Subscribe(uint64_t from, std::function<void()> wake) {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_ || ended_ || next_seq_ > from) return 0;
  const uint64_t handle = next_handle_++;
  waiters_[handle] = Waiter{from, std::move(wake)};
  return handle;
}

void EventLog::Unsubscribe(uint64_t handle) {
  std::lock_guard<std::mutex> lock(mu_);
  waiters_.erase(handle);
}

void EventLog::Close() {
  std::unique_lock<std::mutex> lock(mu_);
  closed_ = true;
  cv_.notify_all();
  WakeReady(lock);
}

void EventLog::WakeReady(std::unique_lock<std::mutex>& lock) {
  std::vector<std::function<void()>> ready;
  for (auto it = waiters_.begin(); it != waiters_.end();) {
    if (closed_ || ended_ || next_seq_ > it->second.from) {
      ready.push_back(std::move(it->second.wake));
      it = waiters_.erase(it);
    } else {
      ++it;
    }
  }
  if (ready.empty()) return;
  lock.unlock();
  for (std::function<void()>& wake : ready) {
    if (notifier_ == nullptr) {
      wake();
    } else {
      notifier_->Post(std::move(wake));
    }
  }
  lock.lock();
}

}  // namespace dem
