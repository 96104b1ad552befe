#pragma once
// Who may call what: the bearer-token check the router runs before a
// handler, and the rover check the push handler runs once it knows the
// scan's rover id. DESIGN.md's roles:
//
//   rover     pushes scans, only for its own rover id: the token's name,
//             up to an optional "@label" (storage/tokens.hpp tokenRoverId)
//   operator  reads
//   admin     reads, DEM, pose edits, deletes, compaction, and may push
//             scans for any rover (re-submitting a rover's scans that came
//             back by another way is an admin's repair, not a rover's)
//
// Tokens never appear in errors or logs: every failure of a presented token
// (missing, malformed, unknown, revoked) answers the same 401 body, and no
// detail quotes the Authorization header or a token-like query value.

#include <optional>
#include <string>
#include <string_view>

#include "handlers.hpp"
#include "ta/api/http.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::api {

// Who may call a route method: anyone (health), any reader (operator,
// admin, or anyone at all when the service allows anonymous reads), any
// reader and a rover for its own records (its scans' status: the handler
// calls mayReadRoverRecord), a rover pushing scans (or an admin), or an
// admin.
enum class Access { kPublic, kRead, kReadOwn, kRover, kAdmin };

// The challenge of every 401 (RFC 6750 section 3).
inline constexpr std::string_view kWwwAuthenticate = "Bearer realm=\"terrain-atlas\"";

// The one 401 detail, for every way a token can fail.
inline constexpr std::string_view kUnauthorizedDetail =
    "this request needs a valid bearer token: Authorization: Bearer <token>";

// The token of an Authorization header value "Bearer <token>": the scheme
// case-insensitive (RFC 9110 section 11.1), one or more spaces, then exactly
// one RFC 6750 b64token and nothing after it. nullopt when the value has any
// other shape (another scheme, no token, two tokens, stray characters).
std::optional<std::string_view> bearerToken(std::string_view authorization);

// kInvalid when a request target (path and query, as sent) carries a
// credential: a parameter named like one (access_token, token, api_key,
// ...; compared case-insensitively after percent-decoding; the error names
// it) or anything shaped like one of our tokens anywhere in the target,
// encoded or not ("target"). The router checks this before anything else
// reads the target, so such a token is never looked up, never echoed in an
// error and never taken as a credential; the detail tells the caller to
// revoke it, since URLs end up in proxy logs and shell histories. 400, not
// 401: the request is malformed whatever the token's worth.
Status refuseCredentialsInTarget(std::string_view target);

// The caller of a request to a route method of `access`. A public route
// is not checked at all (nothing, whatever the headers say). Elsewhere the
// request must carry one Authorization header with a known, unrevoked token
// whose role the route accepts; the one exception is a kRead route when
// options.allow_anonymous_reads is set, which a request without any
// Authorization header passes with no caller, and which any valid token
// passes whatever its role (anyone may read, so a rover may too). A token
// that is sent is always checked: a bad one is never taken as anonymous.
// Errors: kUnauthorized ("authorization", always kUnauthorizedDetail) for a
// missing, repeated, malformed, unknown or revoked token; kForbidden
// ("authorization") naming the roles the route needs; storage errors of the
// lookup (kBusy, kIo) as they are.
Result<std::optional<Caller>> authorize(const Request& request, Access access,
                                        storage::Atlas& atlas, const ServiceOptions& options);

// For the push handler, once it knows the scan's rover id: ok for an admin
// (who may push for any rover) and for a rover token whose name is
// `rover_id` or `rover_id`@LABEL; kForbidden ("rover_id") for another
// rover's scan, ("authorization") for an operator (whom the router already
// stops).
// Precondition: the router let the call through a kRover route, so
// call.caller is set.
Status mayPushFor(const Call& call, std::string_view rover_id);

// For a kReadOwn handler, once it has read a record of rover `rover_id`: ok
// for every caller but a rover token, and for a rover token whose rover id
// (tokenRoverId) is `rover_id`. Another rover's record is `not_found`, the
// handler's own answer for a record that does not exist, so that a rover
// learns nothing of other rovers' scans, not even that they exist.
Status mayReadRoverRecord(const Call& call, std::string_view rover_id, Error not_found);

}  // namespace ta::api
