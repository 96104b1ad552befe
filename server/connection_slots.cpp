#include "connection_slots.hpp"

#include <algorithm>
#include <cmath>

namespace ta::server {

ConnectionSlots::Opened ConnectionSlots::open(const std::string& address, Clock::time_point now) {
  std::lock_guard lock(mutex_);
  Opened out;
  if (!address.empty()) {
    const auto it = per_address_.find(address);
    if (it != per_address_.end() && it->second >= limits_.max_pending_per_address) {
      out.refusal = Refusal::kAddress;
      return out;
    }
  }
  while (entries_.size() >= limits_.max_connections || pending_ >= limits_.max_pending) {
    const auto victim = oldestEvictable();
    if (!victim) {
      out.refusal = Refusal::kFull;
      return out;
    }
    const auto it = entries_.find(*victim);
    releaseAddress(it->second);
    entries_.erase(it);
    out.evicted.push_back(*victim);
  }
  const Id id = next_id_++;
  entries_.emplace(id, Entry{address, true, false, now});
  ++pending_;
  if (!address.empty()) ++per_address_[address];
  out.id = id;
  return out;
}

void ConnectionSlots::authenticate(Id id) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it == entries_.end() || !it->second.pending) return;
  releaseAddress(it->second);
  it->second.pending = false;
  it->second.address.clear();
}

bool ConnectionSlots::moveTo(Id id, const std::string& address) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it == entries_.end() || !it->second.pending || it->second.address == address) return true;
  if (!address.empty()) {
    const auto count = per_address_.find(address);
    if (count != per_address_.end() && count->second >= limits_.max_pending_per_address)
      return false;
  }
  // releaseAddress counts the entry out of pending_ too: put it back.
  releaseAddress(it->second);
  ++pending_;
  it->second.address = address;
  if (!address.empty()) ++per_address_[address];
  return true;
}

void ConnectionSlots::setBusy(Id id, bool busy) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it != entries_.end()) it->second.busy = busy;
}

void ConnectionSlots::setWaiting(Id id, Clock::time_point now) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it == entries_.end()) return;
  it->second.busy = false;
  it->second.since = now;
}

void ConnectionSlots::close(Id id) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it == entries_.end()) return;
  releaseAddress(it->second);
  entries_.erase(it);
}

std::uint32_t ConnectionSlots::live() const {
  std::lock_guard lock(mutex_);
  return static_cast<std::uint32_t>(entries_.size());
}

std::uint32_t ConnectionSlots::pending() const {
  std::lock_guard lock(mutex_);
  return pending_;
}

std::uint32_t ConnectionSlots::pendingFrom(const std::string& address) const {
  std::lock_guard lock(mutex_);
  const auto it = per_address_.find(address);
  return it == per_address_.end() ? 0 : it->second;
}

// Counts a pending entry out of pending_ and its address (the caller holds
// the mutex); nothing for an authenticated one.
void ConnectionSlots::releaseAddress(const Entry& entry) {
  if (!entry.pending) return;
  --pending_;
  if (entry.address.empty()) return;
  const auto it = per_address_.find(entry.address);
  if (it != per_address_.end() && --it->second == 0) per_address_.erase(it);
}

// A linear walk: a few hundred entries at most, once per accept at the cap.
std::optional<ConnectionSlots::Id> ConnectionSlots::oldestEvictable() const {
  std::optional<Id> best;
  Clock::time_point best_since{};
  for (const auto& [id, e] : entries_) {
    if (!e.pending || e.busy) continue;
    if (!best || e.since < best_since || (e.since == best_since && id < *best)) {
      best = id;
      best_since = e.since;
    }
  }
  return best;
}

std::uint32_t idleTimeoutUnderLoadMs(std::uint32_t idle_ms, std::uint32_t live,
                                     std::uint32_t max_connections) {
  if (max_connections == 0 || 2 * static_cast<std::uint64_t>(live) <= max_connections)
    return idle_ms;
  const double load = std::min(1.0, static_cast<double>(live) / max_connections);  // (0.5, 1]
  const double share = 1.0 - 1.8 * (load - 0.5);                                   // 1 -> 0.1
  const auto shrunk = static_cast<std::uint32_t>(std::lround(idle_ms * share));
  return std::min(idle_ms, std::max<std::uint32_t>(shrunk, 100));
}

}  // namespace ta::server
