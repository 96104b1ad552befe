#pragma once
// The one table from an ErrorCode to a process exit code, shared by `atlas`
// (tools/) and atlasd (server/): neither may depend on the other, and both
// must answer a corrupt atlas the same way. README "Exit codes" documents it.

#include "ta/core/result.hpp"

namespace ta {

// 0 success; 1 the work failed (a reason was printed); 2 bad usage or bad
// input (invalid, unsupported, too large, unprocessable); 3 not found; 4 corrupt data; 5 I/O.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitNotFound = 3;
inline constexpr int kExitCorrupt = 4;
inline constexpr int kExitIo = 5;

// The exit code a program reports an error of `code` with: kExitUsage for
// kInvalid, kUnsupported, kTooLarge and kUnprocessable, kExitNotFound, kExitCorrupt and kExitIo
// for their codes, kExitFailed for every other (busy, conflict, internal, ...).
int exitCodeFor(ErrorCode code);

}  // namespace ta
