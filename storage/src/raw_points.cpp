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
constexpr std::uint32_t kIntensity = 1u;
constexpr std::uint32_t kColour8 = 2u;
constexpr std::uint32_t kColour16 = 4u;

std::uint64_t pointCount(std::string_view packed) {
  std::uint64_t count = 0;
  std::memcpy(&count, packed.data() + 8, 8);
  return count;
}

std::uint32_t flagsOf(std::string_view packed) {
  std::uint32_t flags = 0;
  std::memcpy(&flags, packed.data() + 4, 4);
  return flags;
}

// Bytes a point takes under `flags`: xyz, then intensity, then colour.
std::uint64_t bytesPerPoint(std::uint32_t flags) {
  return 12 + ((flags & kIntensity) ? 4 : 0) + ((flags & kColour8) ? 3 : 0) +
         ((flags & kColour16) ? 6 : 0);
}

Status checkHeader(std::string_view packed, const std::string& where) {
  if (packed.size() < kHeader || std::memcmp(packed.data(), kMagic, 4) != 0) {
    return Error::corrupt(where, "raw points are not in the ta-points-1 layout");
  }
  const std::uint32_t flags = flagsOf(packed);
  const std::uint64_t count = pointCount(packed);
  if (flags > (kIntensity | kColour8 | kColour16) || ((flags & kColour8) && (flags & kColour16))) {
    return Error::corrupt(where, "raw points flags " + std::to_string(flags) + " are unknown");
  }
  const std::uint64_t per_point = bytesPerPoint(flags);
  if (count > (packed.size() - kHeader) / per_point ||
      kHeader + count * per_point != packed.size()) {
    return Error::corrupt(where, "raw points header does not match their size");
  }
  return {};
}

// Calls visit(offset) for every byte after the header, offsets into the
// packed layout, in the stored (byte-plane) order: each float's lowest
// bytes first (x, y, z interleaved per point, intensity its own array), then
// each colour channel's bytes, lowest first.
template <typename Visit>
void forEachPlaneByte(std::size_t n, std::uint32_t flags, Visit visit) {
  const std::size_t floats = (flags & kIntensity) ? 4 : 3;
  for (std::size_t c = 0; c < floats; ++c) {
    for (std::size_t b = 0; b < 4; ++b) {
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t word = c < 3 ? i * 3 + c : 3 * n + i;
        visit(word * 4 + b);
      }
    }
  }
  const std::size_t base = floats * 4 * n;
  const std::size_t channel_bytes = (flags & kColour16) ? 2 : (flags & kColour8) ? 1 : 0;
  for (std::size_t c = 0; channel_bytes > 0 && c < 3; ++c) {
    for (std::size_t b = 0; b < channel_bytes; ++b) {
      for (std::size_t i = 0; i < n; ++i) visit(base + (i * 3 + c) * channel_bytes + b);
    }
  }
}

}  // namespace

std::string packPoints(const PointCloud& cloud) {
  std::uint32_t flags = cloud.hasIntensity() ? kIntensity : 0u;
  if (cloud.hasColour()) flags |= cloud.colour_bits > 8 ? kColour16 : kColour8;
  const std::uint64_t count = cloud.size();
  std::string out(kHeader + count * bytesPerPoint(flags), '\0');
  std::memcpy(out.data(), kMagic, 4);
  std::memcpy(out.data() + 4, &flags, 4);
  std::memcpy(out.data() + 8, &count, 8);
  char* p = out.data() + kHeader;
  for (const auto& v : cloud.points_s) {
    std::memcpy(p, v.data(), 12);
    p += 12;
  }
  if (flags & kIntensity) {
    std::memcpy(p, cloud.intensity.data(), count * 4);
    p += count * 4;
  }
  for (const Rgb& c : cloud.colour) {
    for (const std::uint16_t v : c) {
      if (flags & kColour16) {
        std::memcpy(p, &v, 2);
        p += 2;
      } else {
        *p++ = static_cast<char>(static_cast<std::uint8_t>(v));
      }
    }
  }
  return out;
}

Result<PointCloud> unpackPoints(std::string_view packed, const std::string& where) {
  TA_RETURN_IF_ERROR(checkHeader(packed, where));
  const std::uint32_t flags = flagsOf(packed);
  const std::uint64_t count = pointCount(packed);
  PointCloud cloud;
  cloud.points_s.resize(count);
  const char* p = packed.data() + kHeader;
  for (auto& v : cloud.points_s) {
    std::memcpy(v.data(), p, 12);
    p += 12;
  }
  if (flags & kIntensity) {
    cloud.intensity.resize(count);
    std::memcpy(cloud.intensity.data(), p, count * 4);
    p += count * 4;
  }
  if (flags & (kColour8 | kColour16)) {
    cloud.colour_bits = (flags & kColour16) ? 16 : 8;
    cloud.colour.resize(count);
    for (Rgb& c : cloud.colour) {
      for (std::uint16_t& v : c) {
        if (flags & kColour16) {
          std::memcpy(&v, p, 2);
          p += 2;
        } else {
          v = static_cast<std::uint8_t>(*p++);
        }
      }
    }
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
  TA_RETURN_IF_ERROR(checkHeader(packed, "raw points"));
  const std::size_t n = pointCount(packed);
  std::string shuffled(packed.size(), '\0');
  std::memcpy(shuffled.data(), packed.data(), kHeader);
  const char* in = packed.data() + kHeader;
  char* out = shuffled.data() + kHeader;
  forEachPlaneByte(n, flagsOf(packed), [&](std::size_t offset) { *out++ = in[offset]; });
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
  const char* in = shuffled.data() + kHeader;
  char* out = packed.data() + kHeader;
  forEachPlaneByte(n, flagsOf(shuffled), [&](std::size_t offset) { out[offset] = *in++; });
  return packed;
}

}  // namespace ta::storage
