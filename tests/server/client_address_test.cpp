// Whom a request is counted against: the TCP peer, or behind a trusted
// proxy the client it forwards for.
#include "client_address.hpp"

#include <catch2/catch.hpp>

namespace {

using ta::server::clientAddress;
using ta::server::parseCidr;

std::vector<ta::server::Cidr> proxyNetworks(std::initializer_list<const char*> texts) {
  std::vector<ta::server::Cidr> out;
  for (const char* t : texts) {
    auto c = parseCidr(t);
    REQUIRE(c.ok());
    out.push_back(*c);
  }
  return out;
}

}  // namespace

TEST_CASE("a CIDR is ADDRESS or ADDRESS/BITS within its family's width") {
  CHECK(parseCidr("10.0.0.0/8").ok());
  CHECK(parseCidr("127.0.0.1").ok());
  CHECK(parseCidr("fd00::/8").ok());
  CHECK(parseCidr("::1").ok());
  for (const char* bad : {"10.0.0.0/33", "fd00::/129", "10.0.0.0/", "10.0.0.0/x", "nonsense",
                          "10.0.0/8", "", "10.0.0.0/-1", "10.0.0.0/8 "}) {
    INFO(bad);
    const auto c = parseCidr(bad);
    REQUIRE_FALSE(c.ok());
    CHECK(c.error().where == "trusted_proxy");
  }
}

TEST_CASE("an address is in a network by its prefix bits, IPv4-mapped IPv6 as IPv4") {
  const auto nets = proxyNetworks({"10.1.0.0/16", "fd00::/8", "192.0.2.7"});
  CHECK(ta::server::inNetworks("10.1.200.3", nets));
  CHECK_FALSE(ta::server::inNetworks("10.2.0.1", nets));
  CHECK(ta::server::inNetworks("::ffff:10.1.0.9", nets));
  CHECK(ta::server::inNetworks("fd12::1", nets));
  CHECK_FALSE(ta::server::inNetworks("fe80::1", nets));
  CHECK(ta::server::inNetworks("192.0.2.7", nets));
  CHECK_FALSE(ta::server::inNetworks("192.0.2.8", nets));
  CHECK_FALSE(ta::server::inNetworks("unknown", nets));
  CHECK(ta::server::inNetworks("1.2.3.4", proxyNetworks({"0.0.0.0/0"})));
}

TEST_CASE("the forwarding fields of an untrusted peer are ignored") {
  CHECK(clientAddress("198.51.100.9", {"for=192.0.2.1"}, {"192.0.2.2"},
                      proxyNetworks({"10.0.0.0/8"})) == "198.51.100.9");
  CHECK(clientAddress("::ffff:198.51.100.9", {}, {}, {}) == "198.51.100.9");
}

TEST_CASE("behind a trusted proxy the client is the nearest untrusted hop") {
  const auto proxies = proxyNetworks({"10.0.0.0/8"});
  CHECK(clientAddress("10.0.0.5", {}, {"192.0.2.1"}, proxies) == "192.0.2.1");
  // A client that writes its own X-Forwarded-For gets it prepended, not believed.
  CHECK(clientAddress("10.0.0.5", {}, {"6.6.6.6, 192.0.2.1"}, proxies) == "192.0.2.1");
  CHECK(clientAddress("10.0.0.5", {}, {"192.0.2.1, 10.0.0.9"}, proxies) == "192.0.2.1");
  CHECK(clientAddress("10.0.0.5", {}, {"6.6.6.6", "192.0.2.1"}, proxies) == "192.0.2.1");
  // No field: the proxy itself.
  CHECK(clientAddress("10.0.0.5", {}, {}, proxies) == "10.0.0.5");
}

TEST_CASE("Forwarded wins over X-Forwarded-For and its for= values are normalised") {
  const auto proxies = proxyNetworks({"10.0.0.0/8"});
  CHECK(clientAddress("10.0.0.5", {"for=192.0.2.60;proto=http;by=10.0.0.5"}, {"6.6.6.6"},
                      proxies) == "192.0.2.60");
  CHECK(clientAddress("10.0.0.5", {R"(for="[2001:db8:cafe::17]:4711")"}, {}, proxies) ==
        "2001:db8:cafe::17");
  CHECK(clientAddress("10.0.0.5", {R"(For="192.0.2.43:47011", for=10.0.0.7)"}, {}, proxies) ==
        "192.0.2.43");
  CHECK(clientAddress("10.0.0.5", {"for=unknown"}, {}, proxies) == "unknown");
  CHECK(clientAddress("10.0.0.5", {"for=_hidden"}, {}, proxies) == "_hidden");
}

TEST_CASE("the per-address cap counts IPv4 addresses one by one and IPv6 ones by their /64") {
  using ta::server::capKey;
  CHECK(capKey("192.0.2.1") == "192.0.2.1");
  CHECK(capKey("2001:db8:1:2:aaaa::1") == "2001:db8:1:2::/64");
  CHECK(capKey("2001:db8:1:2:bbbb:cccc:dddd:eeee") == "2001:db8:1:2::/64");
  CHECK(capKey("2001:db8:1:3::1") == "2001:db8:1:3::/64");
  CHECK(capKey("unknown") == "unknown");
}
