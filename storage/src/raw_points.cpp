#include "raw_points.hpp"

#include <zstd.h>

#include <bit>
#include <cstdint>
#include <cstring>

namespace ta::storage {
namespace {

static_assert(std::endian::native == std::endian::little, "the stored layouts are little-endian");

constexpr char kMagic[4] = {'T', 'A', 'P', '1'};
constexpr std::size_t kHeader = 16;

std::uint64_t pointCount(std::string_view packed) {
  std::uint64_t count = 0;
  std::memcpy(&count, packed.data() + 8, 8);
  return count;
}

Status checkHeader(std::string_view packed, const std::string& where) {
  if (packed.size() < kHeader || std::memcmp(packed.data(), kMagic, 4) != 0) {
    return Error::corrupt(where, "raw points are not in the ta-points-1 layout");
  }
  std::uint32_t flags = 0;
  std::memcpy(&flags, packed.data() + 4, 4);
  const std::uint64_t count = pointCount(packed);
  const std::uint64_t per_point = (flags & 1u) ? 16 : 12;
  if (flags > 1u || count > (packed.size() - kHeader) / per_point ||
      kHeader + count * per_point != packed.size()) {
    return Error::corrupt(where, "raw points header does not match their size");
  }
  return {};
}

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
  TA_RETURN_IF_ERROR(checkHeader(packed, where));
  std::uint32_t flags = 0;
  std::memcpy(&flags, packed.data() + 4, 4);
  const std::uint64_t count = pointCount(packed);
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

Result<std::string> compressPoints(std::string_view packed) {
  if (packed.size() < kHeader)
    return Error::internal("raw points", "packed points shorter than their header");
  const std::size_t n = pointCount(packed);
  std::string shuffled(packed.size(), '\0');
  std::memcpy(shuffled.data(), packed.data(), kHeader);
  if (n > 0) {
    const std::size_t per_point = (packed.size() - kHeader) / 4 / n;  // 3, or 4 with intensity
    const char* in = packed.data() + kHeader;
    char* out = shuffled.data() + kHeader;
    for (std::size_t c = 0; c < per_point; ++c) {
      // xyz are interleaved per point; intensity (c == 3) is its own array.
      for (std::size_t b = 0; b < 4; ++b) {
        for (std::size_t i = 0; i < n; ++i) {
          const std::size_t word = c < 3 ? i * 3 + c : 3 * n + i;
          *out++ = in[word * 4 + b];
        }
      }
    }
  }
  std::string frame(ZSTD_compressBound(shuffled.size()), '\0');
  const std::size_t size =
      ZSTD_compress(frame.data(), frame.size(), shuffled.data(), shuffled.size(), 3);
  if (ZSTD_isError(size)) return Error::internal("zstd", ZSTD_getErrorName(size));
  frame.resize(size);
  return frame;
}

Result<std::string> decompressPoints(std::string_view frame, std::size_t max_bytes,
                                     const std::string& where) {
  const unsigned long long size = ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN) {
    return Error::corrupt(where, "raw points are not a zstd frame of known size");
  }
  if (size > max_bytes)
    return Error::corrupt(where, "zstd frame claims " + std::to_string(size) + " bytes");
  std::string shuffled(size, '\0');
  const std::size_t n_out =
      ZSTD_decompress(shuffled.data(), shuffled.size(), frame.data(), frame.size());
  if (ZSTD_isError(n_out) || n_out != size) {
    return Error::corrupt(
        where,
        std::string("zstd: ") + (ZSTD_isError(n_out) ? ZSTD_getErrorName(n_out) : "short frame"));
  }
  // The header is stored as is: check it describes the bytes before using it.
  TA_RETURN_IF_ERROR(checkHeader(shuffled, where));
  const std::size_t n = pointCount(shuffled);
  std::string packed(shuffled.size(), '\0');
  std::memcpy(packed.data(), shuffled.data(), kHeader);
  if (n > 0) {
    const std::size_t per_point = (shuffled.size() - kHeader) / 4 / n;
    const char* in = shuffled.data() + kHeader;
    char* out = packed.data() + kHeader;
    for (std::size_t c = 0; c < per_point; ++c) {
      for (std::size_t b = 0; b < 4; ++b) {
        for (std::size_t i = 0; i < n; ++i) {
          const std::size_t word = c < 3 ? i * 3 + c : 3 * n + i;
          out[word * 4 + b] = *in++;
        }
      }
    }
  }
  return packed;
}

}  // namespace ta::storage
