#pragma once
// Whether this build runs under AddressSanitizer (make test SANITIZE=1),
// for tests that scale their workload to it: every step runs there too,
// on less data.

namespace ta::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace ta::test
