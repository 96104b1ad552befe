#pragma once
// Who holds atlasd's connection slots, so that a client without a token
// cannot hoard them (issue 20, finding 1). Transport-free bookkeeping: the
// server asks it on every accept and tells it what each connection does.
//
// A connection is *pending* until one of its requests carries a valid token
// (api::Response::authenticated); then it is *authenticated* for good.
// - Every connection takes one of max_connections slots.
// - Pending connections also take one of max_pending slots, and one of the
//   max_pending_per_address slots of their client address. Authenticated
//   connections never count against an address: many rovers behind one NAT
//   or proxy are not a hoarder.
// - A new connection over the per-address cap is refused: the hoarder hurts
//   only itself. A new connection at max_connections or max_pending evicts
//   the oldest pending connection that is not busy (whose request is not
//   being answered right now): "oldest" by when it last began to wait for
//   a request, so a client that keeps asking stays newer than one that
//   keeps still. With nothing to evict it is refused.
// - Behind a trusted proxy the address is the request's forwarded client
//   (client_address.hpp), known only once a header is read: such a
//   connection opens without an address and moves to one per request.

#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace ta::server {

struct SlotLimits {
  std::uint32_t max_connections = 256;
  std::uint32_t max_pending = 128;
  std::uint32_t max_pending_per_address = 32;
};

class ConnectionSlots {
 public:
  using Id = std::uint64_t;
  using Clock = std::chrono::steady_clock;

  enum class Refusal { kNone, kAddress, kFull };

  struct Opened {
    std::optional<Id> id;  // empty when refused
    Refusal refusal = Refusal::kNone;
    std::vector<Id> evicted;  // close these: the new connection took their slots
  };

  explicit ConnectionSlots(SlotLimits limits) : limits_(limits) {}

  // A new pending connection from `address` (empty: a trusted proxy's, whose
  // client is not known yet and which no address cap applies to), waiting
  // for its first request since `now`. Thread-safe, as is everything here.
  Opened open(const std::string& address, Clock::time_point now);

  // The connection sent a valid token: it leaves the pending budget and its
  // address's count, for good. A no-op for an unknown (evicted) id.
  void authenticate(Id id);

  // A trusted proxy's connection now carries a request of `address`: it is
  // counted there (a pending one only). false, and counted where it was,
  // when `address` is at its cap.
  bool moveTo(Id id, const std::string& address);

  // busy: a request of the connection is being answered (it may not be
  // evicted until it is not busy again).
  void setBusy(Id id, bool busy);

  // Not busy, and waiting for its next request since `now` (what "oldest"
  // means for eviction).
  void setWaiting(Id id, Clock::time_point now);

  // The connection is gone; a no-op for an evicted one.
  void close(Id id);

  std::uint32_t live() const;
  std::uint32_t pending() const;
  std::uint32_t pendingFrom(const std::string& address) const;
  const SlotLimits& limits() const { return limits_; }

 private:
  struct Entry {
    std::string address;
    bool pending = true;
    bool busy = false;
    Clock::time_point since;
  };
  void releaseAddress(const Entry& entry);
  std::optional<Id> oldestEvictable() const;

  SlotLimits limits_;
  mutable std::mutex mutex_;
  Id next_id_ = 1;
  std::uint32_t pending_ = 0;
  std::unordered_map<Id, Entry> entries_;
  std::unordered_map<std::string, std::uint32_t> per_address_;  // pending ones only
};

// The keep-alive idle limit when `live` of `max_connections` slots are
// taken: the configured `idle_ms` up to half the slots, then shrinking
// linearly to a tenth of it (at least 100 ms, at most idle_ms) when all are.
std::uint32_t idleTimeoutUnderLoadMs(std::uint32_t idle_ms, std::uint32_t live,
                                     std::uint32_t max_connections);

}  // namespace ta::server
