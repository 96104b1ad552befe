// The bookkeeping of atlasd's connection slots, without sockets.
#include "connection_slots.hpp"

#include <catch2/catch.hpp>
#include <chrono>

namespace {

using ta::server::ConnectionSlots;
using ta::server::SlotLimits;
using SlotsClock = ConnectionSlots::Clock;

SlotsClock::time_point slotsAt(int ms) {
  return SlotsClock::time_point() + std::chrono::milliseconds(ms);
}

}  // namespace

TEST_CASE("a pending connection over its address's cap is refused and evicts nothing") {
  ConnectionSlots slots(SlotLimits{10, 10, 2});
  REQUIRE(slots.open("10.0.0.1", slotsAt(0)).id);
  REQUIRE(slots.open("10.0.0.1", slotsAt(1)).id);
  const auto third = slots.open("10.0.0.1", slotsAt(2));
  CHECK_FALSE(third.id);
  CHECK(third.refusal == ConnectionSlots::Refusal::kAddress);
  CHECK(third.evicted.empty());
  CHECK(slots.open("10.0.0.2", slotsAt(3)).id);
  CHECK(slots.pendingFrom("10.0.0.1") == 2);
}

TEST_CASE("authenticated connections never count against their address") {
  ConnectionSlots slots(SlotLimits{10, 10, 2});
  const auto a = *slots.open("10.0.0.1", slotsAt(0)).id;
  const auto b = *slots.open("10.0.0.1", slotsAt(1)).id;
  slots.authenticate(a);
  slots.authenticate(b);
  CHECK(slots.pendingFrom("10.0.0.1") == 0);
  CHECK(slots.open("10.0.0.1", slotsAt(2)).id);
  CHECK(slots.open("10.0.0.1", slotsAt(3)).id);
  CHECK_FALSE(slots.open("10.0.0.1", slotsAt(4)).id);
  CHECK(slots.live() == 4);
  CHECK(slots.pending() == 2);
}

TEST_CASE("at the pending budget a new connection evicts the pending one that waited longest") {
  ConnectionSlots slots(SlotLimits{10, 3, 3});
  const auto a = *slots.open("10.0.0.1", slotsAt(0)).id;
  const auto b = *slots.open("10.0.0.2", slotsAt(1)).id;
  const auto c = *slots.open("10.0.0.3", slotsAt(2)).id;
  slots.setWaiting(a, slotsAt(5));  // a was answered and waits again: newer than b
  const auto d = slots.open("10.0.0.4", slotsAt(6));
  REQUIRE(d.id);
  REQUIRE(d.evicted.size() == 1);
  CHECK(d.evicted[0] == b);
  CHECK(slots.pending() == 3);
  CHECK(slots.pendingFrom("10.0.0.2") == 0);
  slots.close(b);  // the evicted one's own close is a no-op
  CHECK(slots.live() == 3);
  (void)c;
}

TEST_CASE("a busy connection and an authenticated one are never evicted") {
  ConnectionSlots slots(SlotLimits{3, 3, 3});
  const auto a = *slots.open("10.0.0.1", slotsAt(0)).id;
  const auto b = *slots.open("10.0.0.2", slotsAt(1)).id;
  const auto c = *slots.open("10.0.0.3", slotsAt(2)).id;
  slots.setBusy(a, true);
  slots.authenticate(b);
  const auto d = slots.open("10.0.0.4", slotsAt(3));
  REQUIRE(d.id);
  REQUIRE(d.evicted.size() == 1);
  CHECK(d.evicted[0] == c);
  // Now a is busy, b authenticated and d new: d goes next.
  const auto e = slots.open("10.0.0.5", slotsAt(4));
  REQUIRE(e.evicted.size() == 1);
  CHECK(e.evicted[0] == *d.id);
  slots.setBusy(*e.id, true);
  const auto f = slots.open("10.0.0.6", slotsAt(5));
  CHECK_FALSE(f.id);
  CHECK(f.refusal == ConnectionSlots::Refusal::kFull);
}

TEST_CASE("a trusted proxy's connection is counted by the client each request names") {
  ConnectionSlots slots(SlotLimits{10, 10, 1});
  const auto a = *slots.open("", slotsAt(0)).id;
  const auto b = *slots.open("", slotsAt(1)).id;
  CHECK(slots.moveTo(a, "192.0.2.1"));
  CHECK(slots.pendingFrom("192.0.2.1") == 1);
  CHECK_FALSE(slots.moveTo(b, "192.0.2.1"));
  CHECK(slots.moveTo(b, "192.0.2.2"));
  CHECK(slots.moveTo(a, "192.0.2.3"));
  CHECK(slots.pendingFrom("192.0.2.1") == 0);
  CHECK(slots.pending() == 2);
}

TEST_CASE("keep-alive idle time shrinks once more than half the slots are taken") {
  using ta::server::idleTimeoutUnderLoadMs;
  CHECK(idleTimeoutUnderLoadMs(30000, 0, 256) == 30000);
  CHECK(idleTimeoutUnderLoadMs(30000, 128, 256) == 30000);
  const auto three_quarters = idleTimeoutUnderLoadMs(30000, 192, 256);
  CHECK(three_quarters < 30000);
  CHECK(three_quarters > 3000);
  CHECK(idleTimeoutUnderLoadMs(30000, 256, 256) == 3000);
  CHECK(idleTimeoutUnderLoadMs(30000, 400, 256) == 3000);
  CHECK(idleTimeoutUnderLoadMs(500, 256, 256) == 100);
  CHECK(idleTimeoutUnderLoadMs(50, 256, 256) == 50);
}
