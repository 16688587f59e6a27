#pragma once
// What one client has yet to be sent, bounded in items and in bytes: the control socket's
// sessions and the HTTP server's event streams share the policy. A full queue drops its oldest
// droppable items (metrics events) until the new one fits; with none left to drop, or full for
// `stuck_after` without one item written, the client is not reading at all and must be
// disconnected. The front item stays while it is being written; an item alone in the queue is
// taken whatever its size. Not thread-safe (each owner is thread-bound).

#include <chrono>
#include <cstddef>
#include <deque>
#include <memory>
#include <optional>
#include <string>

namespace coverd::daemon {

class OutboundQueue {
 public:
  using Clock = std::chrono::steady_clock;
  enum class Push { queued, dropped_one, overflow };

  // 4 MiB: 64 answers of the longest line the control socket sends (a map).
  static constexpr std::size_t kDefaultByteLimit = std::size_t{4} << 20;

  OutboundQueue(std::size_t limit, std::chrono::milliseconds stuck_after,
                std::size_t byte_limit = kDefaultByteLimit)
      : limit_(limit), byte_limit_(byte_limit), stuck_after_(stuck_after) {}

  // `writing`: the front item is in flight. On overflow nothing new was queued (droppable
  // items may have gone: the client is to be disconnected anyway).
  Push push(std::shared_ptr<const std::string> item, bool droppable, bool writing,
            Clock::time_point now = Clock::now()) {
    dropped_ = 0;
    const auto full = [&] {
      return items_.size() >= limit_ || (!items_.empty() && bytes_ + item->size() > byte_limit_);
    };
    if (full()) {
      if (!full_since_) full_since_ = now;
      if (stuck_after_.count() > 0 && now - *full_since_ >= stuck_after_) return Push::overflow;
    }
    while (full()) {
      auto victim = items_.begin() + (writing ? 1 : 0);
      while (victim != items_.end() && !victim->droppable) ++victim;
      if (victim == items_.end()) return Push::overflow;
      bytes_ -= victim->item->size();
      items_.erase(victim);
      ++dropped_;
    }
    bytes_ += item->size();
    items_.push_back({std::move(item), droppable});
    return dropped_ > 0 ? Push::dropped_one : Push::queued;
  }

  // How many items the last push() dropped to make room.
  std::size_t dropped_by_last_push() const { return dropped_; }
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }
  std::size_t bytes() const { return bytes_; }
  const std::shared_ptr<const std::string>& front() const { return items_.front().item; }
  // The front item was written: the client reads, so a full queue is only a slow one.
  void pop_written() {
    bytes_ -= items_.front().item->size();
    items_.pop_front();
    full_since_.reset();
  }
  void clear() {
    items_.clear();
    bytes_ = 0;
  }

 private:
  struct Item {
    std::shared_ptr<const std::string> item;
    bool droppable = false;
  };
  std::size_t limit_;
  std::size_t byte_limit_;
  std::chrono::milliseconds stuck_after_;
  std::size_t bytes_ = 0;                        // of the items queued
  std::size_t dropped_ = 0;                      // by the last push()
  std::optional<Clock::time_point> full_since_;  // the queue full, no item written since
  std::deque<Item> items_;
};

}  // namespace coverd::daemon
