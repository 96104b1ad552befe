#include "raw_points.hpp"

#include <bit>
#include <cstdint>
#include <cstring>

#include <zstd.h>

namespace ta::storage {
namespace {

static_assert(std::endian::native == std::endian::little, "the stored layouts are little-endian");

constexpr char kMagic[4] = {'T', 'A', 'P', '1'};
constexpr std::size_t kHeader = 16;

}  // namespace

std::string packPoints(const PointCloud& cloud) {
  const std::uint32_t flags = cloud.hasIntensity() ? 1u : 0u;
  const std::uint64_t count = cloud.size();
  std::string out(kHeader + count * 12 + (flags ? count * 4 : 0), '\0');
  std::memcpy(out.data(), kMagic, 4);
  std::memcpy(out.data() + 4, &flags, 4);
  std::memcpy(out.data() + 8, &count, 8);
  char* p = out.data() + kHeader;
  for (const auto& v : cloud.points_s) {
    std::memcpy(p, v.data(), 12);
    p += 12;
  }
  if (flags) std::memcpy(p, cloud.intensity.data(), count * 4);
  return out;
}

Result<PointCloud> unpackPoints(std::string_view packed, const std::string& where) {
  if (packed.size() < kHeader || std::memcmp(packed.data(), kMagic, 4) != 0) {
    return Error::corrupt(where, "raw points are not in the ta-points-1 layout");
  }
  std::uint32_t flags = 0;
  std::uint64_t count = 0;
  std::memcpy(&flags, packed.data() + 4, 4);
  std::memcpy(&count, packed.data() + 8, 8);
  const std::uint64_t per_point = (flags & 1u) ? 16 : 12;
  if (flags > 1u || count > (packed.size() - kHeader) / per_point ||
      kHeader + count * per_point != packed.size()) {
    return Error::corrupt(where, "raw points header does not match their size");
  }
  PointCloud cloud;
  cloud.points_s.resize(count);
  const char* p = packed.data() + kHeader;
  for (auto& v : cloud.points_s) {
    std::memcpy(v.data(), p, 12);
    p += 12;
  }
  if (flags & 1u) {
    cloud.intensity.resize(count);
    std::memcpy(cloud.intensity.data(), p, count * 4);
  }
  return cloud;
}

Sha256Digest payloadDigestOf(std::string_view sidecar, std::string_view packed) {
  Sha256 h;
  h.update(sidecar);
  h.update(std::string_view("\0", 1));
  h.update(packed);
  return h.finish();
}

Result<std::string> compressBytes(std::string_view bytes) {
  std::string out(ZSTD_compressBound(bytes.size()), '\0');
  const std::size_t n = ZSTD_compress(out.data(), out.size(), bytes.data(), bytes.size(), 3);
  if (ZSTD_isError(n)) return Error::internal("zstd", ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

Result<std::string> decompressBytes(std::string_view frame, std::size_t max_bytes, const std::string& where) {
  const unsigned long long size = ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN) {
    return Error::corrupt(where, "not a zstd frame of known size");
  }
  if (size > max_bytes) return Error::corrupt(where, "zstd frame claims " + std::to_string(size) + " bytes");
  std::string out(size, '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), frame.data(), frame.size());
  if (ZSTD_isError(n) || n != size) {
    return Error::corrupt(where, std::string("zstd: ") + (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short frame"));
  }
  return out;
}

}  // namespace ta::storage
