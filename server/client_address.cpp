#include "client_address.hpp"

#include <algorithm>
#include <boost/asio/ip/address.hpp>
#include <charconv>
#include <optional>

namespace ta::server {
namespace {

namespace ip = boost::asio::ip;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> splitOn(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  while (true) {
    const auto at = s.find(sep);
    out.push_back(trim(s.substr(0, at)));
    if (at == std::string_view::npos) break;
    s.remove_prefix(at + 1);
  }
  return out;
}

// The address, IPv4-mapped IPv6 as IPv4; nullopt for anything else.
std::optional<ip::address> addressOf(std::string_view text) {
  boost::system::error_code ec;
  auto a = ip::make_address(std::string(text), ec);
  if (ec) return std::nullopt;
  if (a.is_v6() && a.to_v6().is_v4_mapped()) a = ip::make_address_v4(ip::v4_mapped, a.to_v6());
  return a;
}

bool inNetwork(const ip::address& a, const Cidr& net) {
  if (a.is_v4() != net.v4) return false;
  std::array<std::uint8_t, 16> bytes{};
  if (a.is_v4()) {
    const auto b = a.to_v4().to_bytes();
    std::copy(b.begin(), b.end(), bytes.begin());
  } else {
    bytes = a.to_v6().to_bytes();
  }
  int bits = net.prefix_bits;
  for (std::size_t i = 0; bits > 0; ++i, bits -= 8) {
    const std::uint8_t mask = bits >= 8 ? 0xff : static_cast<std::uint8_t>(0xff << (8 - bits));
    if ((bytes[i] & mask) != (net.bytes[i] & mask)) return false;
  }
  return true;
}

// A Forwarded "for" value or an X-Forwarded-For element as a plain
// address: quotes, brackets and a port taken off ("[2001:db8::1]:4711",
// "192.0.2.43:47011"); names that are not addresses kept as they are.
std::string hopName(std::string_view value) {
  value = trim(value);
  if (value.size() >= 2 && value.front() == '"' && value.back() == '"')
    value = value.substr(1, value.size() - 2);
  if (!value.empty() && value.front() == '[') {
    const auto close = value.find(']');
    if (close != std::string_view::npos) value = value.substr(1, close - 1);
  } else if (value.find(':') == value.rfind(':') && value.find(':') != std::string_view::npos) {
    value = value.substr(0, value.find(':'));  // one colon: IPv4 (or a name) and a port
  }
  if (const auto a = addressOf(value)) return a->to_string();
  return std::string(value.substr(0, 64));
}

}  // namespace

Result<Cidr> parseCidr(std::string_view text) {
  const auto slash = text.find('/');
  const auto a = addressOf(text.substr(0, slash));
  if (!a) {
    return Error::invalid("trusted_proxy", "not an address or ADDRESS/BITS: '" +
                                               std::string(text.substr(0, 64)) + "'");
  }
  Cidr net;
  net.v4 = a->is_v4();
  if (net.v4) {
    const auto b = a->to_v4().to_bytes();
    std::copy(b.begin(), b.end(), net.bytes.begin());
  } else {
    net.bytes = a->to_v6().to_bytes();
  }
  const int width = net.v4 ? 32 : 128;
  net.prefix_bits = width;
  if (slash != std::string_view::npos) {
    const std::string_view bits = text.substr(slash + 1);
    int value = -1;
    const auto [end, ec] = std::from_chars(bits.data(), bits.data() + bits.size(), value);
    if (ec != std::errc() || end != bits.data() + bits.size() || bits.empty() || value < 0 ||
        value > width) {
      return Error::invalid("trusted_proxy", "prefix of '" + std::string(text.substr(0, 64)) +
                                                 "' is not 0.." + std::to_string(width));
    }
    net.prefix_bits = value;
  }
  return net;
}

bool inNetworks(std::string_view text, const std::vector<Cidr>& networks) {
  const auto a = addressOf(text);
  if (!a) return false;
  for (const auto& net : networks) {
    if (inNetwork(*a, net)) return true;
  }
  return false;
}

std::string capKey(const std::string& address) {
  const auto a = addressOf(address);
  if (!a || a->is_v4()) return a ? a->to_string() : address;
  auto bytes = a->to_v6().to_bytes();
  std::fill(bytes.begin() + 8, bytes.end(), std::uint8_t{0});
  return ip::address_v6(bytes).to_string() + "/64";
}

std::string clientAddress(std::string_view peer, const std::vector<std::string>& forwarded,
                          const std::vector<std::string>& x_forwarded_for,
                          const std::vector<Cidr>& trusted) {
  const std::string peer_name = hopName(peer);
  if (!inNetworks(peer_name, trusted)) return peer_name;
  std::vector<std::string> hops;  // farthest first
  if (!forwarded.empty()) {
    for (const auto& field : forwarded) {
      for (const auto element : splitOn(field, ',')) {
        for (const auto pair : splitOn(element, ';')) {
          const auto eq = pair.find('=');
          if (eq == std::string_view::npos) continue;
          std::string name(trim(pair.substr(0, eq)));
          for (char& c : name) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
          if (name == "for") hops.push_back(hopName(pair.substr(eq + 1)));
        }
      }
    }
  } else {
    for (const auto& field : x_forwarded_for) {
      for (const auto element : splitOn(field, ',')) {
        if (!element.empty()) hops.push_back(hopName(element));
      }
    }
  }
  for (auto it = hops.rbegin(); it != hops.rend(); ++it) {
    if (!inNetworks(*it, trusted)) return *it;
  }
  // Every hop is trusted: the farthest one is the client.
  return hops.empty() ? peer_name : hops.front();
}

}  // namespace ta::server
