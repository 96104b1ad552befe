#pragma once
// The client a request comes from, for the per-address connection cap
// (connection_slots.hpp): the TCP peer, or behind a proxy atlasd is told to
// trust (`--trusted-proxy CIDR`), the client that proxy names in Forwarded
// (RFC 7239) or X-Forwarded-For.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::server {

// An IPv4 or IPv6 network: "10.0.0.0/8", "fd00::/8"; a bare address is
// the network of that one address.
struct Cidr {
  std::array<std::uint8_t, 16> bytes{};  // IPv4 in the first four
  bool v4 = true;
  int prefix_bits = 32;
};

// kInvalid ("trusted_proxy") unless `text` is ADDRESS or ADDRESS/BITS with
// BITS within the family's width.
Result<Cidr> parseCidr(std::string_view text);

// Whether the address `text` (IPv4, IPv6, or IPv4-mapped IPv6, which counts
// as its IPv4) lies in one of `networks`; false for anything not an address.
bool inNetworks(std::string_view text, const std::vector<Cidr>& networks);

// The client address to count a request against. `peer` is the TCP peer's
// address; `forwarded` the values of the Forwarded fields and
// `x_forwarded_for` those of X-Forwarded-For, in order (Forwarded wins when
// both are present: it is the standard one). Unless `peer` is in `trusted`,
// the peer itself: the fields are anyone's to write. Otherwise the chain of
// hops (the fields' addresses, then the peer) is walked from the nearest
// hop back, past every trusted one; the first untrusted hop is the client
// (what a client writes at the far end of the chain is never believed). An
// obfuscated or "unknown" hop (RFC 7239 section 6) is a client of its own
// name. Addresses come out normalised (no port, no brackets, IPv4-mapped as
// IPv4) and at most 64 characters long.
std::string clientAddress(std::string_view peer, const std::vector<std::string>& forwarded,
                          const std::vector<std::string>& x_forwarded_for,
                          const std::vector<Cidr>& trusted);

// The key a client address is counted under by the per-address cap: an IPv4
// address itself, an IPv6 address its /64 ("2001:db8:1:2::/64"; a site's
// hosts are free to take any address of their /64, so one host could
// otherwise be 2^64 clients); anything else (an obfuscated Forwarded name)
// as it is.
std::string capKey(const std::string& address);

}  // namespace ta::server
