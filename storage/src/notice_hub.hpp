#pragma once
// The listeners of one Atlas's committed notices within this process
// (change_feed.hpp): what a SQLite writer connection tells after each
// commit. Private to storage.

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace ta::storage {

class NoticeHub {
 public:
  using Listener = std::function<void(std::string_view notice)>;

  // An id for unsubscribe.
  std::uint64_t subscribe(Listener listener) {
    std::lock_guard lock(mu_);
    listeners_.emplace(++last_id_, std::move(listener));
    return last_id_;
  }
  // Once it returns, the listener is not running and is never called again.
  void unsubscribe(std::uint64_t id) {
    std::lock_guard lock(mu_);
    listeners_.erase(id);
  }
  // Calls every listener with every notice, on the caller's thread.
  void publish(const std::vector<std::string>& notices) {
    std::lock_guard lock(mu_);
    for (const auto& [id, listener] : listeners_) {
      for (const auto& n : notices) listener(n);
    }
  }

 private:
  std::mutex mu_;
  std::map<std::uint64_t, Listener> listeners_;
  std::uint64_t last_id_ = 0;
};

}  // namespace ta::storage
