#include "auth.hpp"

#include <array>
#include <cassert>

#include "query.hpp"
#include "ta/storage/records.hpp"
#include "ta/storage/tokens.hpp"

namespace ta::api {
namespace {

bool equalsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && asciiLower(a) == asciiLower(b);
}

// RFC 6750 b64token: 1*( ALPHA / DIGIT / "-" / "." / "_" / "~" / "+" / "/" ) *"="
bool isB64Token(std::string_view text) {
  std::size_t i = 0;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '.' || c == '_' || c == '~' || c == '+' || c == '/';
    if (!ok) break;
  }
  if (i == 0) return false;
  for (; i < text.size(); ++i) {
    if (text[i] != '=') return false;
  }
  return true;
}

// Parameter names that clients and libraries use for credentials in URLs.
constexpr std::array<std::string_view, 9> kCredentialNames = {
    "access_token", "token", "bearer",   "api_key",       "apikey",
    "api-key",      "auth",  "id_token", "authorization",
};

// Every valid "%hh" decoded, anything else kept: what a credential check
// must see even in a target the query parser will refuse later (its error
// would quote the text).
std::string lenientDecode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() && hexValue(text[i + 1]) >= 0 &&
        hexValue(text[i + 2]) >= 0) {
      out.push_back(static_cast<char>(hexValue(text[i + 1]) * 16 + hexValue(text[i + 2])));
      i += 2;
    } else {
      out.push_back(text[i]);
    }
  }
  return out;
}

Error unauthorized() {
  return Error::unauthorized("authorization", std::string(kUnauthorizedDetail));
}

Error forbidden(const Request& request, const Caller& caller, std::string_view needed) {
  const std::string_view target = request.target;
  const std::string path(target.substr(0, target.find('?')));
  const std::string role(storage::roleName(caller.role));
  const bool vowel =
      !role.empty() && std::string_view("aeiou").find(role[0]) != std::string_view::npos;
  return Error::forbidden("authorization", request.method + " " + quoteInput(path) + " needs " +
                                               std::string(needed) + " token; '" + caller.name +
                                               "' is " + (vowel ? "an " : "a ") + role + " token");
}

}  // namespace

std::optional<std::string_view> bearerToken(std::string_view authorization) {
  constexpr std::string_view kScheme = "bearer";
  if (authorization.size() <= kScheme.size() ||
      !equalsIgnoreCase(authorization.substr(0, kScheme.size()), kScheme)) {
    return std::nullopt;
  }
  std::string_view rest = authorization.substr(kScheme.size());
  if (rest.front() != ' ') return std::nullopt;  // "Bearerx..." is another scheme
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  // The transport trims the value's outer whitespace already; a plain
  // caller might not.
  while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t')) rest.remove_suffix(1);
  if (!isB64Token(rest)) return std::nullopt;
  return rest;
}

Status refuseCredentialsInTarget(std::string_view target) {
  constexpr std::string_view kAdvice =
      "credentials are never accepted in the URL (URLs end up in logs and histories): send the "
      "token as "
      "\"Authorization: Bearer <token>\", and revoke this one (atlas token revoke): it may have "
      "been recorded";
  const auto q = target.find('?');
  const std::string_view query =
      q == std::string_view::npos ? std::string_view{} : target.substr(q + 1);
  std::size_t start = 0;
  while (start < query.size()) {
    auto end = query.find('&', start);
    if (end == std::string_view::npos) end = query.size();
    const std::string_view piece = query.substr(start, end - start);
    start = end + 1;
    const std::string name = lenientDecode(piece.substr(0, piece.find('=')));
    for (const auto known : kCredentialNames) {
      if (equalsIgnoreCase(name, known)) return Error::invalid(name, std::string(kAdvice));
    }
  }
  // Percent-decoded as well, so "ta%5F..." is no way around it.
  if (storage::containsToken(target) || storage::containsToken(lenientDecode(target))) {
    return Error::invalid("target", std::string(kAdvice));
  }
  return {};
}

Result<std::optional<Caller>> authorize(const Request& request, Access access,
                                        storage::Atlas& atlas, const ServiceOptions& options) {
  if (access == Access::kPublic) return std::optional<Caller>();
  const bool anyone_reads =
      (access == Access::kRead || access == Access::kReadOwn) && options.allow_anonymous_reads;

  std::size_t headers = 0;
  std::string_view authorization;
  for (const auto& [name, value] : request.headers) {
    if (name == "authorization") {
      ++headers;
      authorization = value;
    }
  }
  if (headers == 0 && anyone_reads) return std::optional<Caller>();
  if (headers != 1) return unauthorized();
  const auto token = bearerToken(authorization);
  // A token of another shape was not made by `atlas token create`: refused
  // without a lookup, with the same answer as an unknown one.
  if (!token || !storage::looksLikeToken(*token)) return unauthorized();

  const storage::Sha256Digest digest = storage::tokenDigest(*token);
  TA_ASSIGN_OR_RETURN(const auto found, atlas.findToken(digest));
  // SQLite found the row through its index, in a time that depends on the
  // digest; that tells an attacker about digests only, and SHA-256 is one
  // way, so nothing about a token. The constant-time comparison after it is
  // the check itself, kept even though the lookup matched exactly.
  if (!found || !storage::digestsEqual(found->token_sha256, digest) || found->revoked_at_ms) {
    return unauthorized();
  }
  Caller caller{found->name, found->role};

  switch (access) {
    case Access::kPublic:
      break;
    case Access::kRead:
      if (caller.role == storage::Role::kRover && !anyone_reads) {
        return forbidden(request, caller, "an operator or admin");
      }
      break;
    case Access::kReadOwn:
      break;  // every role; a rover's reach is the handler's (mayReadRoverRecord)
    case Access::kRover:
      if (caller.role == storage::Role::kOperator)
        return forbidden(request, caller, "a rover or admin");
      break;
    case Access::kAdmin:
      if (caller.role != storage::Role::kAdmin) return forbidden(request, caller, "an admin");
      break;
  }
  return std::optional<Caller>(std::move(caller));
}

Status mayPushFor(const Call& call, std::string_view rover_id) {
  assert(call.caller && "mayPushFor on a route the router did not check");
  if (!call.caller) return unauthorized();
  if (call.caller->role == storage::Role::kAdmin) return {};
  if (call.caller->role != storage::Role::kRover) {
    return Error::forbidden("authorization", "an operator token may not push scans");
  }
  const std::string_view own = storage::tokenRoverId(call.caller->name);
  if (own == rover_id) return {};
  return Error::forbidden("rover_id", "the token '" + call.caller->name +
                                          "' may push scans only for rover '" + std::string(own) +
                                          "', not " + quoteInput(rover_id));
}

Status mayReadRoverRecord(const Call& call, std::string_view rover_id, Error not_found) {
  if (!call.caller || call.caller->role != storage::Role::kRover) return {};
  if (storage::tokenRoverId(call.caller->name) == rover_id) return {};
  return not_found;
}

}  // namespace ta::api
