#pragma once
// What one client has yet to be sent, bounded: the control socket's sessions and the HTTP
// server's event streams share the policy. A full queue drops its oldest droppable item
// (a metrics event); with none to drop, or full for `stuck_after` without one item written,
// the client is not reading at all and must be disconnected. The front item stays while it is
// being written. Not thread-safe (each owner is thread-bound).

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

  OutboundQueue(std::size_t limit, std::chrono::milliseconds stuck_after)
      : limit_(limit), stuck_after_(stuck_after) {}

  // `writing`: the front item is in flight. On overflow nothing was queued.
  Push push(std::shared_ptr<const std::string> item, bool droppable, bool writing,
            Clock::time_point now = Clock::now()) {
    Push result = Push::queued;
    if (items_.size() >= limit_) {
      if (!full_since_) full_since_ = now;
      const bool stuck = stuck_after_.count() > 0 && now - *full_since_ >= stuck_after_;
      auto victim = items_.begin() + (writing ? 1 : 0);
      while (victim != items_.end() && !victim->droppable) ++victim;
      if (victim == items_.end() || stuck) return Push::overflow;
      items_.erase(victim);
      result = Push::dropped_one;
    }
    items_.push_back({std::move(item), droppable});
    return result;
  }

  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }
  const std::shared_ptr<const std::string>& front() const { return items_.front().item; }
  // The front item was written: the client reads, so a full queue is only a slow one.
  void pop_written() {
    items_.pop_front();
    full_since_.reset();
  }
  void clear() { items_.clear(); }

 private:
  struct Item {
    std::shared_ptr<const std::string> item;
    bool droppable = false;
  };
  std::size_t limit_;
  std::chrono::milliseconds stuck_after_;
  std::optional<Clock::time_point> full_since_;  // the queue full, no item written since
  std::deque<Item> items_;
};

}  // namespace coverd::daemon
