#pragma once
// Little-endian binary output for the PLY writers (mesh.cpp, merge.cpp).

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

namespace ta::formats {

// Appends `value`'s bytes to `out`, least significant first, on any host.
template <typename T>
void appendLe(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

}  // namespace ta::formats
