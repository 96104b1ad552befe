#pragma once
// What the fuzzers share: the input as a string_view, and a check that
// reports a broken promise as a finding (abort, so libFuzzer saves the input)
// whether or not asserts are compiled in.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::fuzz {

inline std::string_view bytesOf(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
  std::abort();
}

}  // namespace ta::fuzz

// TA_FUZZ_CHECK(cond): a promise of the code under test; a finding when false.
#define TA_FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::ta::fuzz::fail(#cond, __FILE__, __LINE__))
// An error must say where it happened (house style: field-named errors).
#define TA_FUZZ_CHECK_NAMED(result) TA_FUZZ_CHECK(!(result).error().where.empty())
