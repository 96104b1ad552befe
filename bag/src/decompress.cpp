#include "decompress.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <memory>

namespace ta::bag {

bool isZstd(std::string_view bytes) {
  return bytes.size() >= 4 && bytes.substr(0, 4) == std::string_view("\x28\xb5\x2f\xfd", 4);
}

Result<std::string> zstdDecompress(std::string_view in, std::size_t max_bytes,
                                   const std::string& where, bool exact) {
  if (!isZstd(in)) return Error::corrupt(where, "zstd: no zstd frame magic");
  std::unique_ptr<ZSTD_DStream, decltype(&ZSTD_freeDStream)> ds(ZSTD_createDStream(),
                                                                &ZSTD_freeDStream);
  if (!ds) return Error::internal(where, "zstd: no memory for a decompression context");
  std::string out;
  // A frame that says its size gets one allocation; others grow, up to the bound.
  const unsigned long long said = ZSTD_getFrameContentSize(in.data(), in.size());
  std::size_t capacity =
      said != ZSTD_CONTENTSIZE_UNKNOWN && said != ZSTD_CONTENTSIZE_ERROR && said <= max_bytes
          ? static_cast<std::size_t>(said)
          : std::min<std::size_t>(max_bytes, std::size_t{1} << 20);
  out.resize(std::max<std::size_t>(capacity, 1));
  ZSTD_inBuffer src{in.data(), in.size(), 0};
  ZSTD_outBuffer dst{out.data(), out.size(), 0};
  for (;;) {
    if (dst.pos == dst.size && out.size() < max_bytes) {
      out.resize(std::min(max_bytes, out.size() * 2));
      dst.dst = out.data();
      dst.size = out.size();
    }
    // At the bound the output is a one-byte probe: a byte there is one too many.
    char probe;
    ZSTD_outBuffer one{&probe, 1, 0};
    const bool at_bound = dst.pos == dst.size;
    const std::size_t left = ZSTD_decompressStream(ds.get(), at_bound ? &one : &dst, &src);
    if (ZSTD_isError(left))
      return Error::corrupt(where, std::string("zstd: ") + ZSTD_getErrorName(left));
    if (one.pos > 0)
      return Error::corrupt(where,
                            "zstd: decompresses past " + std::to_string(max_bytes) + " bytes");
    if (left == 0 && src.pos == src.size) break;  // every frame whole
    const bool room = at_bound ? one.pos < one.size : dst.pos < dst.size;
    if (src.pos == src.size && room) return Error::corrupt(where, "zstd: truncated frame");
  }
  out.resize(dst.pos);
  if (exact && out.size() != max_bytes) {
    return Error::corrupt(
        where, "zstd: " + std::to_string(out.size()) + " bytes, said " + std::to_string(max_bytes));
  }
  return out;
}

Result<std::string> lz4Decompress(std::string_view in, std::size_t expected,
                                  const std::string& where) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
    return Error::internal(where, "lz4: no memory for a decompression context");
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(
      raw, &LZ4F_freeDecompressionContext);
  std::string out(expected, '\0');
  std::size_t in_pos = 0, out_pos = 0, hint = 1;
  while (hint != 0) {
    if (in_pos == in.size()) return Error::corrupt(where, "lz4: truncated frame");
    std::size_t src_size = in.size() - in_pos;
    char spill;
    // Output full but the frame goes on: one byte more is one too many.
    const bool full = out_pos == out.size();
    std::size_t dst_size = full ? 1 : out.size() - out_pos;
    hint = LZ4F_decompress(ctx.get(), full ? &spill : out.data() + out_pos, &dst_size,
                           in.data() + in_pos, &src_size, nullptr);
    if (LZ4F_isError(hint))
      return Error::corrupt(where, std::string("lz4: ") + LZ4F_getErrorName(hint));
    if (full && dst_size > 0)
      return Error::corrupt(where, "lz4: decompresses past " + std::to_string(expected) + " bytes");
    in_pos += src_size;
    out_pos += dst_size;
    if (src_size == 0 && dst_size == 0 && hint != 0)
      return Error::corrupt(where, "lz4: truncated frame");
  }
  if (out_pos != expected) {
    return Error::corrupt(
        where, "lz4: " + std::to_string(out_pos) + " bytes, said " + std::to_string(expected));
  }
  return out;
}

}  // namespace ta::bag
